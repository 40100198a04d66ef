//! `report.html`: one self-contained page (inline style, no scripts, no network) that
//! shows the plot, the table, the images and the difference maps, all by relative links
//! to files beside it, and states the machine, the thread count, the scene and the command.

use super::compare::{CompareResult, Reference};
use super::escape::html as escape;
use super::table::{diff_name, image_name, row, Cell, COLUMNS};

/// A cell as table text: times with 4 significant digits, errors in scientific notation.
fn show(col: &str, c: &Cell) -> String {
    match c {
        Cell::Text(s) => escape(s),
        Cell::Int(v) => v.to_string(),
        Cell::Empty => String::new(),
        Cell::Real(v) => {
            if col.ends_with("_s") {
                format!("{v:.4}")
            } else if col == "psnr" {
                format!("{v:.2}")
            } else if col == "speedup" {
                format!("{v:.2}×")
            } else {
                format!("{v:.2e}")
            }
        }
    }
}

/// The page: the head with its style, the set-up, the plot, the table of runs and the
/// images, each a section of its own.
pub fn page(r: &CompareResult) -> String {
    let mut h = head();
    h += &setup(r);
    h += "<h2>Error against time</h2>\n";
    h += "<p><a href=\"error_vs_time.svg\"><img src=\"error_vs_time.png\" width=\"900\" height=\"600\" alt=\"log-log plot of RMSE against shadow time\"></a></p>\n";
    h += &runs_table(r);
    h += &images(r);
    h += "</body></html>\n";
    h
}

/// The document's start: its title, the inline style and the heading.
fn head() -> String {
    let mut h = String::new();
    h += "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n";
    h += "<title>penumbra compare</title>\n<style>\n";
    h += "body{font-family:sans-serif;margin:24px;color:#222;max-width:1400px}\n";
    h += ".wide{overflow-x:auto}\n";
    h += "table{border-collapse:collapse;font-size:12px}\n";
    h += "td,th{border:1px solid #bbb;padding:2px 4px;text-align:right;white-space:nowrap}\n";
    h += "th{background:#eee}td.t{text-align:left}\n";
    h += "code{background:#f3f3f3;padding:1px 4px}\n";
    h += ".grid{display:flex;flex-wrap:wrap;gap:12px}\n";
    h += "figure{margin:0}figcaption{font-size:12px;text-align:center}\n";
    h += "img.px{image-rendering:pixelated}\n";
    h += "</style></head><body>\n";
    h += "<h1>penumbra compare: analytic against sampled shadows</h1>\n";

    h
}

/// "Setup": the command, the machine, the scene, how times were taken, the reference,
/// each light's buffer and the penumbra pixels.
fn setup(r: &CompareResult) -> String {
    let e = &r.env;
    let pen_px = r.reference.penumbra.iter().filter(|&&b| b).count();
    let mut h = String::new();
    h += "<h2>Setup</h2>\n<ul>\n";
    h += &format!(
        "<li>Command: <code>{}</code></li>\n",
        escape(&e.command_line)
    );
    h += &format!(
        "<li>Machine: {} ({} logical cores); {} worker threads</li>\n",
        escape(&e.cpu),
        e.cores,
        e.threads
    );
    h += &format!(
        "<li>Scene: {} triangles, {} light(s), {}×{} pixels at {} sample(s) per pixel, {} receivers; one shared primary pass ({:.3} s, not counted)</li>\n",
        e.triangles, e.lights, e.width, e.height, e.spp, e.receivers, e.primary_s
    );
    h += &format!(
        "<li>Times are medians of {} run(s) of each configuration, measured in the same process with the same {} threads, after one untimed warm-up run of the analytic pass and of the first sampled configuration.</li>\n",
        e.repeat, e.threads
    );
    h += &format!(
        "<li>Reference: {}{}</li>\n",
        escape(&r.reference.kind.to_string()),
        match r.reference.kind {
            Reference::Analytic => " (the analytic image; its own error is zero by definition)".to_string(),
            Reference::Sampled(_) => format!(
                ", an independent estimate ({:.3} s); the analytic row shows the analytic result's own error against it",
                r.reference.shadow_s
            ),
        }
    );
    for (i, o) in r.light_occluders.iter().enumerate() {
        h += &match o {
            Some(n) => format!(
                "<li>Light {}: buffer built over {} triangles</li>\n",
                i + 1,
                n
            ),
            None => format!(
                "<li>Light {}: no occluder can shadow it; its buffer was skipped</li>\n",
                i + 1
            ),
        };
    }
    if pen_px > 0 {
        h += &format!(
            "<li>Penumbra pixels (reference neither fully lit nor fully shadowed): {pen_px}</li>\n"
        );
    } else {
        h += "<li>The reference has no penumbra pixels: penumbra metrics are omitted.</li>\n";
    }
    h += "</ul>\n";

    h
}

