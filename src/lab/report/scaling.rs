//! Buffer build time and memory against triangle count: a scene of random blocks scaled
//! from 10^4 to 10^6 triangles, rendered with analytic shadows, with the slope of build
//! time against triangle count on a log-log scale (1 means linear).

use std::time::Instant;

use glam::DVec3;

use super::error::ReportError;
use crate::light::{Emission, LinearLight};
use crate::machine;
use crate::render;
use crate::scene::{generators, Camera, RenderSettings, Scene};
use crate::shadows::{Method, Selection, SelectionOptions};

/// What to measure.
#[derive(Clone, Debug, PartialEq)]
pub struct ScalingOptions {
    /// Target triangle counts, each from [`MIN_TRIANGLES`] to [`MAX_TRIANGLES`] (the blocks
    /// generator makes [`blocks_triangles`] of them: 12 n^2, n rounded).
    pub triangles: Vec<usize>,
    /// Image size.
    pub width: u32,
    /// Image size.
    pub height: u32,
    /// Buffer resolution.
    pub sectors: u32,
    /// Buffer resolution.
    pub bands: u32,
}

impl Default for ScalingOptions {
    fn default() -> Self {
        ScalingOptions {
            triangles: vec![10_000, 100_000, 1_000_000],
            width: 640,
            height: 480,
            sectors: 360,
            bands: 25,
        }
    }
}

/// One scene size.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ScalingRow {
    /// Triangles in the scene.
    pub triangles: usize,
    /// Buffer build, seconds.
    pub build_s: f64,
    /// Queries and integration, seconds.
    pub query_s: f64,
    /// build_s / (build_s + query_s).
    pub build_fraction: f64,
    /// Entries stored.
    pub entries: usize,
    /// Bytes held by the buffer.
    pub bytes: usize,
    /// Bytes of one stored entry (the cell lists only).
    pub entry_bytes: usize,
    /// Peak resident set size of the process so far (VmHWM), bytes; 0 where unknown.
    pub peak_rss: u64,
}

/// All sizes, with the fitted slope.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ScalingResult {
    /// One row per size, in increasing size.
    pub rows: Vec<ScalingRow>,
    /// Least-squares slope of log(build_s) against log(triangles).
    pub slope: f64,
    /// CPU model.
    pub cpu: String,
    /// Worker threads.
    pub threads: usize,
}

/// Fewest triangles a scaling scene is asked for: one block, 12 triangles.
pub const MIN_TRIANGLES: usize = 12;
/// Most triangles a scaling scene is asked for: the generators' limit per mesh
/// ([`generators::MAX_TRIANGLES`], 20 000 000).
pub const MAX_TRIANGLES: usize = generators::MAX_TRIANGLES as usize;

/// The side n of the blocks scene for about `triangles` triangles (12 n^2 of them): the
/// nearest whole n, at least 1 and at most the largest n whose 12 n^2 triangles are within
/// [`MAX_TRIANGLES`] (1290: 19 969 200 triangles), so that every count up to
/// [`MAX_TRIANGLES`] makes a scene the generator accepts (20 000 000 would round to 1291,
/// 20 000 172 triangles).
pub fn blocks_side(triangles: usize) -> u32 {
    let fits = |n: u64| 12 * n * n <= MAX_TRIANGLES as u64;
    let mut max = (MAX_TRIANGLES as f64 / 12.0).sqrt() as u64;
    while fits(max + 1) {
        max += 1;
    }
    while !fits(max) {
        max -= 1;
    }
    ((triangles as f64 / 12.0).sqrt().round() as u64).clamp(1, max) as u32
}

/// The triangles of the blocks scene [`blocks_scene`] makes for `triangles`: 12 n^2 with n
/// from [`blocks_side`].
pub fn blocks_triangles(triangles: usize) -> usize {
    12 * (blocks_side(triangles) as usize).pow(2)
}

/// Checks a requested triangle count: from [`MIN_TRIANGLES`] to [`MAX_TRIANGLES`], the range
/// `penumbra scaling --triangles` advertises. Returns the scene's own count,
/// [`blocks_triangles`], which is within the generator's limit for every count in the range.
pub fn check_triangles(triangles: usize) -> Result<usize, ReportError> {
    if !(MIN_TRIANGLES..=MAX_TRIANGLES).contains(&triangles) {
        return Err(ReportError::Options(format!(
            "--triangles {triangles}: expected counts from {MIN_TRIANGLES} to {MAX_TRIANGLES}"
        )));
    }
    Ok(blocks_triangles(triangles))
}

