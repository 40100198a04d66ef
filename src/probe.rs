//! The probe: shadow queries at arbitrary receiver points, for tests and other tools.
//!
//! Input CSV: header `x,y,z,nx,ny,nz`, one receiver a line (world position and unit
//! normal). Output CSV: header `point,light,irradiance,visible_fraction,intervals`, one row
//! per point and light (0-based indices), numbers with 17 significant digits; intervals
//! `s0:s1;s2:s3` (empty when fully hidden, and for sampled shadows).

use std::path::Path;

use glam::DVec3;

use crate::render::{prepare_with, primary, shadow_pass_with, RenderError};
use crate::scene::Scene;
use crate::shadows::{Method, PassOptions, Receiver};

/// A malformed points file.
#[derive(Debug, thiserror::Error)]
pub enum ProbeError {
    /// The file could not be read.
    #[error("{}: cannot read the points file ({source}): expected a readable CSV file", .path.display())]
    Io {
        /// The path.
        path: std::path::PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A line is not six finite numbers, or the header is wrong.
    #[error("{}:{line}: {message}", .path.display())]
    Parse {
        /// The path.
        path: std::path::PathBuf,
        /// 1-based line.
        line: usize,
        /// What was wrong and what was expected.
        message: String,
    },
    /// Embree refused the scene.
    #[error(transparent)]
    Render(#[from] RenderError),
}

/// A receiver point of the probe, as given (before any offset).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbePoint {
    /// World position.
    pub x: DVec3,
    /// Unit normal.
    pub n: DVec3,
}

/// The columns of the points CSV, in order.
const POINT_COLUMNS: [&str; 6] = ["x", "y", "z", "nx", "ny", "nz"];

/// Parses the points CSV; `path` is used in messages, which name the 1-based line and
/// what was expected there. Fields are trimmed; blank lines (empty or white space only)
/// are skipped, a UTF-8 byte-order mark (spreadsheets write one) is not part of the header,
/// and a field may be quoted (RFC 4180).
pub fn parse_points(text: &str, path: &Path) -> Result<Vec<ProbePoint>, ProbeError> {
    let err = |line: u64, message: String| ProbeError::Parse {
        path: path.to_path_buf(),
        line: line as usize,
        message,
    };
    // As in the TOML loader, the byte-order mark goes before parsing.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let mut records = reader.records().filter(|r| match r {
        // A line of white space only is a record of one empty field (empty lines the
        // reader skips itself).
        Ok(r) => !(r.len() == 1 && r[0].is_empty()),
        Err(_) => true,
    });
    // A record's position is where the reader began to read it, before the empty lines it
    // skipped: its own line and byte offset are past those.
    let start = |r: &csv::StringRecord| {
        let (mut line, mut at) = r
            .position()
            .map_or((1, 0), |p| (p.line(), p.byte() as usize));
        for b in text.as_bytes()[at..]
            .iter()
            .take_while(|b| matches!(b, b'\n' | b'\r'))
        {
            line += u64::from(*b == b'\n');
            at += 1;
        }
        (line, at)
    };
    // The reader reads from memory and the text is UTF-8, so an error is not expected;
    // should one come, it names its line.
    let failed = |e: csv::Error| {
        let line = e.position().map_or(1, |p| p.line());
        err(line, format!("{e}: expected CSV text"))
    };
    match records.next() {
        Some(Ok(h)) if h.iter().eq(POINT_COLUMNS) => {}
        Some(Ok(h)) => {
            let (line, at) = start(&h);
            let raw = text[at..].lines().next().unwrap_or_default();
            return Err(err(
                line,
                format!("header `{raw}`: expected `x,y,z,nx,ny,nz`"),
            ));
        }
        Some(Err(e)) => return Err(failed(e)),
        None => {
            return Err(err(
                1,
                "empty file: expected the header `x,y,z,nx,ny,nz`".into(),
            ))
        }
    }
    let mut out = Vec::new();
    for record in records {
        let record = record.map_err(failed)?;
        let (line, _) = start(&record);
        if record.len() != 6 {
            return Err(err(
                line,
                format!("{} fields: expected 6 (x,y,z,nx,ny,nz)", record.len()),
            ));
        }
        let mut f = [0.0; 6];
        for (k, s) in record.iter().enumerate() {
            f[k] = match s.parse::<f64>() {
                Ok(x) if x.is_finite() => x,
                _ => {
                    return Err(err(
                        line,
                        format!("field {} `{s}`: expected a finite number", k + 1),
                    ))
                }
            };
        }
        let n = DVec3::new(f[3], f[4], f[5]);
        let len = n.length();
        if len == f64::INFINITY {
            return Err(err(
                line,
                // The fields as written: `{}` of 1e300 would print 301 digits.
                format!(
                    "normal ({}, {}, {}) is too large: its length overflows; expected a unit normal",
                    &record[3], &record[4], &record[5]
                ),
            ));
        }
        if !(len > 0.0) || !len.is_finite() {
            return Err(err(line, "normal is zero: expected a unit normal".into()));
        }
        out.push(ProbePoint {
            x: DVec3::new(f[0], f[1], f[2]),
            n: n / len,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod points_tests {
    use super::*;

    fn parse(text: &str) -> Result<Vec<ProbePoint>, String> {
        parse_points(text, Path::new("p.csv")).map_err(|e| e.to_string())
    }

    #[test]
    fn points_are_read_with_their_normals_made_unit() {
        let p = parse("x,y,z,nx,ny,nz\n1,2,3,0,0,2\n-0.5 , 1e-3,4, 3,4,0\n").unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!(p[0].x, DVec3::new(1.0, 2.0, 3.0));
        assert_eq!(p[0].n, DVec3::Z);
        assert_eq!(p[1].x, DVec3::new(-0.5, 1e-3, 4.0));
        assert_eq!(p[1].n, DVec3::new(0.6, 0.8, 0.0));
    }

    #[test]
    fn bom_blank_lines_crlf_and_quotes_are_accepted() {
        let text = "\u{feff} x, y ,z,nx,ny,nz\r\n\r\n   \n0,0,0,0,0,1\r\n\n\"1\",0,0,0,0,1\n";
        let p = parse(text).unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!(p[1].x, DVec3::X);
    }

    #[test]
    fn errors_name_the_line_and_what_was_expected() {
        let cases = [
            ("", "p.csv:1: empty file: expected the header `x,y,z,nx,ny,nz`"),
            ("\n \n", "p.csv:1: empty file: expected the header `x,y,z,nx,ny,nz`"),
            ("x,y,z\n", "p.csv:1: header `x,y,z`: expected `x,y,z,nx,ny,nz`"),
            ("\nx;y\n", "p.csv:2: header `x;y`: expected `x,y,z,nx,ny,nz`"),
            (
                "x,y,z,nx,ny,nz\n0,0,0,0,0,1\n\n0,0,0,0,1\n",
                "p.csv:4: 5 fields: expected 6 (x,y,z,nx,ny,nz)",
            ),
            (
                "x,y,z,nx,ny,nz\n0,0,abc,0,0,1\n",
                "p.csv:2: field 3 `abc`: expected a finite number",
            ),
            (
                "x,y,z,nx,ny,nz\n0,0,0,0,0,inf\n",
                "p.csv:2: field 6 `inf`: expected a finite number",
            ),
            (
                "x,y,z,nx,ny,nz\n0,0,0,0,0,\n",
                "p.csv:2: field 6 ``: expected a finite number",
            ),
            (
                "x,y,z,nx,ny,nz\n0,0,0,0,0,0\n",
                "p.csv:2: normal is zero: expected a unit normal",
            ),
            (
                "x,y,z,nx,ny,nz\n0,0,0,1e300,1e300,0\n",
                "p.csv:2: normal (1e300, 1e300, 0) is too large: its length overflows; expected a unit normal",
            ),
        ];
        for (text, want) in cases {
            assert_eq!(parse(text).unwrap_err(), want, "{text:?}");
        }
    }
}

/// How the probe computes shadows.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeOptions {
    /// The shadow method (analytic: with its clipper and resolution, see
    /// `SelectionOptions::for_points`).
    pub method: Method,
    /// Move each point by exactly this distance along its normal; None applies the
    /// renderer's receiver offset.
    pub offset: Option<f64>,
}

/// One row of the probe's answer: a point and a light.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeRow {
    /// The point's index (0-based, in input order).
    pub point: usize,
    /// The light's index (0-based, in scene order).
    pub light: usize,
    /// E at the point as given (the light's intensity times the integral; no colour).
    pub irradiance: f64,
    /// Visible part of the light's length (sampled: the fraction of samples above the
    /// horizon that see the point).
    pub visible_fraction: f64,
    /// Visible intervals of the light parameter (analytic; empty for sampled shadows and
    /// where the light is wholly hidden).
    pub intervals: Vec<[f64; 2]>,
}

/// `x` with a negative zero turned into +0 (IEEE: -0 + 0 = +0), so that the CSV never
/// prints `-0` for a quantity that is zero (an unlit point, an interval's start).
#[inline]
pub fn no_neg_zero(x: f64) -> f64 {
    x + 0.0
}

/// Runs the probe: the renderer's shadow pass (`render::shadow_pass_with`) at the given
/// points, one row per point and light, point-major. Visibility is tested from the moved
/// point (the renderer's offset, or exactly `opts.offset`); the irradiance kernel is
/// evaluated at the point as given.
pub fn probe(
    scene: &Scene,
    points: &[ProbePoint],
    opts: &ProbeOptions,
) -> Result<Vec<ProbeRow>, ProbeError> {
    crate::render::check_range(scene)?;
    let receivers: Vec<Receiver> = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            // The renderer's receiver by default (offset, then rounded to Embree's f32
            // origin); exactly the distance asked for otherwise.
            let x = match opts.offset {
                Some(d) => p.x + d * p.n,
                None => {
                    let d = primary::point_offset(scene, p.x, p.n);
                    scene.origin + primary::snap_f32(p.x - scene.origin + d * p.n)
                }
            };
            Receiver::free(x, p.n, i as u64)
        })
        .collect();
    let kernel_at: Vec<DVec3> = points.iter().map(|p| p.x).collect();
    let sampled = matches!(opts.method, Method::Sampled { .. });
    let prepared = prepare_with(scene, sampled).map_err(RenderError::from)?;
    let pass = PassOptions {
        keep_intervals: !sampled,
        kernel_at: Some(&kernel_at),
        ..Default::default()
    };
    let r = shadow_pass_with(scene, &prepared, &receivers, &opts.method, &pass)?;
    let nl = scene.lights.len();
    let mut rows = Vec::with_capacity(points.len() * nl);
    for point in 0..points.len() {
        for light in 0..nl {
            let k = point * nl + light;
            rows.push(ProbeRow {
                point,
                light,
                irradiance: r.irradiance[k],
                visible_fraction: r.visible_fraction[k],
                intervals: r.intervals.as_ref().map_or(Vec::new(), |iv| iv[k].clone()),
            });
        }
    }
    Ok(rows)
}

