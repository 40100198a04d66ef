//! The renderer, and the one pipeline every command drives: Embree primary visibility
//! (`prepare`, `primary::trace`), one shadow method over the receivers (`shadow_pass_with`:
//! irradiance E and the glossy term S of every receiver and light), Lambert and glossy
//! shading of the frame (`shade`).
//!
//! `render` runs the phases tile by tile into an image; `compare` and `stats` share one
//! primary pass between methods and time the rest with `timing`; `probe` runs the shadow
//! pass at given points. They differ only in what they time and write.

pub mod camera;
pub mod crop;
pub mod merge;
pub mod output;
pub mod primary;
pub mod tiles;
pub mod timing;

// One phase a file: `prepare` (Embree), `pass` (the shadow pass), `shade`, `report` (the
// timings and the summary); this file runs them, tile by tile, within the render's limits.
mod pass;
pub mod passes;
mod prepare;
mod report;
mod shade;

use std::time::Instant;

use crate::conventional::ResolutionError;
use crate::embree::{self, EmbreeError};
use crate::scene::Scene;
use crate::shadows::{analytic, sampled, Method, PassOptions, ShadowResult};

pub use crop::{Crop, CropError, Placement};
pub use output::{Frame, OutputError};
pub use pass::*;
pub use passes::Passes;
pub use prepare::*;
pub use primary::GBuffer;
pub use report::*;
pub use shade::*;

/// A phase of a render, for progress reports: `(stage, done, total)` in the stage's own
/// units.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Primary rays, in image rows.
    Primary,
    /// The shadow pass, in receiver-light pairs (analytic: builds included, streamed
    /// inside the pass).
    Shadows,
    /// Shading, in pixels (0 of 1, then 1 of 1).
    Shading,
}

impl Stage {
    /// The stage in words, for a progress bar.
    pub fn describe(self) -> &'static str {
        match self {
            Stage::Primary => "primary rays (rows)",
            Stage::Shadows => "shadows (receiver-lights)",
            Stage::Shading => "shading",
        }
    }
}

