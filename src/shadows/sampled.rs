//! The point-sampled baseline (docs/light-model.md): N points per light, each an Embree
//! occlusion ray, traced as coherent streams (rtcOccluded1M), the fastest of Embree's
//! query forms on this machine (docs/performance-log.md, "Embree and the shadow rays").
//!
//! E_N(x) = (I0 L / N) sum_k V(x, p_k) f(alpha_k) max(0, n . w_k) / d_k^2; samples below the
//! receiver's horizon contribute nothing and trace no ray.

use std::time::Instant;

use glam::DVec3;
use rayon::prelude::*;

use super::{Receiver, ShadowResult, ShadowStats};
use crate::embree::{Scene as EmbreeScene, ShadowRay};
use crate::light::{Emission, LinearLight};
use crate::rng;
use crate::scene::Sampling;

/// Shadow rays end this fraction of their length short of the light point (pbrt's
/// `1 - ShadowEpsilon`): a surface that holds the light (a strip flush with a ceiling, lying
/// in a floor, recessed into a box face) meets the ray at the light point itself, where f32
/// intersection may or may not count it; the light model's rule (docs/design.md, "Receivers, their offset and surfaces that hold a light") is that
/// such a surface does not hide its own light, which the analytic side follows by skipping
/// triangles whose plane contains the light. Occluders closer to the light than 1e-4 of the
/// receiver's distance to it are therefore not seen.
pub const SHADOW_EPSILON: f32 = 1e-4;

/// Rays per stream call: enough for Embree to find coherence, small enough to stay in
/// cache (48 bytes a ray).
const STREAM: usize = 4096;

/// The light parameter of sample k of n for the receiver with `key`, light `li`.
#[inline]
pub fn sample_param(sampling: Sampling, key: u64, li: usize, k: u32, n: u32) -> f64 {
    match sampling {
        Sampling::Regular => (k as f64 + 0.5) / n as f64,
        Sampling::Stratified => {
            let xi = rng::unit_f64(rng::hash(&[key, li as u64, k as u64]));
            (k as f64 + xi) / n as f64
        }
        Sampling::Random => rng::unit_f64(rng::hash(&[key, li as u64, k as u64, 0x5EED])),
    }
}

/// One pending sample: which output it feeds and what it adds when the ray is clear.
#[derive(Clone, Copy)]
struct Pending {
    slot: u32,
    contrib: f64,
    /// The glossy term's contribution: `contrib` times the receiver's lobe.
    spec: f64,
}

/// E_N and the visible fraction for every receiver and light.
///
/// `origin` is the scene origin that Embree's f32 coordinates are relative to.
pub fn irradiance(
    scene: &EmbreeScene,
    origin: DVec3,
    lights: &[LinearLight],
    receivers: &[Receiver],
    samples: u32,
    sampling: Sampling,
) -> ShadowResult {
    irradiance_at(scene, origin, lights, receivers, None, samples, sampling)
}

