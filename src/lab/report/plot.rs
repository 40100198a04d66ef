//! The error-against-time plot: log-log RMSE (all pixels, solid; penumbra pixels, thin)
//! against shadow time, one curve per sampling strategy, the analytic run marked. Drawn
//! with plotters: as SVG (text left to the browser's fonts) and as PNG (text rasterised
//! with ab_glyph from the embedded DejaVu Sans, so no system font is needed).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::compare::{CompareResult, Reference, Run};
use super::raster::{encode_png, ensure_font, FONT};

/// Plot size in pixels.
pub const SIZE: (u32, u32) = (900, 600);

/// Curve colours by strategy position.
const COLOURS: [RGBColor; 3] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
];

/// The chart's coordinates: log shadow time against log RMSE.
type LogLog = Cartesian2d<LogCoord<f64>, LogCoord<f64>>;

/// Draws the whole plot on `root`: the axes fitted to the runs, one curve per sampling
/// strategy ([`strategy_curves`]), the analytic run's mark ([`analytic_mark`]) and the
/// legend.
fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, r: &CompareResult) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let ((x0, x1), (y0, y1)) = axis_ranges(r);
    let caption = format!(
        "Error against shadow time (reference: {})",
        r.reference.kind
    );
    let mut chart = ChartBuilder::on(root)
        .caption(caption, (FONT, 20))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(80)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("shadow time (s, median)")
        .y_desc("RMSE (linear radiance)")
        .x_label_formatter(&|v| format!("{v:.0e}"))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(e)?;
    strategy_curves(&mut chart, r)?;
    if let Some(a) = r.runs.iter().find(|x| x.method == "analytic") {
        analytic_mark(&mut chart, r, a, (y0, y1))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 14))
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

/// The axes' ranges, `(time, error)`: from half the least to twice the largest positive
/// value (a log axis cannot show zero), or a fixed range where there is none.
fn axis_ranges(r: &CompareResult) -> ((f64, f64), (f64, f64)) {
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for run in &r.runs {
        let t = run.times.shadow_s;
        if t > 0.0 {
            xs.push(t);
        }
        for v in [Some(run.error.rmse), run.penumbra.map(|p| p.rmse)]
            .into_iter()
            .flatten()
        {
            if v > 0.0 && v.is_finite() {
                ys.push(v);
            }
        }
    }
    let range = |v: &[f64], fallback: (f64, f64)| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if lo.is_finite() && hi.is_finite() {
            (lo / 2.0, hi * 2.0)
        } else {
            fallback
        }
    };
    (range(&xs, (1e-3, 1.0)), range(&ys, (1e-6, 1.0)))
}

/// One curve per sampling strategy, in the order the runs first name them: the error
/// over all pixels (solid, with points) and over penumbra pixels (thin, half tone).
fn strategy_curves<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, LogLog>,
    r: &CompareResult,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let mut strategies = Vec::new();
    for run in &r.runs {
        if let Some(st) = run.strategy {
            if !strategies.contains(&st) {
                strategies.push(st);
            }
        }
    }
    for (i, st) in strategies.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        let pts = |pen: bool| -> Vec<(f64, f64)> {
            r.runs
                .iter()
                .filter(|x| x.strategy == Some(*st))
                .filter_map(|x| {
                    let v = if pen {
                        x.penumbra.map(|p| p.rmse)?
                    } else {
                        x.error.rmse
                    };
                    (v > 0.0 && x.times.shadow_s > 0.0).then_some((x.times.shadow_s, v))
                })
                .collect()
        };
        let all = pts(false);
        chart
            .draw_series(LineSeries::new(all.clone(), c.stroke_width(2)))
            .map_err(e)?
            .label(st.name())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        chart
            .draw_series(all.iter().map(|&p| Circle::new(p, 3, c.filled())))
            .map_err(e)?;
        let pen = pts(true);
        if !pen.is_empty() {
            let cl = c.mix(0.5);
            chart
                .draw_series(LineSeries::new(pen, cl.stroke_width(1)))
                .map_err(e)?
                .label(format!("{} (penumbra)", st.name()))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], cl));
        }
    }
    Ok(())
}

/// The analytic run: a cross at its error (and a smaller one at its penumbra error), or,
/// when its error is zero (it is the reference), a vertical line at its time across the
/// error range `(y0, y1)`.
fn analytic_mark<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, LogLog>,
    r: &CompareResult,
    a: &Run,
    (y0, y1): (f64, f64),
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let t = a.times.shadow_s;
    if a.error.rmse > 0.0 && t > 0.0 {
        chart
            .draw_series(std::iter::once(Cross::new(
                (t, a.error.rmse),
                7,
                BLACK.stroke_width(2),
            )))
            .map_err(e)?
            .label(format!("analytic ({t:.3} s)"))
            .legend(|(x, y)| Cross::new((x + 10, y), 5, BLACK.stroke_width(2)));
        if let Some(p) = a.penumbra.filter(|p| p.rmse > 0.0) {
            chart
                .draw_series(std::iter::once(Cross::new((t, p.rmse), 5, BLACK.mix(0.5))))
                .map_err(e)?;
        }
    } else if t > 0.0 {
        // The analytic image is the reference (zero error): mark its time.
        let label = if r.reference.kind == Reference::Analytic {
            format!("analytic = reference ({t:.3} s)")
        } else {
            format!("analytic ({t:.3} s, error 0)")
        };
        chart
            .draw_series(LineSeries::new(
                vec![(t, y0), (t, y1)],
                BLACK.stroke_width(2),
            ))
            .map_err(e)?
            .label(label)
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    }
    Ok(())
}

/// The plot as an SVG document.
pub fn svg(r: &CompareResult) -> String {
    let mut s = String::new();
    if ensure_font().is_ok() {
        let root = SVGBackend::with_string(&mut s, SIZE).into_drawing_area();
        if let Err(msg) = draw(&root, r) {
            drop(root);
            return format!(
                "<svg xmlns=\"http://www.w3.org/2000/svg\"><text x=\"10\" y=\"20\">plot failed: {}</text></svg>",
                super::escape::html(&msg)
            );
        }
    }
    s
}

/// The plot as PNG bytes.
pub fn png(r: &CompareResult) -> Result<Vec<u8>, String> {
    ensure_font()?;
    let (w, h) = SIZE;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        draw(&root, r)?;
    }
    encode_png(w, h, buf)
}
