//! Numerical stability on stiff and extreme cases: the cases of the project's case list
//! (`docs/results.md, "Numerical stability"`), each run against an independent answer (a closed form, a
//! quadrature in the angle variable, the brute-force clipper, or Embree point sampling at
//! large N). The tests (`tests/stability.rs`) assert every case; `penumbra stability`
//! prints the same runs as a table.
//!
//! Every comparison records its error against a tolerance whose arithmetic is stated where
//! the comparison is made; a case passes when no value is non-finite and every error is
//! within its tolerance.

mod cases;
mod intervals;
mod invariance;
mod reference;

use std::fmt::Write as _;
use std::time::Instant;

pub use cases::CASES;

/// One case of the list.
pub struct Case {
    /// Its number in the list (1-based).
    pub number: u32,
    /// Short name: the name of its function in the list (the test is `case_NN_<name>`).
    pub name: &'static str,
    /// Runs it.
    pub run: fn(&mut Checker),
}

/// The outcome of one case.
#[derive(Clone, Debug, Default)]
pub struct CaseReport {
    /// Case number.
    pub number: u32,
    /// Case name.
    pub name: &'static str,
    /// Comparisons made (receiver queries, values, inputs).
    pub probes: u64,
    /// Largest relative error seen (None where the case only checks refusals and exact
    /// conventions, e.g. bad input).
    pub worst_rel_err: Option<f64>,
    /// Largest error divided by its tolerance (<= 1 everywhere means the case passes).
    pub worst_over_tol: f64,
    /// Values that came out NaN or infinite.
    pub non_finite: u64,
    /// The first few failed comparisons.
    pub failures: Vec<String>,
    /// Failed comparisons in all.
    pub failed: u64,
    /// Wall time of the case, seconds.
    pub seconds: f64,
}

impl CaseReport {
    /// No non-finite value, every comparison within its tolerance.
    pub fn passed(&self) -> bool {
        self.non_finite == 0 && self.failed == 0
    }
}

/// Collects the comparisons of one case.
pub struct Checker {
    r: CaseReport,
}

impl Checker {
    fn new(number: u32, name: &'static str) -> Self {
        Checker {
            r: CaseReport {
                number,
                name,
                ..Default::default()
            },
        }
    }

    fn fail(&mut self, msg: String) {
        self.r.failed += 1;
        if self.r.failures.len() < 8 {
            self.r.failures.push(msg);
        }
    }

    /// A value that must be finite.
    pub fn finite(&mut self, what: &str, v: f64) -> bool {
        if v.is_finite() {
            true
        } else {
            self.r.non_finite += 1;
            self.fail(format!("{what}: non-finite value {v}"));
            false
        }
    }

    /// An error already measured (relative), against `tol`.
    pub fn err(&mut self, what: &str, err: f64, tol: f64) {
        self.r.probes += 1;
        if !self.finite(what, err) {
            return;
        }
        let w = self.r.worst_rel_err.get_or_insert(0.0);
        *w = w.max(err);
        let ratio = if tol > 0.0 {
            err / tol
        } else if err == 0.0 {
            0.0
        } else {
            f64::INFINITY
        };
        self.r.worst_over_tol = self.r.worst_over_tol.max(ratio);
        if !(err <= tol) {
            self.fail(format!("{what}: error {err:.3e} > tolerance {tol:.1e}"));
        }
    }

    /// `|got - want| / scale <= tol`.
    pub fn rel(&mut self, what: &str, got: f64, want: f64, scale: f64, tol: f64) {
        if !self.finite(what, got) {
            self.r.probes += 1;
            return;
        }
        let e = if got == want {
            0.0
        } else {
            (got - want).abs() / scale
        };
        self.err(&format!("{what} (got {got:e}, want {want:e})"), e, tol);
    }

    /// Two sets of visible intervals of the light parameter: the measure of their
    /// symmetric difference (a fraction of the light's length) is at most `tol`.
    pub fn intervals(&mut self, what: &str, got: &[[f64; 2]], want: &[[f64; 2]], tol: f64) {
        for iv in got {
            if !(self.finite(what, iv[0]) && self.finite(what, iv[1])) {
                self.r.probes += 1;
                return;
            }
            if !(0.0 <= iv[0] && iv[0] < iv[1] && iv[1] <= 1.0) {
                self.fail(format!("{what}: interval {iv:?} outside [0, 1] or empty"));
            }
        }
        let d = intervals::sym_diff(got, want);
        self.err(&format!("{what} ({got:?} vs {want:?})"), d, tol);
    }

