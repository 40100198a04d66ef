//! The one timing harness of the measuring commands (`compare`, `stats`): one shadowed
//! image over a shared primary pass, timed by phase, with one definition of each phase.
//!
//! - `build_s`: the shadow structures of every light (analytic: occluder gathering and
//!   buffer or grid builds, streamed light by light inside the pass; None for sampled).
//! - `select_s`: a selection-only pass over every receiver and light (candidates gathered,
//!   nothing clipped or integrated), analytic only.
//! - `clip_s`: a visibility-only pass (selection and clipping) minus `select_s`, clamped
//!   at 0: timer noise can make it slightly negative when clipping is cheap, and the full
//!   query stops walking a cell once the light is fully hidden, which the selection-only
//!   pass does not. Analytic only.
//! - `rays_s`: the shadow-ray pass (building the rays, tracing them as Embree streams,
//!   summing), sampled only.
//! - `shade_s`: what is left of the image after visibility: the closed-form integration
//!   (analytic: the full pass minus the visibility-only pass, clamped at 0) plus the
//!   Lambert shading of the frame.
//! - `shadow_s`: the whole shadowed image from the shared primary pass: structures, the
//!   full per-receiver pass and the shading. It is the time that differs between methods,
//!   and it is measured directly, never summed from the split.
//!
//! The split passes (selection-only, visibility-only) run after each light's full pass,
//! on a structure already in cache, so they split its time approximately; the full pass
//! itself is the renderer's, as `render` runs it.

use std::time::Instant;

use super::{shade, shadow_pass_with, Frame, GBuffer, Prepared, RenderError};
use crate::scene::Scene;
use crate::shadows::{Method, PassOptions, Receiver, ShadowResult};

/// Seconds of each phase of one run (or their medians); None where the phase does not
/// exist for the method.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    /// Shadow structures (analytic).
    pub build_s: Option<f64>,
    /// Candidate selection (analytic).
    pub select_s: Option<f64>,
    /// Light clipping (analytic).
    pub clip_s: Option<f64>,
    /// Shadow rays (sampled).
    pub rays_s: Option<f64>,
    /// Closed-form integration (analytic) and Lambert shading.
    pub shade_s: f64,
    /// The shadowed image: structures, the full pass and the shading.
    pub shadow_s: f64,
}

impl PhaseTimes {
    /// Phase by phase medians; `shadow_s` is the median of the per-run totals.
    pub fn median(reps: &[PhaseTimes]) -> PhaseTimes {
        let opt = |f: fn(&PhaseTimes) -> Option<f64>| -> Option<f64> {
            let v: Vec<f64> = reps.iter().filter_map(f).collect();
            (!v.is_empty()).then(|| median(v))
        };
        PhaseTimes {
            build_s: opt(|t| t.build_s),
            select_s: opt(|t| t.select_s),
            clip_s: opt(|t| t.clip_s),
            rays_s: opt(|t| t.rays_s),
            shade_s: median(reps.iter().map(|t| t.shade_s).collect()),
            shadow_s: median(reps.iter().map(|t| t.shadow_s).collect()),
        }
    }
}

/// Median of a sample (0 for an empty one).
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        0.0
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The primary pass that a measuring command shares between its runs: the Embree scenes,
/// the G-buffer, its receivers and the G-buffer sample of each receiver.
pub struct Shared<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// Its Embree scenes (with the lamp-free one of shadow rays where sampled runs need it).
    pub prepared: Prepared,
    /// Primary visibility.
    pub g: GBuffer,
    /// The receivers of `g` (`GBuffer::receivers`).
    pub receivers: Vec<Receiver>,
    /// The sample of each receiver.
    pub index: Vec<u32>,
    /// Seconds of the primary rays.
    pub primary_s: f64,
}

impl<'a> Shared<'a> {
    /// Builds the Embree scenes (the lamp-free one of shadow rays only when `shadow_rays`:
    /// some run will be sampled, see `prepare_with`) and traces the scene's camera at `spp`
    /// samples per pixel, calling `rows_done` with the number of image rows finished so far.
    pub fn new(
        scene: &'a Scene,
        spp: u32,
        shadow_rays: bool,
        rows_done: &(dyn Fn(u64) + Sync),
    ) -> Result<Shared<'a>, RenderError> {
        super::check_range(scene)?;
        let prepared = super::prepare_with(scene, shadow_rays)?;
        let t = Instant::now();
        let rows = std::sync::atomic::AtomicU64::new(0);
        let g = super::primary::trace(scene, &prepared.embree, &prepared.geom_mesh, spp, &|n| {
            rows_done(rows.fetch_add(n, std::sync::atomic::Ordering::Relaxed) + n)
        });
        let primary_s = t.elapsed().as_secs_f64();
        let (receivers, index) = g.receivers();
        Ok(Shared {
            scene,
            prepared,
            g,
            receivers,
            index,
            primary_s,
        })
    }
}

/// One timed run of `method` over the shared primary pass: the shadow pass (analytic:
/// with the split passes) and the shading, each phase as the module documents.
pub fn timed_run(
    shared: &Shared,
    method: &Method,
) -> Result<(PhaseTimes, ShadowResult, Frame), RenderError> {
    let analytic = matches!(method, Method::Analytic { .. });
    let pass = PassOptions {
        split_timing: analytic,
        ..Default::default()
    };
    let t = Instant::now();
    let r = shadow_pass_with(
        shared.scene,
        &shared.prepared,
        &shared.receivers,
        method,
        &pass,
    )?;
    let pass_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let frame = shade(shared.scene, &shared.g, &shared.index, &r);
    let shading_s = t.elapsed().as_secs_f64();
    let st = &r.stats;
    // The split passes run inside the pass call and are not part of the image's time.
    let split_s = st.select_s.unwrap_or(0.0) + st.visible_s.unwrap_or(0.0);
    let full_s = (pass_s - split_s).max(0.0);
    let times = match method {
        Method::Analytic { .. } => {
            let (sel, vis) = (st.select_s.unwrap_or(0.0), st.visible_s.unwrap_or(0.0));
            PhaseTimes {
                build_s: Some(st.build_s),
                select_s: Some(sel),
                clip_s: Some((vis - sel).max(0.0)),
                rays_s: None,
                shade_s: (st.query_s - vis).max(0.0) + shading_s,
                shadow_s: full_s + shading_s,
            }
        }
        Method::Sampled { .. } => PhaseTimes {
            rays_s: Some(full_s),
            shade_s: shading_s,
            shadow_s: full_s + shading_s,
            ..Default::default()
        },
        Method::None => PhaseTimes {
            shade_s: full_s + shading_s,
            shadow_s: full_s + shading_s,
            ..Default::default()
        },
    };
    Ok((times, r, frame))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians_of_odd_even_and_empty_samples() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), 2.5);
        assert_eq!(median(vec![]), 0.0);
        let reps = [
            PhaseTimes {
                build_s: Some(1.0),
                shade_s: 1.0,
                shadow_s: 5.0,
                ..Default::default()
            },
            PhaseTimes {
                build_s: Some(3.0),
                shade_s: 2.0,
                shadow_s: 4.0,
                ..Default::default()
            },
            PhaseTimes {
                build_s: Some(2.0),
                shade_s: 3.0,
                shadow_s: 6.0,
                ..Default::default()
            },
        ];
        let m = PhaseTimes::median(&reps);
        assert_eq!(
            (m.build_s, m.rays_s, m.shade_s, m.shadow_s),
            (Some(2.0), None, 2.0, 5.0)
        );
    }
}