/// The blocks scene with about `triangles` triangles ([`blocks_triangles`]: 12 n^2): n x n
/// closed columns (with gaps, so that each stays a separate closed box) under one tube
/// light, on a 3 x 3 footprint.
pub fn blocks_scene(triangles: usize, width: u32, height: u32) -> Result<Scene, ReportError> {
    let n = i64::from(blocks_side(triangles));
    let cell = 3.0 / n as f64;
    let mut params = toml::Table::new();
    params.insert("n".into(), toml::Value::Integer(n));
    params.insert("cell".into(), toml::Value::Float(cell));
    params.insert("gap".into(), toml::Value::Float(0.15 * cell));
    params.insert("min_height".into(), toml::Value::Float(0.02));
    params.insert("max_height".into(), toml::Value::Float(0.3));
    params.insert("seed".into(), toml::Value::Integer(5));
    let mut mesh =
        generators::generate("blocks", &params).map_err(|e| ReportError::Options(e.to_string()))?;
    mesh.closed = mesh.is_closed_manifold();
    let light = LinearLight::new(
        DVec3::new(-1.0, 0.2, 2.5),
        DVec3::new(1.0, 0.2, 2.5),
        [1.0; 3],
        4.0,
        Emission::Tube,
    )
    .map_err(|e| ReportError::Options(e.to_string()))?;
    Ok(Scene {
        camera: Camera {
            eye: DVec3::new(2.5, -3.5, 3.5),
            look_at: DVec3::new(0.0, 0.0, 0.1),
            up: DVec3::Z,
            fov_deg: 40.0,
            width,
            height,
        },
        lights: vec![light],
        meshes: vec![mesh],
        render: RenderSettings::default(),
        origin: DVec3::ZERO,
    })
}

/// Renders the blocks scene at each size with analytic shadows and measures the buffer.
pub fn scaling(
    opts: &ScalingOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<ScalingResult, ReportError> {
    let mut rows = Vec::new();
    let mut sizes = opts.triangles.clone();
    sizes.sort_unstable();
    for &t in &sizes {
        check_triangles(t)?;
    }
    for &t in &sizes {
        progress(t);
        let scene = blocks_scene(t, opts.width, opts.height)?;
        let mut scene = scene;
        (scene.render.sectors, scene.render.bands) = (opts.sectors, opts.bands);
        let method = Method::Analytic {
            selection: Selection::Rob,
            opts: SelectionOptions::for_camera(&scene, true, crate::limits::DEFAULT_GRID),
        };
        let start = Instant::now();
        let (_, report) = render::render(&scene, &method, 1, &|_| {})
            .map_err(|e| ReportError::Options(e.to_string()))?;
        let _ = start.elapsed();
        let b = report
            .shadows
            .builds
            .first()
            .cloned()
            .flatten()
            .unwrap_or_default();
        let (build_s, query_s) = (report.timings.shadow_build_s, report.timings.shadows_s);
        rows.push(ScalingRow {
            triangles: scene.triangle_count(),
            build_s,
            query_s,
            build_fraction: build_s / (build_s + query_s).max(1e-12),
            entries: b.entries,
            bytes: b.bytes,
            entry_bytes: crate::rob::ENTRY_BYTES,
            peak_rss: machine::peak_rss(),
        });
    }
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.build_s > 0.0)
        .map(|r| ((r.triangles as f64).ln(), r.build_s.ln()))
        .collect();
    let k = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / k,
        pts.iter().map(|p| p.1).sum::<f64>() / k,
    );
    let num: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let den: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    Ok(ScalingResult {
        rows,
        slope: if den > 0.0 { num / den } else { f64::NAN },
        cpu: machine::cpu_model(),
        threads: rayon::current_num_threads(),
    })
}

/// The result as a table.
pub fn scaling_table(r: &ScalingResult) -> String {
    let mut s = format!(
        "machine: {}, {} threads\n| triangles | build s | query s | build share | entries | MiB | bytes/entry | peak RSS MiB |\n|---|---|---|---|---|---|---|---|\n",
        r.cpu, r.threads
    );
    for row in &r.rows {
        s += &format!(
            "| {} | {:.3} | {:.3} | {:.0}% | {} | {:.1} | {} | {:.0} |\n",
            row.triangles,
            row.build_s,
            row.query_s,
            100.0 * row.build_fraction,
            row.entries,
            row.bytes as f64 / (1 << 20) as f64,
            row.entry_bytes,
            row.peak_rss as f64 / (1 << 20) as f64
        );
    }
    if r.slope.is_finite() {
        s += &format!(
            "slope of log(build time) against log(triangles): {:.2}\n",
            r.slope
        );
    } else {
        // The counts rounded to one blocks scene (or one size was given): no line to fit.
        s += "slope of log(build time) against log(triangles): none (needs two distinct scene sizes; counts round to blocks scenes of 12 n^2 triangles)\n";
    }
    s
}