    /// A condition (an exact convention, a refusal) that must hold.
    pub fn ok(&mut self, what: &str, cond: bool) {
        self.r.probes += 1;
        if !cond {
            self.fail(what.to_string());
        }
    }
}

/// Runs case `number` (1-based). A panic inside the case is caught and reported as a
/// failure, so that the table always comes out.
pub fn run(number: u32) -> Option<CaseReport> {
    let case = CASES.iter().find(|c| c.number == number)?;
    let t = Instant::now();
    let mut chk = Checker::new(case.number, case.name);
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        (case.run)(&mut chk);
        chk
    }));
    let mut r = match outcome {
        Ok(chk) => chk.r,
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            let mut c = Checker::new(case.number, case.name);
            c.fail(format!("panic: {msg}"));
            c.r
        }
    };
    r.seconds = t.elapsed().as_secs_f64();
    Some(r)
}

/// Runs every case.
pub fn run_all() -> Vec<CaseReport> {
    CASES.iter().filter_map(|c| run(c.number)).collect()
}

fn fmt_err(e: Option<f64>) -> String {
    e.map_or("-".to_string(), |e| format!("{e:.2e}"))
}

/// The report as a text table.
pub fn table(rows: &[CaseReport]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:>4}  {:<46} {:>8} {:>12} {:>10} {:>10} {:>6} {:>7}",
        "case", "name", "probes", "worst rel", "err/tol", "non-finite", "status", "time s"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:>4}  {:<46} {:>8} {:>12} {:>10.2e} {:>10} {:>6} {:>7.2}",
            r.number,
            r.name,
            r.probes,
            fmt_err(r.worst_rel_err),
            r.worst_over_tol,
            r.non_finite,
            if r.passed() { "ok" } else { "FAIL" },
            r.seconds
        );
        for f in &r.failures {
            let _ = writeln!(s, "      ! {f}");
        }
    }
    s
}

/// A row of the CSV; the field names are the header, in order.
#[derive(serde::Serialize)]
struct CsvRow<'a> {
    case: u32,
    name: &'a str,
    probes: u64,
    /// Empty where the case measures no relative error.
    worst_rel_err: String,
    worst_err_over_tol: String,
    non_finite: u64,
    failed: u64,
    /// Seconds, to the millisecond.
    seconds: String,
}

/// The report as CSV: a header naming the columns, then one row per case; errors in Rust's
/// shortest exponent form (`1.5e-12`), seconds to three decimals. (No rows, no header: the
/// header comes from the first row's field names.)
pub fn csv(rows: &[CaseReport]) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        // Writing to memory cannot fail.
        let _ = w.serialize(CsvRow {
            case: r.number,
            name: r.name,
            probes: r.probes,
            worst_rel_err: r.worst_rel_err.map_or(String::new(), |e| format!("{e:e}")),
            worst_err_over_tol: format!("{:e}", r.worst_over_tol),
            non_finite: r.non_finite,
            failed: r.failed,
            seconds: format!("{:.3}", r.seconds),
        });
    }
    let bytes = w.into_inner().unwrap_or_default();
    String::from_utf8(bytes).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_csv_has_the_documented_columns_and_formats() {
        let rows = [
            CaseReport {
                number: 3,
                name: "receiver_on_the_light_segment",
                probes: 120,
                worst_rel_err: Some(1.5e-12),
                worst_over_tol: 0.25,
                non_finite: 0,
                failed: 0,
                seconds: 0.0125,
                ..Default::default()
            },
            CaseReport {
                number: 6,
                name: "invalid_lights",
                probes: 9,
                worst_rel_err: None,
                worst_over_tol: 0.0,
                failed: 2,
                seconds: 1.0,
                ..Default::default()
            },
        ];
        assert_eq!(
            csv(&rows),
            "case,name,probes,worst_rel_err,worst_err_over_tol,non_finite,failed,seconds\n\
             3,receiver_on_the_light_segment,120,1.5e-12,2.5e-1,0,0,0.013\n\
             6,invalid_lights,9,,0e0,0,2,1.000\n"
        );
    }

    #[test]
    fn every_case_is_listed_once_in_order() {
        for (i, c) in CASES.iter().enumerate() {
            assert_eq!(c.number as usize, i + 1, "{}", c.name);
        }
        assert_eq!(CASES[0].name, "receiver_near_the_light_line");
        assert_eq!(CASES[18].name, "bad_input_files");
    }
}