/// Why a render failed.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// Embree refused the scene.
    #[error("embree: {0}")]
    Embree(#[from] EmbreeError),
    /// A candidate-selection structure's resolution is out of range.
    #[error(transparent)]
    Resolution(#[from] ResolutionError),
    /// A light's or the ambient's value overflows the image's f32 range.
    #[error("{0}: expected values whose products stay finite in f32 (at most 3.4e38)")]
    Overflow(String),
    /// A light reaches too far against the size of the meshes for the shadow methods'
    /// rounding margin ([`crate::light::MAX_REACH_OVER_EXTENT`]).
    #[error("light {light}: {source}")]
    Reach {
        /// The light, from 1.
        light: usize,
        /// [`crate::light::LightError::Reach`].
        source: crate::light::LightError,
    },
    /// The render would not fit in memory (estimated before allocating).
    #[error(transparent)]
    TooLarge(#[from] tiles::TooLarge),
    /// The crop of [`render_region`] is empty or leaves the image.
    #[error(transparent)]
    Crop(#[from] CropError),
    /// The render was stopped through its cancel flag ([`RenderOptions::cancel`]).
    #[error("the render was cancelled before it finished: expected no cancel request")]
    Cancelled,
}

/// How a render bounds its memory.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Limits {
    /// Pixel samples per tile at most ([`tiles::tile_samples`] by default).
    pub tile_samples: Option<u64>,
    /// Bytes the render may allocate beyond the scene (its textures, which the render
    /// decodes, included), and where that figure comes from;
    /// None: the memory available ([`tiles::available_memory`]).
    pub memory: Option<(u64, String)>,
}

/// Renders `scene` with `method`, `spp` samples per pixel, within the default [`Limits`].
/// `progress` is called with the number of rows finished by the primary pass (see
/// `render_staged` for the whole render).
pub fn render(
    scene: &Scene,
    method: &Method,
    spp: u32,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<(Frame, RenderReport), RenderError> {
    let last = std::sync::atomic::AtomicU64::new(0);
    render_staged(scene, method, spp, &|stage, done, _| {
        if stage == Stage::Primary {
            let before = last.fetch_max(done, std::sync::atomic::Ordering::Relaxed);
            if done > before {
                progress(done - before);
            }
        }
    })
}

/// `render`, reporting progress over the whole render: `progress(stage, done, total)` for
/// the primary rays (rows), the shadow pass (receivers, or receiver-light pairs for
/// analytic shadows, whose builds are streamed inside it) and the shading, tile by tile.
pub fn render_staged(
    scene: &Scene,
    method: &Method,
    spp: u32,
    progress: &(dyn Fn(Stage, u64, u64) + Sync),
) -> Result<(Frame, RenderReport), RenderError> {
    render_within(scene, method, spp, &Limits::default(), progress)
}

/// As [`render_staged`], tile by tile ([`tiles`]): checks the memory estimate against
/// `limits.memory` before allocating anything, then for each tile traces its primary rays,
/// runs the shadow pass over its receivers and shades it into the frame. The image is the
/// same bit for bit whatever the tile size.
pub fn render_within(
    scene: &Scene,
    method: &Method,
    spp: u32,
    limits: &Limits,
    progress: &(dyn Fn(Stage, u64, u64) + Sync),
) -> Result<(Frame, RenderReport), RenderError> {
    let full = Crop::full(scene.camera.width, scene.camera.height);
    render_region(scene, method, spp, limits, full, progress)
}

/// As [`render_within`], of the pixels of `crop` alone: the frame returned is the crop's
/// (`crop.width()` x `crop.height()`), and its pixels are the same bit for bit as the
/// same pixels of the full render, whatever the thread count and the tiling. Only the
/// crop's pixels are traced (to the 16-sample packet boundaries of the full render's rows,
/// at most 15 samples more a row, dropped before the shadow pass), and only their
/// receivers gather occluders, build the shadow buffers and query them: a crop costs its
/// share of the frame, plus one Embree scene and one buffer build per light of its own.
/// Progress counts the crop's rows. Refused ([`RenderError::Crop`]) when the crop is empty
/// or leaves the image.
pub fn render_region(
    scene: &Scene,
    method: &Method,
    spp: u32,
    limits: &Limits,
    crop: Crop,
    progress: &(dyn Fn(Stage, u64, u64) + Sync),
) -> Result<(Frame, RenderReport), RenderError> {
    let opts = RenderOptions {
        limits: limits.clone(),
        crop: Some(crop),
        ..Default::default()
    };
    render_with(scene, method, spp, &opts, progress).map(|r| (r.frame, r.report))
}

/// What [`render_with`] does besides the image: its limits, the region it renders, the
/// passes it keeps and the flag that stops it.
#[derive(Clone, Debug, Default)]
pub struct RenderOptions<'a> {
    /// How the render bounds its memory.
    pub limits: Limits,
    /// The pixels rendered (None: the whole frame), as [`render_region`] renders them.
    pub crop: Option<Crop>,
    /// Keep the per-pixel passes (AOVs, [`Passes`]) besides the image; the image is the
    /// same bit for bit either way.
    pub passes: bool,
    /// Stop early when this flag becomes true (another thread sets it, e.g. on Ctrl-C):
    /// the render then returns [`RenderError::Cancelled`]. It is polled before each tile,
    /// between a tile's phases, and within the shadow pass between batches of receivers
    /// (analytic: 4,096 receivers of one light, and between lights; sampled: a batch).
    pub cancel: Option<&'a std::sync::atomic::AtomicBool>,
}

/// A finished render: the image, the passes when asked for, and the report.
#[derive(Clone, Debug)]
pub struct Rendered {
    /// The image (linear RGB).
    pub frame: Frame,
    /// The per-pixel passes, when [`RenderOptions::passes`] asked for them.
    pub passes: Option<Passes>,
    /// Timings and counts.
    pub report: RenderReport,
}

/// The render of [`render_within`] with its options: the region ([`render_region`]), the
/// passes ([`Passes`]: irradiance and visible fraction per light, position, normal, albedo,
/// coverage; the crop's) computed from the same primary and shadow passes as the image,
/// and a cancel flag.
pub fn render_with(
    scene: &Scene,
    method: &Method,
    spp: u32,
    opts: &RenderOptions,
    progress: &(dyn Fn(Stage, u64, u64) + Sync),
) -> Result<Rendered, RenderError> {
    let crop = opts
        .crop
        .unwrap_or_else(|| Crop::full(scene.camera.width, scene.camera.height));
    let limits = &opts.limits;
    let cancelled = || {
        opts.cancel
            .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
    };
    let check = || {
        if cancelled() {
            Err(RenderError::Cancelled)
        } else {
            Ok(())
        }
    };
    let spp = spp.max(1);
    let (w, h) = (scene.camera.width, scene.camera.height);
    let crop = crop.check(w, h)?;
    check_range(scene)?;
    tiles::check_region(scene, spp, crop.pixels(), limits.memory.clone())?;
    // The textures are decoded once the estimate that counts them is checked, before any
    // ray samples them (elsewhere, as in `probe`, on first use); one that cannot be is a
    // warning and its meshes' Kd.
    scene.decode_textures();
    let prepared = prepare_with(scene, matches!(method, Method::Sampled { .. }))?;
    let (cw, ch) = (crop.width(), crop.height());
    let max = limits
        .tile_samples
        .unwrap_or_else(|| tiles::tile_samples(scene.lights.len()));
    let mut timings = Timings {
        embree_s: prepared.build_s,
        ..Default::default()
    };
    let mut pixels = Vec::with_capacity(crop.pixels() as usize);
    let mut passes = opts
        .passes
        .then(|| Passes::with_capacity(cw, ch, scene.lights.len()));
    let mut stats = crate::shadows::ShadowStats::default();
    let mut receiver_count = 0;
    let rows = ch as u64;
    let done_rows = std::sync::atomic::AtomicU64::new(0);
    progress(Stage::Primary, 0, rows);
    for tile in tiles::plan(cw, ch, spp, max) {
        check()?;
        let t = Instant::now();
        let g = trace_tile(scene, &prepared, spp, crop, tile, &|| {
            let d = done_rows.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(Stage::Primary, d, rows);
        });
        timings.primary_s += t.elapsed().as_secs_f64();
        let (receivers, index) = g.receivers();
        let t = Instant::now();
        check()?;
        let pass = PassOptions {
            progress: &|d, t| progress(Stage::Shadows, d, t),
            ..Default::default()
        };
        let shadows =
            shadow_pass_cancellable(scene, &prepared, &receivers, method, &pass, &cancelled)?;
        check()?;
        let shadow_total = t.elapsed().as_secs_f64();
        timings.shadow_build_s += shadows.stats.build_s;
        timings.shadows_s += (shadow_total - shadows.stats.build_s).max(0.0);
        let t = Instant::now();
        progress(Stage::Shading, 0, 1);
        pixels.extend(shade(scene, &g, &index, &shadows).pixels);
        if let Some(p) = passes.as_mut() {
            p.extend(&g, &index, &shadows);
        }
        progress(Stage::Shading, 1, 1);
        timings.shading_s += t.elapsed().as_secs_f64();
        receiver_count += receivers.len();
        merge_stats(&mut stats, shadows.stats);
    }
    let report = RenderReport {
        timings,
        receivers: receiver_count,
        pixels: crop.pixels() as usize,
        threads: rayon::current_num_threads(),
        method: method.clone(),
        shadows: stats,
    };
    let frame = Frame {
        width: cw,
        height: ch,
        pixels,
    };
    Ok(Rendered {
        frame,
        passes,
        report,
    })
}

/// The primary pass of one tile of `crop`: its pieces of crop rows traced (out to the full
/// render's packet boundaries, so that every ray meets Embree in the packet it meets in a
/// whole frame) and the wanted samples kept, in crop order; `row_done` once per crop row
/// ended.
fn trace_tile(
    scene: &Scene,
    prepared: &Prepared,
    spp: u32,
    crop: Crop,
    tile: std::ops::Range<usize>,
    row_done: &(dyn Fn() + Sync),
) -> GBuffer {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let spp_us = spp as usize;
    let wanted = primary::spans(crop, tile);
    let traced: Vec<_> = wanted.iter().map(|s| s.aligned(w, spp)).collect();
    let (all, all_lamps) = primary::trace_spans(
        scene,
        &prepared.embree,
        &prepared.geom_mesh,
        spp,
        &traced,
        &|i| {
            if wanted[i].x1 == crop.x1 {
                row_done();
            }
        },
    );
    // The wanted samples alone, in crop order (all of them when nothing was added).
    let (samples, lamps) = if wanted == traced {
        (all, all_lamps)
    } else {
        let n: usize = wanted.iter().map(|s| (s.x1 - s.x0) as usize * spp_us).sum();
        let (mut samples, mut lamps) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let mut at = 0;
        for (s, a) in wanted.iter().zip(&traced) {
            let from = at + (s.x0 - a.x0) as usize * spp_us;
            let to = from + (s.x1 - s.x0) as usize * spp_us;
            samples.extend_from_slice(&all[from..to]);
            lamps.extend_from_slice(&all_lamps[from..to]);
            at += (a.x1 - a.x0) as usize * spp_us;
        }
        (samples, lamps)
    };
    GBuffer {
        width: w,
        height: h,
        spp,
        samples,
        lamps,
    }
}

/// Refuses, before any work, values whose products overflow the frame's f32: a light whose
/// intensity x length x colour, or an ambient or background that is not finite in f32
/// (`ambient = 1e308` is infinite once stored), would write inf or NaN pixels; and a light
/// that reaches too far against the meshes' size, whose shadows and irradiance the
/// receiver offset would make wrong ([`LinearLight::check_reach`](crate::light::LinearLight::check_reach)).
pub fn check_range(scene: &Scene) -> Result<(), RenderError> {
    for (i, l) in scene.lights.iter().enumerate() {
        if let Err(p) = l.check_power() {
            let c = l.color.iter().cloned().fold(0.0, f64::max);
            return Err(RenderError::Overflow(format!(
                "light {}: intensity {} x length {} x colour {c} = {p:e}",
                i + 1,
                l.intensity,
                l.length(),
            )));
        }
    }
    let (lo, hi) = scene.mesh_bounds();
    for (i, l) in scene.lights.iter().enumerate() {
        if let Err(source) = l.check_reach(lo, hi) {
            return Err(RenderError::Reach {
                light: i + 1,
                source,
            });
        }
    }
    for (name, v) in [
        ("ambient", scene.render.ambient),
        ("background", scene.render.background),
    ] {
        if v.iter().any(|c| !c.is_finite()) {
            return Err(RenderError::Overflow(format!(
                "[render] {name} = {v:?} (overflows f32)"
            )));
        }
    }
    Ok(())
}
