//! `penumbra compare`: analytic against sampled shadows, error against run time.
//!
//! `compare` renders a scene once with analytic shadows and once per sampled
//! configuration over one shared primary pass and measures each run; `write_report`
//! writes the table (`compare.csv`, `compare.json`), the plot (`error_vs_time.svg`,
//! `.png`), the images with their false-colour difference maps and `report.html`.

pub mod compare;
pub mod diffmap;
mod error;
mod escape;
pub mod html;
pub mod plot;
mod raster;
pub mod scaling;
mod table;

use std::path::{Path, PathBuf};

pub use compare::{
    compare, CompareOptions, CompareResult, Environment, ErrorStats, PhaseTimes, Reference,
    ReferenceImage, Run,
};
pub use error::ReportError;
pub use table::{diff_name, image_name, row, to_csv, to_json, Cell, COLUMNS};

/// The template of `penumbra compare`'s progress bar (indicatif's syntax), one bar per stage
/// of [`compare()`]: the stage, the bar, the runs done of the stage's total, the time
/// elapsed in the stage and the estimated time left.
pub const PROGRESS_TEMPLATE: &str =
    "{msg:>14} [{bar:40}] {pos}/{len} {elapsed_precise} elapsed, ETA {eta}";

/// Writes `data` to `path` whole or not at all.
fn write_atomic(path: &Path, data: &[u8]) -> Result<(), ReportError> {
    crate::files::write_atomic(path, data).map_err(|error| ReportError::Io {
        path: path.to_path_buf(),
        error,
    })
}

/// Writes the whole report into `dir` (created if missing): `compare.csv`,
/// `compare.json`, `error_vs_time.svg` and `.png`, `reference.png` (when the reference is
/// not the analytic image), one PNG per run, a difference map per sampled run (and for
/// the analytic run against a sampled reference), and `report.html`, which refers to the
/// others by relative links. Returns the paths written.
pub fn write_report(result: &CompareResult, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    std::fs::create_dir_all(dir).map_err(|error| ReportError::Io {
        path: dir.to_path_buf(),
        error,
    })?;
    let mut written = Vec::new();
    let mut put = |name: &str, data: &[u8]| -> Result<(), ReportError> {
        let p = dir.join(name);
        write_atomic(&p, data)?;
        written.push(p);
        Ok(())
    };
    put("compare.csv", to_csv(result).as_bytes())?;
    let json = serde_json::to_string_pretty(&to_json(result)).unwrap_or_default();
    put("compare.json", json.as_bytes())?;
    let svg = plot::svg(result);
    put("error_vs_time.svg", svg.as_bytes())?;
    let png = plot::png(result).map_err(|message| ReportError::Plot {
        path: dir.join("error_vs_time.png"),
        message,
    })?;
    put("error_vs_time.png", &png)?;
    if result.reference.kind != Reference::Analytic {
        let p = dir.join("reference.png");
        result.reference.frame.write(&p, 0.0)?;
        written.push(p);
    }
    for run in &result.runs {
        let p = dir.join(image_name(run));
        run.frame.write(&p, 0.0)?;
        written.push(p);
        if run.method == "sampled" || result.reference.kind != Reference::Analytic {
            let name = diff_name(run);
            let png = diffmap::png(&run.frame, &result.reference.frame).map_err(|message| {
                ReportError::Plot {
                    path: dir.join(&name),
                    message,
                }
            })?;
            let p = dir.join(&name);
            write_atomic(&p, &png)?;
            written.push(p);
        }
    }
    let p = dir.join("report.html");
    write_atomic(&p, html::page(result).as_bytes())?;
    written.push(p);
    Ok(written)
}

/// A plain-text table of the runs for the terminal: shadow time, speedup and errors.
pub fn summary(result: &CompareResult) -> String {
    let mut s = format!(
        "penumbra compare: {}x{} pixels, {} receivers, {} threads, reference {}, medians of {}\n",
        result.env.width,
        result.env.height,
        result.env.receivers,
        result.env.threads,
        result.reference.kind,
        result.env.repeat
    );
    for (i, o) in result.light_occluders.iter().enumerate() {
        if o.is_none() {
            s += &format!("  light {}: no occluder, buffer skipped\n", i + 1);
        }
    }
    let has_pen = result.runs.iter().any(|r| r.penumbra.is_some());
    s += &format!(
        "  {:<10} {:<10} {:>7} {:>10} {:>9} {:>11} {:>11}{}\n",
        "method",
        "strategy",
        "samples",
        "shadow_s",
        "speedup",
        "rmse",
        "max_abs",
        if has_pen { "  penumbra_rmse" } else { "" }
    );
    for r in &result.runs {
        s += &format!(
            "  {:<10} {:<10} {:>7} {:>10.4} {:>9} {:>11.3e} {:>11.3e}{}\n",
            r.method,
            r.strategy.map_or("", crate::scene::Sampling::name),
            r.samples.map_or(String::new(), |n| n.to_string()),
            r.times.shadow_s,
            r.speedup.map_or(String::new(), |v| format!("{v:.2}")),
            r.error.rmse,
            r.error.max_abs,
            match r.penumbra {
                Some(p) => format!("  {:>13.3e}", p.rmse),
                None => String::new(),
            }
        );
    }
    s
}
