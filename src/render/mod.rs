//! The renderer, and the one pipeline every command drives: Embree primary visibility
//! (`prepare`, `primary::trace`), one shadow method over the receivers (`shadow_pass_with`:
//! irradiance E and the glossy term S of every receiver and light), Lambert and glossy
//! shading of the frame (`shade`).
//!
//! `render` runs the phases tile by tile into an image; `compare` and `stats` share one
//! primary pass between methods and time the rest with `timing`; `probe` runs the shadow
//! pass at given points. They differ only in what they time and write.

pub mod camera;
pub mod output;
pub mod primary;
pub mod tiles;
pub mod timing;

use std::time::Instant;

use crate::conventional::ResolutionError;
use crate::embree::{self, EmbreeError};
use crate::scene::Scene;
use crate::shadows::{analytic, sampled, Method, PassOptions, ShadowResult};

pub use output::{Frame, OutputError};
pub use primary::GBuffer;

/// A scene handed to Embree.
pub struct Prepared {
    /// The committed Embree scene of primary visibility: the meshes and the lamps.
    pub embree: embree::Scene,
    /// The meshes alone, for shadow rays, where the scene has lamps (None: `embree` holds
    /// the meshes alone). Lamps are masked out of shadow rays, but curve geometry in a scene
    /// slows Embree's coherent shadow streams severely (docs/performance-log.md, "Embree and
    /// the shadow rays"), so the sampled baseline traces a scene without them.
    pub shadow: Option<embree::Scene>,
    /// Scene mesh of each Embree geometry ID; `meshes.len() + l` for the lamp of light l.
    pub geom_mesh: Vec<usize>,
    /// Seconds to build it.
    pub build_s: f64,
}

impl Prepared {
    /// The scene shadow rays trace: the meshes alone, with the same geometry IDs (and so
    /// the same triangle keys) as in `embree`, since the meshes are added first there.
    pub fn shadow_scene(&self) -> &embree::Scene {
        self.shadow.as_ref().unwrap_or(&self.embree)
    }
}

/// Builds the Embree scenes of all meshes, for any shadow method.
pub fn prepare(scene: &Scene) -> Result<Prepared, EmbreeError> {
    prepare_with(scene, true)
}

/// Builds the Embree scene of primary visibility and, when `shadow_rays` (sampled
/// shadows will trace) and the scene has lamps, the lamp-free scene shadow rays trace
/// (`Prepared::shadow`); without `shadow_rays` that second scene is left out, and
/// `shadow_scene` falls back to the primary scene (correct, the lamps being masked out of
/// shadow rays, but slower).
pub fn prepare_with(scene: &Scene, shadow_rays: bool) -> Result<Prepared, EmbreeError> {
    let t = Instant::now();
    let device = embree::Device::new()?;
    // The meshes in scene order (geometry IDs 0.. for the non-empty ones), the same in
    // both scenes, so that geometry IDs and triangle keys agree between them.
    let meshes = |filter: bool| -> Result<(embree::SceneBuilder, Vec<usize>), EmbreeError> {
        let mut b = device.scene_builder()?;
        // Embree's own default: the high-quality (SAH spatial split) build is far slower at
        // 10^6 triangles for little tracing speed (docs/performance-log.md, "Embree and the
        // shadow rays").
        b.set_build_quality(embree::BuildQuality::Medium);
        b.set_context_filter(filter);
        let mut geom_mesh = Vec::new();
        for (i, m) in scene.meshes.iter().enumerate() {
            if m.indices.is_empty() {
                continue;
            }
            let g = b.add_triangles(&m.positions, &m.indices)? as usize;
            if geom_mesh.len() <= g {
                geom_mesh.resize(g + 1, usize::MAX);
            }
            geom_mesh[g] = i;
        }
        Ok((b, geom_mesh))
    };
    let lamps: Vec<usize> = (0..scene.lights.len())
        .filter(|&li| {
            let r = scene.lights[li].radius as f32;
            r > 0.0 && r.is_finite()
        })
        .collect();
    // Shadow rays trace the meshes with the receiver-exclusion filter; where there are
    // lamps, primary rays trace a scene of their own with them (see `Prepared::shadow`).
    // (Without a second scene, shadow rays would trace this one: it then carries the filter.)
    let (mut b, mut geom_mesh) = meshes(lamps.is_empty() || !shadow_rays)?;
    // The lamps: capsules seen by primary rays only (embree::LAMP_MASK).
    for &li in &lamps {
        let l = &scene.lights[li];
        let rel = |p: glam::DVec3| (p - scene.origin).as_vec3().to_array();
        let g = b.add_capsule(rel(l.a), rel(l.b), l.radius as f32, embree::LAMP_MASK)? as usize;
        if geom_mesh.len() <= g {
            geom_mesh.resize(g + 1, usize::MAX);
        }
        geom_mesh[g] = scene.meshes.len() + li;
    }
    let embree = b.commit()?;
    let shadow = if lamps.is_empty() || !shadow_rays {
        None
    } else {
        Some(meshes(true)?.0.commit()?)
    };
    Ok(Prepared {
        embree,
        shadow,
        geom_mesh,
        build_s: t.elapsed().as_secs_f64(),
    })
}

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