/// "Runs": the table, without the columns whose every value is undefined for this scene.
fn runs_table(r: &CompareResult) -> String {
    let mut h = String::new();
    let rows: Vec<Vec<Cell>> = r.runs.iter().map(row).collect();
    let keep: Vec<usize> = (0..COLUMNS.len() - 1)
        .filter(|&c| rows.iter().any(|r| r[c] != Cell::Empty))
        .collect();
    h += "<h2>Runs</h2>\n";
    h += "<p>Times in seconds, errors in linear radiance (per channel, over all pixels; <code>penumbra_*</code> over penumbra pixels only); <code>speedup</code> is the run's shadow time over the analytic one. Analytic: <code>select_s</code> walks the candidate lists with the five formulas and no clipping, <code>clip_s</code> is the rest of the query, <code>shade_s</code> the closed-form integration and shading. Sampled: <code>rays_s</code> the shadow rays, <code>shade_s</code> the shading. Full precision in <a href=\"compare.csv\">compare.csv</a> and <a href=\"compare.json\">compare.json</a>.</p>\n";
    h += "<div class=\"wide\"><table>\n<tr>";
    for &c in &keep {
        h += &format!("<th>{}</th>", COLUMNS[c]);
    }
    h += "</tr>\n";
    for cells in &rows {
        h += "<tr>";
        for &c in &keep {
            let cls = if matches!(cells[c], Cell::Text(_)) {
                " class=\"t\""
            } else {
                ""
            };
            h += &format!("<td{cls}>{}</td>", show(COLUMNS[c], &cells[c]));
        }
        h += "</tr>\n";
    }
    h += "</table></div>\n";

    h
}

/// "Images": each run's image beside its difference map (and the reference's image when
/// it is not the analytic one).
fn images(r: &CompareResult) -> String {
    let e = &r.env;
    let mut h = String::new();
    h += "<h2>Images</h2>\n<p>Each sampled image beside its false-colour difference from the reference (mean over channels; blue below, red above; scale bar under each map).</p>\n<div class=\"grid\">\n";
    // Small images are enlarged (pixelated, so pixels stay visible) to the width of the
    // difference maps, which are enlarged by a whole factor so that their labels fit.
    let shown = e.width * super::diffmap::enlargement(e.width);
    let fig = |src: &str, cap: &str, cls: &str| {
        format!(
            "<figure><img class=\"{cls}\" style=\"width:{shown}px\" src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>\n",
            escape(src),
            escape(cap),
            escape(cap)
        )
    };
    if r.reference.kind != Reference::Analytic {
        h += &fig("reference.png", &r.reference.kind.to_string(), "px");
    }
    for run in &r.runs {
        let cap = match (run.strategy, run.samples) {
            (Some(s), Some(n)) => format!("{} {n}", s.name()),
            _ => run.method.to_string(),
        };
        h += "<div>";
        h += &fig(&image_name(run), &cap, "px");
        if run.method == "sampled" || r.reference.kind != Reference::Analytic {
            h += &fig(&diff_name(run), &format!("{cap}: difference"), "map");
        }
        h += "</div>\n";
    }
    h += "</div>\n";
    h
}