/// As `irradiance`, with the irradiance kernel evaluated at `kernel_x[i]` instead of at the
/// receiver's (offset) position, which remains the shadow rays' origin.
pub fn irradiance_at(
    scene: &EmbreeScene,
    origin: DVec3,
    lights: &[LinearLight],
    receivers: &[Receiver],
    kernel_x: Option<&[DVec3]>,
    samples: u32,
    sampling: Sampling,
) -> ShadowResult {
    let nl = lights.len();
    let n = samples.max(1);
    let t = Instant::now();
    let mut irradiance = vec![0.0; receivers.len() * nl];
    let mut specular = vec![0.0; receivers.len() * nl];
    let mut fraction = vec![0.0; receivers.len() * nl];
    // Receivers per work item, so that one item fills about one stream.
    let per_item = (STREAM / (n as usize * nl.max(1))).max(1);
    let rays: u64 = receivers
        .par_chunks(per_item)
        .zip(irradiance.par_chunks_mut(per_item * nl.max(1)))
        .zip(specular.par_chunks_mut(per_item * nl.max(1)))
        .zip(fraction.par_chunks_mut(per_item * nl.max(1)))
        .enumerate()
        .map_init(
            || {
                (
                    Vec::<ShadowRay>::new(),
                    Vec::<Pending>::new(),
                    Vec::<(u32, u32)>::new(),
                )
            },
            |(rays, pend, counts), (item, (((rs, e), sp), f))| {
                rays.clear();
                pend.clear();
                counts.clear();
                counts.resize(rs.len() * nl, (0, 0));
                for (i, r) in rs.iter().enumerate() {
                    let own = scene.triangle_key(r.geom, r.prim);
                    let kx = kernel_x.map_or(r.x, |k| k[item * per_item + i]);
                    for (li, l) in lights.iter().enumerate() {
                        let slot = (i * nl + li) as u32;
                        let scale = l.intensity * l.length() / n as f64;
                        let h = distance_to_line(l, kx);
                        let org = (r.x - origin).as_vec3().to_array();
                        for k in 0..n {
                            let p = l.point(sample_param(sampling, r.key, li, k, n));
                            let w = p - kx;
                            let d2 = w.length_squared();
                            let cos_d = r.n.dot(w); // n . w * d
                            if !(cos_d > 0.0 && d2 > 0.0) {
                                continue;
                            }
                            let d = d2.sqrt();
                            let f = match l.emission {
                                Emission::Isotropic => 1.0,
                                Emission::Tube => h / d,
                            };
                            counts[slot as usize].0 += 1;
                            let contrib = scale * f * cos_d / (d2 * d);
                            // The same BRDF as the analytic side, at the sample's direction.
                            let spec = if r.gloss.is_active() {
                                contrib * r.gloss.lobe(w / d)
                            } else {
                                0.0
                            };
                            let dir = (p - r.x).as_vec3().to_array();
                            let Ok(ray) = ShadowRay::try_new(org, dir, 0.0, 1.0 - SHADOW_EPSILON)
                            else {
                                continue;
                            };
                            rays.push(ray.excluding(own));
                            pend.push(Pending {
                                slot,
                                contrib,
                                spec,
                            });
                        }
                    }
                }
                for chunk in rays.chunks_mut(STREAM) {
                    scene.occluded_stream_excluding(chunk, true);
                }
                // Sum in sample order per slot: deterministic whatever the thread count.
                for (ray, p) in rays.iter().zip(pend.iter()) {
                    if !ray.is_occluded() {
                        e[p.slot as usize] += p.contrib;
                        sp[p.slot as usize] += p.spec;
                        counts[p.slot as usize].1 += 1;
                    }
                }
                for (fi, &(above, seen)) in f.iter_mut().zip(counts.iter()) {
                    *fi = if above > 0 {
                        seen as f64 / above as f64
                    } else {
                        0.0
                    };
                }
                rays.len() as u64
            },
        )
        .sum();
    ShadowResult {
        lights: nl,
        irradiance,
        specular,
        visible_fraction: fraction,
        intervals: None,
        stats: ShadowStats {
            builds: vec![None; nl],
            build_s: 0.0,
            query_s: t.elapsed().as_secs_f64(),
            rays,
            ..Default::default()
        },
    }
}

/// Embree's occlusion ray as the events method's (`visibility::Occlusion`): the ray the
/// sampled method casts, from the receiver to the light point ending `SHADOW_EPSILON`
/// short, the receiver's own triangle excluded. One ray a call (a stream of one: the
/// events method casts one or two per receiver and light).
pub struct EmbreeOcclusion<'s> {
    /// The scene the sampled shadow rays are cast in (`Prepared::shadow_scene`).
    pub scene: &'s EmbreeScene,
    /// The world position Embree's vertices are relative to (`Scene::origin`).
    pub origin: DVec3,
}

impl crate::visibility::Occlusion for EmbreeOcclusion<'_> {
    fn occluded(&self, from: DVec3, to: DVec3, own: (u32, u32)) -> Option<bool> {
        let org = (from - self.origin).as_vec3().to_array();
        let dir = (to - from).as_vec3().to_array();
        let ray = ShadowRay::try_new(org, dir, 0.0, 1.0 - SHADOW_EPSILON).ok()?;
        let mut rays = [ray.excluding(self.scene.triangle_key(own.0, own.1))];
        self.scene.occluded_stream_excluding(&mut rays, false);
        Some(rays[0].is_occluded())
    }
}

/// Distance h from x to the light's line (the tube profile's sin(alpha) = h / d), computed
/// relative to the light's centre as the closed forms do.
#[inline]
pub fn distance_to_line(l: &LinearLight, x: DVec3) -> f64 {
    let u = l.axis();
    let xc = x - l.center();
    (xc - xc.dot(u) * u).length()
}