/// Receivers per batch of a sampled pass: enough to keep every thread busy, few enough
/// batches (about 75 on a 640 x 480 image) for a smooth progress bar. Each receiver's
/// result does not depend on the batching.
const SAMPLED_BATCH: usize = 4096;

/// Runs one shadow method over `receivers`, as the renderer does (`PassOptions::default`).
pub fn shadow_pass(
    scene: &Scene,
    prepared: &Prepared,
    receivers: &[crate::shadows::Receiver],
    method: &Method,
) -> Result<ShadowResult, RenderError> {
    shadow_pass_with(scene, prepared, receivers, method, &PassOptions::default())
}

/// The shadow pass of every command: one method over `receivers`, run as `pass` says.
/// None and analytic shadows are `analytic::irradiance` (the one receiver x light loop, lights
/// streamed); sampled shadows trace Embree shadow rays in batches of receivers. Progress
/// counts receiver-light pairs for every method.
pub fn shadow_pass_with(
    scene: &Scene,
    prepared: &Prepared,
    receivers: &[crate::shadows::Receiver],
    method: &Method,
    pass: &PassOptions,
) -> Result<ShadowResult, RenderError> {
    Ok(match method {
        Method::None => analytic::irradiance(scene, receivers, None, pass)?,
        Method::Analytic { selection, opts } => {
            analytic::irradiance(scene, receivers, Some((*selection, opts)), pass)?
        }
        Method::Sampled { samples, sampling } => {
            let nl = scene.lights.len() as u64;
            let total = receivers.len() as u64 * nl;
            (pass.progress)(0, total);
            let mut out = ShadowResult {
                lights: scene.lights.len(),
                ..Default::default()
            };
            for (k, b) in receivers.chunks(SAMPLED_BATCH).enumerate() {
                let at = k * SAMPLED_BATCH;
                out.append(sampled::irradiance_at(
                    prepared.shadow_scene(),
                    scene.origin,
                    &scene.lights,
                    b,
                    pass.kernel_at.map(|x| &x[at..at + b.len()]),
                    *samples,
                    *sampling,
                ));
                (pass.progress)((at + b.len()) as u64 * nl, total);
            }
            out
        }
    })
}

/// Shading: radiance = albedo / pi * sum over lights of colour * E, plus ks * sum over
/// lights of colour * S (the normalised Phong lobe, `specular`), plus albedo * ambient;
/// averaged over each pixel's samples; misses see the background.
pub fn shade(
    scene: &Scene,
    g: &GBuffer,
    sample_of_receiver: &[u32],
    shadows: &ShadowResult,
) -> Frame {
    use rayon::prelude::*;
    let spp = g.spp as usize;
    let nl = shadows.lights;
    // The receiver of each sample (u32::MAX: none), so that pixels shade independently.
    let mut receiver_of = vec![u32::MAX; g.samples.len()];
    for (ri, &si) in sample_of_receiver.iter().enumerate() {
        receiver_of[si as usize] = ri as u32;
    }
    let amb = scene.render.ambient.map(|c| c as f64);
    let bg = scene.render.background.map(|c| c as f64);
    let radiance = |si: usize| -> [f64; 3] {
        let Some(s) = &g.samples[si] else {
            return match g.lamps.get(si) {
                Some(&l) if l > 0 => scene.lights[l as usize - 1].lamp_radiance(),
                _ => bg,
            };
        };
        let ri = receiver_of[si];
        if ri == u32::MAX {
            return [0.0; 3];
        }
        let mut e = [0f64; 3];
        let mut sp = [0f64; 3];
        let glossy = s.receiver.gloss.is_active() && !shadows.specular.is_empty();
        for (li, l) in scene.lights.iter().enumerate() {
            let v = shadows.irradiance[ri as usize * nl + li];
            for (ec, lc) in e.iter_mut().zip(l.color) {
                *ec += lc * v;
            }
            if glossy {
                let v = shadows.specular[ri as usize * nl + li];
                for (sc, lc) in sp.iter_mut().zip(l.color) {
                    *sc += lc * v;
                }
            }
        }
        [0, 1, 2].map(|c| {
            s.albedo[c] as f64 * (e[c] / std::f64::consts::PI + amb[c])
                + s.specular[c] as f64 * sp[c]
        })
    };
    let pixels = (0..g.samples.len() / spp.max(1))
        .into_par_iter()
        .with_min_len(1024)
        .map(|px| {
            let mut sum = [0f64; 3];
            for si in px * spp..(px + 1) * spp {
                for (sc, vc) in sum.iter_mut().zip(radiance(si)) {
                    *sc += vc;
                }
            }
            sum.map(|v| (v / spp as f64) as f32)
        })
        .collect();
    Frame {
        width: g.width,
        height: g.height,
        pixels,
    }
}