/// The probe's output CSV: header `point,light,irradiance,visible_fraction,intervals`,
/// numbers with 17 significant digits, intervals `s0:s1;s2:s3`.
pub fn csv(rows: &[ProbeRow]) -> String {
    let e17 = |x: f64| format!("{:.17e}", no_neg_zero(x));
    let mut w = ::csv::Writer::from_writer(Vec::new());
    // Writing into a Vec cannot fail.
    let _ = w.write_record([
        "point",
        "light",
        "irradiance",
        "visible_fraction",
        "intervals",
    ]);
    for r in rows {
        let ivs: Vec<String> = r
            .intervals
            .iter()
            .map(|iv| format!("{}:{}", e17(iv[0]), e17(iv[1])))
            .collect();
        let _ = w.write_record([
            r.point.to_string(),
            r.light.to_string(),
            e17(r.irradiance),
            e17(r.visible_fraction),
            ivs.join(";"),
        ]);
    }
    w.into_inner()
        .ok()
        .and_then(|b| String::from_utf8(b).ok())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_zero_prints_as_zero() {
        assert_eq!(
            format!("{:.17e}", no_neg_zero(-0.0)),
            format!("{:.17e}", 0.0)
        );
        assert!(!format!("{:.17e}", no_neg_zero(-0.0)).starts_with('-'));
        assert_eq!(no_neg_zero(-1.5), -1.5);
        assert_eq!(no_neg_zero(2.0), 2.0);
    }
}
