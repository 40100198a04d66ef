//! Numerical stability on stiff and extreme cases: the cases of the project's case list
//! (`README, "Numerical stability"`), each run against an independent answer (a closed form, a
//! quadrature in the angle variable, the brute-force clipper, or Embree point sampling at
//! large N). The tests (`tests/stability.rs`) assert every case; `penumbra stability`
//! prints the same runs as a table.
//!
//! Every comparison records its error against a tolerance whose arithmetic is stated where
//! the comparison is made; a case passes when no value is non-finite and every error is
//! within its tolerance.

mod cases;
pub mod invariance;
pub mod reference;

use std::fmt::Write as _;
use std::time::Instant;

pub use cases::CASES;

/// One case of the list.
pub struct Case {
    /// Its number in the list (1-based).
    pub number: u32,
    /// Short name (the test is `case_NN_<name>`).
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
        let d = sym_diff(got, want);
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

/// Measure of the symmetric difference of two sorted interval sets on [0, 1].
pub fn sym_diff(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let mut pts: Vec<f64> = a.iter().chain(b).flat_map(|iv| [iv[0], iv[1]]).collect();
    pts.sort_by(f64::total_cmp);
    let inside = |s: &[[f64; 2]], x: f64| s.iter().any(|iv| iv[0] <= x && x <= iv[1]);
    pts.windows(2)
        .map(|w| {
            let m = 0.5 * (w[0] + w[1]);
            if inside(a, m) != inside(b, m) {
                w[1] - w[0]
            } else {
                0.0
            }
        })
        .sum()
}

/// Largest distance from an endpoint of one set to the nearest endpoint of the other,
/// ignoring intervals shorter than `tol` (slivers whose existence is a matter of rounding).
pub fn endpoint_gap(a: &[[f64; 2]], b: &[[f64; 2]], tol: f64) -> f64 {
    let ends = |s: &[[f64; 2]]| -> Vec<f64> {
        s.iter()
            .filter(|iv| iv[1] - iv[0] > tol)
            .flat_map(|iv| [iv[0], iv[1]])
            .collect()
    };
    let (ea, eb) = (ends(a), ends(b));
    if ea.is_empty() != eb.is_empty() {
        return f64::INFINITY;
    }
    let near = |x: f64, e: &[f64]| {
        e.iter()
            .map(|y| (x - y).abs())
            .fold(f64::INFINITY, f64::min)
    };
    let mut worst: f64 = 0.0;
    for &x in &ea {
        worst = worst.max(near(x, &eb));
    }
    for &x in &eb {
        worst = worst.max(near(x, &ea));
    }
    worst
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

/// The report as CSV.
pub fn csv(rows: &[CaseReport]) -> String {
    let mut s = String::from(
        "case,name,probes,worst_rel_err,worst_err_over_tol,non_finite,failed,seconds\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{:e},{},{},{:.3}",
            r.number,
            r.name,
            r.probes,
            r.worst_rel_err.map_or(String::new(), |e| format!("{e:e}")),
            r.worst_over_tol,
            r.non_finite,
            r.failed,
            r.seconds
        );
    }
    s
}