/// Seconds spent in each phase of a render.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Timings {
    /// Scene load (set by the caller).
    pub load_s: f64,
    /// Embree scene build.
    pub embree_s: f64,
    /// Primary rays.
    pub primary_s: f64,
    /// Shadow structures (buffer build).
    pub shadow_build_s: f64,
    /// Shadows (queries and integration, or shadow rays).
    pub shadows_s: f64,
    /// Shading.
    pub shading_s: f64,
    /// Writing the image (set by the caller).
    pub write_s: f64,
}

/// Everything a render reports besides its image.
#[derive(Clone, Debug)]
pub struct RenderReport {
    /// Phase timings.
    pub timings: Timings,
    /// The shadow pass's statistics.
    pub shadows: crate::shadows::ShadowStats,
    /// Pixel samples that hit a surface.
    pub receivers: usize,
    /// Pixels.
    pub pixels: usize,
    /// Threads used.
    pub threads: usize,
    /// The method used.
    pub method: Method,
}

impl RenderReport {
    /// A human-readable summary: phase times and, for analytic shadows, the buffer's
    /// counters as averages per pixel.
    pub fn summary(&self) -> String {
        let t = &self.timings;
        let mut s = String::new();
        let px = self.pixels.max(1) as f64;
        s += &format!(
            "penumbra: {} pixels, {} receivers, {} threads, {}\n",
            self.pixels,
            self.receivers,
            self.threads,
            self.method.describe()
        );
        s += &format!(
            "  scene load {:.3} s | embree build {:.3} s | primary {:.3} s | shadow build {:.3} s | shadows {:.3} s | shading {:.3} s | write {:.3} s\n",
            t.load_s, t.embree_s, t.primary_s, t.shadow_build_s, t.shadows_s, t.shading_s, t.write_s
        );
        let c = &self.shadows.counters;
        if c.receivers > 0 {
            s += &format!(
                "  per pixel: spans tested {:.2}, passed the five formulas {:.2}, hid part of the light {:.2}\n",
                c.tested as f64 / px,
                c.passed as f64 / px,
                c.hid as f64 / px
            );
        }
        if self.shadows.rays > 0 {
            s += &format!(
                "  shadow rays {} ({:.2} M/s wall)\n",
                self.shadows.rays,
                self.shadows.rays as f64 / self.timings.shadows_s.max(1e-9) / 1e6
            );
        }
        for (i, b) in self.shadows.builds.iter().enumerate() {
            match b {
                Some(b) => {
                    s += &format!(
                        "  light {}: {} triangles ({} culled, {} edge-on), {} pieces, {} spans, {} entries in {} cells, {:.1} MiB, built in {:.3} s\n",
                        i + 1,
                        b.triangles,
                        b.culled,
                        b.edge_on,
                        b.pieces,
                        b.spans,
                        b.entries,
                        b.cells_filled,
                        b.bytes as f64 / (1 << 20) as f64,
                        b.build_s
                    );
                }
                None if matches!(self.method, Method::Analytic { .. }) => {
                    s += &format!(
                        "  light {}: no occluder can shadow a receiver; no buffer kept\n",
                        i + 1
                    );
                }
                None => {}
            }
        }
        s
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
    #[error(
        "light {light} reaches {ratio:.3e} times the meshes' extent ({extent:.3e} across): \
         expected lights within {max:e} times it, where the receiver offset (1.1e-13 of the \
         scene's size) stays below 1.1e-6 of the geometry; shorten the light or bring it nearer"
    )]
    Reach {
        /// The light, from 1.
        light: usize,
        /// The scene's size with that light over the meshes' diagonal.
        ratio: f64,
        /// The meshes' diagonal.
        extent: f64,
        /// The largest ratio accepted.
        max: f64,
    },
    /// The render would not fit in memory (estimated before allocating).
    #[error(transparent)]
    TooLarge(#[from] tiles::TooLarge),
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
    let spp = spp.max(1);
    check_range(scene)?;
    tiles::check(scene, spp, limits.memory.clone())?;
    // The textures are decoded once the estimate that counts them is checked, before any
    // ray samples them (elsewhere, as in `probe`, on first use); one that cannot be is a
    // warning and its meshes' Kd.
    scene.decode_textures();
    let prepared = prepare_with(scene, matches!(method, Method::Sampled { .. }))?;
    let (w, h) = (scene.camera.width, scene.camera.height);
    let max = limits
        .tile_samples
        .unwrap_or_else(|| tiles::tile_samples(scene.lights.len()));
    let mut timings = Timings {
        embree_s: prepared.build_s,
        ..Default::default()
    };
    let mut pixels = Vec::with_capacity(w as usize * h as usize);
    let mut stats = crate::shadows::ShadowStats::default();
    let mut receiver_count = 0;
    let rows = h as u64;
    let done_rows = std::sync::atomic::AtomicU64::new(0);
    progress(Stage::Primary, 0, rows);
    for tile in tiles::plan(w, h, spp, max) {
        let t = Instant::now();
        let (samples, lamps) = primary::trace_pixels(
            scene,
            &prepared.embree,
            &prepared.geom_mesh,
            spp,
            tile,
            &|n| {
                let d = done_rows.fetch_add(n, std::sync::atomic::Ordering::Relaxed) + n;
                progress(Stage::Primary, d, rows);
            },
        );
        let g = GBuffer {
            width: w,
            height: h,
            spp,
            samples,
            lamps,
        };
        timings.primary_s += t.elapsed().as_secs_f64();
        let (receivers, index) = g.receivers();
        let t = Instant::now();
        let pass = PassOptions {
            progress: &|d, t| progress(Stage::Shadows, d, t),
            ..Default::default()
        };
        let shadows = shadow_pass_with(scene, &prepared, &receivers, method, &pass)?;
        let shadow_total = t.elapsed().as_secs_f64();
        timings.shadow_build_s += shadows.stats.build_s;
        timings.shadows_s += (shadow_total - shadows.stats.build_s).max(0.0);
        let t = Instant::now();
        progress(Stage::Shading, 0, 1);
        pixels.extend(shade(scene, &g, &index, &shadows).pixels);
        progress(Stage::Shading, 1, 1);
        timings.shading_s += t.elapsed().as_secs_f64();
        receiver_count += receivers.len();
        merge_stats(&mut stats, shadows.stats);
    }
    let report = RenderReport {
        timings,
        receivers: receiver_count,
        pixels: (w * h) as usize,
        threads: rayon::current_num_threads(),
        method: method.clone(),
        shadows: stats,
    };
    let frame = Frame {
        width: w,
        height: h,
        pixels,
    };
    Ok((frame, report))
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
        if let Err(ratio) = l.check_reach(lo, hi) {
            return Err(RenderError::Reach {
                light: i + 1,
                ratio,
                extent: (hi - lo).length(),
                max: crate::light::MAX_REACH_OVER_EXTENT,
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

/// Adds one tile's shadow statistics to the render's: times, rays and counters summed; per
/// light, the build of the tile whose structure was largest.
fn merge_stats(total: &mut crate::shadows::ShadowStats, tile: crate::shadows::ShadowStats) {
    total.build_s += tile.build_s;
    total.query_s += tile.query_s;
    total.rays += tile.rays;
    total.counters += tile.counters;
    if total.builds.len() < tile.builds.len() {
        total.builds.resize(tile.builds.len(), None);
    }
    for (t, b) in total.builds.iter_mut().zip(tile.builds) {
        if let Some(b) = b {
            if t.as_ref().is_none_or(|t| b.bytes > t.bytes) {
                *t = Some(b);
            }
        }
    }
}
