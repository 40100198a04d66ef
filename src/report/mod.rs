//! `penumbra compare`: analytic against sampled shadows, error against run time.
//!
//! `compare` renders a scene once with analytic shadows and once per sampled
//! configuration over one shared primary pass and measures each run; `write_report`
//! writes the table (`compare.csv`, `compare.json`), the plot (`error_vs_time.svg`,
//! `.png`), the images with their false-colour difference maps and `report.html`.

pub mod compare;
pub mod diffmap;
pub mod html;
pub mod plot;
pub mod scaling;

use std::path::{Path, PathBuf};

pub use compare::{
    compare, sampling_name, CompareOptions, CompareResult, Environment, ErrorStats, PhaseTimes,
    Reference, ReferenceImage, Run,
};

/// Why a comparison or its report failed.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// Options out of range.
    #[error("{0}")]
    Options(String),
    /// The renderer failed.
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
    /// Embree refused the scene.
    #[error("embree: {0}")]
    Embree(#[from] crate::embree::EmbreeError),
    /// An image could not be written.
    #[error(transparent)]
    Image(#[from] crate::render::OutputError),
    /// A report file could not be written.
    // The I/O error is named `error`, not `source`, so that it is printed once, here,
    // and not again as the cause in the CLI's error chain.
    #[error("{}: cannot write ({error}): expected a writable folder", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        error: std::io::Error,
    },
    /// The plot could not be drawn.
    #[error("{}: cannot draw the plot: {message}", .path.display())]
    Plot {
        /// The file.
        path: PathBuf,
        /// What the plotting library said.
        message: String,
    },
}

/// The table's columns, in order; the first twenty are the documented interface.
pub const COLUMNS: [&str; 21] = [
    "method",
    "strategy",
    "samples",
    "sectors",
    "bands",
    "build_s",
    "select_s",
    "clip_s",
    "rays_s",
    "shade_s",
    "shadow_s",
    "rays",
    "rmse",
    "mean_abs",
    "max_abs",
    "psnr",
    "penumbra_rmse",
    "penumbra_mean_abs",
    "penumbra_max_abs",
    "speedup",
    "image",
];

/// A table cell.
#[derive(Clone, Debug, PartialEq)]
pub enum Cell {
    /// Text.
    Text(String),
    /// A whole number.
    Int(u64),
    /// A real number (always finite).
    Real(f64),
    /// Undefined: an empty CSV field, JSON null.
    Empty,
}

impl Cell {
    fn real(v: Option<f64>) -> Cell {
        match v {
            Some(v) if v.is_finite() => Cell::Real(v),
            _ => Cell::Empty,
        }
    }

    /// The CSV field. Reals are written in Rust's shortest round-trip form, so that the
    /// CSV parses back to exactly the numbers in the JSON.
    pub fn csv(&self) -> String {
        match self {
            Cell::Text(s) => s.clone(),
            Cell::Int(v) => v.to_string(),
            Cell::Real(v) => format!("{v:?}"),
            Cell::Empty => String::new(),
        }
    }

    fn json(&self) -> serde_json::Value {
        match self {
            Cell::Text(s) => serde_json::Value::from(s.as_str()),
            Cell::Int(v) => serde_json::Value::from(*v),
            Cell::Real(v) => serde_json::Value::from(*v),
            Cell::Empty => serde_json::Value::Null,
        }
    }
}

/// The file name of a run's image (`analytic.png`, `sampled-stratified-16.png`).
pub fn image_name(run: &Run) -> String {
    match (run.strategy, run.samples) {
        (Some(s), Some(n)) => format!("{}-{}-{n}.png", run.method, sampling_name(s)),
        _ => format!("{}.png", run.method),
    }
}

/// The difference map's file name of a run.
pub fn diff_name(run: &Run) -> String {
    format!("diff-{}", image_name(run))
}

/// The table row of a run, one cell per `COLUMNS` entry.
pub fn row(run: &Run) -> Vec<Cell> {
    let t = &run.times;
    let text = |s: Option<String>| s.map_or(Cell::Empty, Cell::Text);
    let int = |v: Option<u64>| v.map_or(Cell::Empty, Cell::Int);
    let p = run.penumbra;
    vec![
        Cell::Text(run.method.to_string()),
        text(run.strategy.map(|s| sampling_name(s).to_string())),
        int(run.samples.map(u64::from)),
        int(run.sectors.map(u64::from)),
        int(run.bands.map(u64::from)),
        Cell::real(t.build_s),
        Cell::real(t.select_s),
        Cell::real(t.clip_s),
        Cell::real(t.rays_s),
        Cell::real(Some(t.shade_s)),
        Cell::real(Some(t.shadow_s)),
        Cell::Int(run.rays),
        Cell::real(Some(run.error.rmse)),
        Cell::real(Some(run.error.mean_abs)),
        Cell::real(Some(run.error.max_abs)),
        Cell::real(run.psnr),
        Cell::real(p.map(|p| p.rmse)),
        Cell::real(p.map(|p| p.mean_abs)),
        Cell::real(p.map(|p| p.max_abs)),
        Cell::real(run.speedup),
        Cell::Text(image_name(run)),
    ]
}

/// `compare.csv`: the header line, then one line per run. No field needs quoting (no
/// commas, quotes or newlines can occur).
pub fn to_csv(result: &CompareResult) -> String {
    let mut s = COLUMNS.join(",");
    s.push('\n');
    for r in &result.runs {
        let cells: Vec<String> = row(r).iter().map(Cell::csv).collect();
        s += &cells.join(",");
        s.push('\n');
    }
    s
}

/// `compare.json`: `{"meta": {...}, "rows": [{column: value or null}, ...]}`, the rows
/// holding the same numbers as the CSV.
pub fn to_json(result: &CompareResult) -> serde_json::Value {
    let rows: Vec<serde_json::Value> = result
        .runs
        .iter()
        .map(|r| {
            let m: serde_json::Map<String, serde_json::Value> = COLUMNS
                .iter()
                .zip(row(r))
                .map(|(k, c)| (k.to_string(), c.json()))
                .collect();
            serde_json::Value::Object(m)
        })
        .collect();
    let e = &result.env;
    let skipped: Vec<usize> = result
        .light_occluders
        .iter()
        .enumerate()
        .filter(|(_, o)| o.is_none())
        .map(|(i, _)| i)
        .collect();
    serde_json::json!({
        "meta": {
            "reference": result.reference.kind.to_string(),
            "reference_shadow_s": result.reference.shadow_s,
            "penumbra_pixels": result.reference.penumbra.iter().filter(|&&b| b).count(),
            "cpu": e.cpu,
            "cores": e.cores,
            "threads": e.threads,
            "triangles": e.triangles,
            "lights": e.lights,
            "width": e.width,
            "height": e.height,
            "spp": e.spp,
            "receivers": e.receivers,
            "primary_s": e.primary_s,
            "repeat": e.repeat,
            "command_line": e.command_line,
            "lights_without_buffer": skipped,
        },
        "rows": rows,
    })
}

/// Writes `text` to `path` through a temporary file and a rename.
pub(crate) fn write_atomic(path: &Path, data: &[u8]) -> Result<(), ReportError> {
    let io = |error| ReportError::Io {
        path: path.to_path_buf(),
        error,
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    std::fs::write(&tmp, data).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io(e)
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
            r.strategy.map_or("", sampling_name),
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
