//! Analytic shadows: per light, a light clipper (the ray-oriented buffer or the
//! brute-force reference) gives the exact visible intervals, and the closed forms of
//! `light` integrate them after the horizon clip.

use std::time::Instant;

use rayon::prelude::*;

use super::{Accel, AccelOptions, Receiver, ShadowResult, ShadowStats};
use crate::conventional::{Combined, Grid, LightBuffer, ResolutionError};
use crate::light::{Kernel, LightGeometry, LinearLight};
use crate::rob::{Brute, Occluders, QueryCounters, Rob, VisibleSet};
use crate::scene::{Mesh, Scene};
use glam::DVec3;

/// Receivers per parallel work item: large enough to amortise scheduling, small enough to
/// balance the load.
const CHUNK: usize = 256;

/// The per-light clippers of a scene: built once, queried from any number of threads.
pub struct AnalyticLights<'a> {
    lights: &'a [LinearLight],
    clippers: Vec<Option<Box<dyn VisibleSet + Send + 'a>>>,
    build_s: f64,
}

impl<'a> AnalyticLights<'a> {
    /// Builds a clipper per light. A light with no occluder at all gets none: it is
    /// unoccluded everywhere. With `receivers`, the buffer fills only the cells those
    /// points read, and must then be queried at those points only.
    pub fn build(
        lights: &'a [LinearLight],
        occ: &Occluders,
        accel: Accel,
        opts: &AccelOptions,
        receivers: Option<&[Receiver]>,
    ) -> Result<Self, ResolutionError> {
        Self::build_with(lights, |_| occ, accel, opts, receivers)
    }

    fn build_with<'o>(
        lights: &'a [LinearLight],
        occ_of: impl Fn(usize) -> &'o Occluders + Sync,
        accel: Accel,
        opts: &AccelOptions,
        receivers: Option<&[Receiver]>,
    ) -> Result<Self, ResolutionError> {
        let t = Instant::now();
        // The receivers' points, gathered only when some buffer will filter to them.
        let filtering = accel == Accel::Rob
            && receivers
                .is_some_and(|rs| (0..lights.len()).any(|li| Rob::filters(occ_of(li), rs.len())));
        let points: Option<Vec<glam::DVec3>> = receivers
            .filter(|_| filtering)
            .map(|rs| rs.par_iter().map(|r| r.x).collect());
        // The lights' clippers are independent: built in parallel (each build is parallel
        // inside too), collected in light order.
        type Clipper<'c> = Option<Box<dyn VisibleSet + Send + 'c>>;
        let clippers: Vec<Clipper<'a>> = lights
            .par_iter()
            .enumerate()
            .map(|(li, l)| -> Result<Clipper<'a>, ResolutionError> {
                let occ = occ_of(li);
                if occ.is_empty() {
                    return Ok(None);
                }
                let (n, g) = (opts.rob.sectors, opts.grid);
                Ok(Some(match accel {
                    Accel::Rob => {
                        let rob = Rob::build_for(l, occ, &opts.rob, points.as_deref());
                        // Nothing can shadow the receivers: keep no buffer at all.
                        if rob.is_empty() {
                            return Ok(None);
                        }
                        Box::new(rob)
                    }
                    Accel::LightBuffer => Box::new(LightBuffer::build(l, occ, n)?),
                    Accel::Grid => Box::new(Grid::build(l, occ, g)?),
                    Accel::Combined => Box::new(Combined::build(l, occ, n, g)?),
                    Accel::Brute => Box::new(Brute::new(l, occ)),
                }))
            })
            .collect::<Result<_, _>>()?;
        Ok(AnalyticLights {
            lights,
            clippers,
            build_s: t.elapsed().as_secs_f64(),
        })
    }

    /// Builds a clipper per light over that light's own occluders `occ[li]` (the part of
    /// the scene that can shadow it, see `occluders_for`); a light whose set is empty gets
    /// none (`ShadowStats::builds[li]` is None) and is unoccluded everywhere. With
    /// `receivers`, the buffer fills only the cells those points read.
    pub fn build_each(
        lights: &'a [LinearLight],
        occ: &[Occluders],
        accel: Accel,
        opts: &AccelOptions,
        receivers: Option<&[Receiver]>,
    ) -> Result<Self, ResolutionError> {
        Self::build_with(lights, |li| &occ[li], accel, opts, receivers)
    }

    /// Candidate selection alone for light `li` at x (see `VisibleSet::select_only`); 0
    /// for a light without a clipper.
    pub fn select_only(&self, li: usize, x: glam::DVec3) -> usize {
        self.clippers[li].as_ref().map_or(0, |c| c.select_only(x))
    }

    /// Visible intervals of light `li` from world point x.
    pub fn visible(
        &self,
        li: usize,
        x: glam::DVec3,
        out: &mut Vec<[f64; 2]>,
        c: &mut QueryCounters,
    ) {
        match &self.clippers[li] {
            Some(v) => v.visible(x, out, c),
            None => {
                out.clear();
                out.push([0.0, 1.0]);
            }
        }
    }

    /// E(x) and the visible fraction for every receiver and light.
    pub fn shade(&self, receivers: &[Receiver], keep_intervals: bool) -> ShadowResult {
        let nl = self.lights.len();
        let t = Instant::now();
        let geoms: Vec<LightGeometry> = self.lights.iter().map(LightGeometry::of).collect();
        let mut irradiance = vec![0.0; receivers.len() * nl];
        let mut fraction = vec![0.0; receivers.len() * nl];
        let mut intervals = keep_intervals.then(|| vec![Vec::new(); receivers.len() * nl]);
        let counters = {
            let mut iv_chunks: Vec<Option<&mut [Vec<[f64; 2]>]>> = match intervals.as_mut() {
                Some(v) => v.chunks_mut(CHUNK * nl.max(1)).map(Some).collect(),
                None => (0..receivers.len().div_ceil(CHUNK)).map(|_| None).collect(),
            };
            receivers
                .par_chunks(CHUNK)
                .zip(irradiance.par_chunks_mut(CHUNK * nl.max(1)))
                .zip(fraction.par_chunks_mut(CHUNK * nl.max(1)))
                .zip(iv_chunks.par_iter_mut())
                .map_init(Vec::new, |scratch, (((rs, e), f), ivs)| {
                    let mut c = QueryCounters::default();
                    for (i, r) in rs.iter().enumerate() {
                        for (li, (light, geom)) in self.lights.iter().zip(&geoms).enumerate() {
                            self.visible(li, r.x, scratch, &mut c);
                            let k = Kernel::with_geometry(geom, r.x, r.n);
                            e[i * nl + li] = light.intensity * k.integral_over(scratch);
                            f[i * nl + li] = scratch.iter().map(|iv| iv[1] - iv[0]).sum();
                            if let Some(ivs) = ivs.as_deref_mut() {
                                ivs[i * nl + li] = scratch.clone();
                            }
                        }
                    }
                    c
                })
                .reduce(QueryCounters::default, |mut a, b| {
                    a += b;
                    a
                })
        };
        ShadowResult {
            lights: nl,
            irradiance,
            visible_fraction: fraction,
            intervals,
            stats: ShadowStats {
                builds: self
                    .clippers
                    .iter()
                    .map(|c| c.as_ref().map(|c| c.build_stats()))
                    .collect(),
                build_s: self.build_s,
                query_s: t.elapsed().as_secs_f64(),
                counters,
                rays: 0,
            },
        }
    }
}

/// Bounds of the receiver points.
pub fn receiver_bounds(rs: &[Receiver]) -> (DVec3, DVec3) {
    rs.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), r| (lo.min(r.x), hi.max(r.x)),
    )
}

/// The scene's occluders that can shadow `light` at some receiver inside the box
/// `(lo, hi)`, at mesh granularity (a closed mesh is kept or dropped whole, so that the
/// buffer's back-face-culling test still sees the whole solid).
///
/// A triangle cannot shadow any such receiver when its plane has both light ends strictly
/// on one side and the whole receiver box strictly on the same side: the open segment from
/// a receiver to a light point then lies strictly on that side and never meets the plane.
/// "Strictly" means by more than 64 f64 roundings of the scene's size (times the plane
/// normal's length): the f64 evaluation of a signed distance from exact f32 vertices errs
/// by a few ulps of the coordinates, below that, and the receiver offset
/// (`render::primary::hit_offset`, at least 1024 roundings of the scene's size) keeps
/// receivers above their own surface by more. A mesh is dropped when none
/// of its triangles can shadow; degenerate triangles count as able to, conservatively.
pub fn occluders_for(scene: &Scene, light: &LinearLight, receivers: &[Receiver]) -> Occluders {
    let (lo, hi) = receiver_bounds(receivers);
    if !(lo.cmple(hi).all()) {
        // No receiver: nothing to shadow.
        return Occluders::default();
    }
    let (slo, shi) = scene.bounds();
    let margin = 64.0 * (f64::EPSILON / 2.0) * (shi - slo).length().max(1.0);
    let corners: Vec<DVec3> = (0..8)
        .map(|k| {
            DVec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            )
        })
        .collect();

    let can_shadow = |m: &Mesh, i: usize| -> bool {
        let [a, b, c] = m.triangle(i).map(|p| scene.world(p));
        let nrm = (b - a).cross(c - a);
        let len = nrm.length();
        if !(len > 0.0) || !len.is_finite() {
            return true;
        }
        let eps = margin * len;
        let side = |p: DVec3| nrm.dot(p - a);
        let (da, db) = (side(light.a), side(light.b));
        let sign = if da > eps && db > eps {
            1.0
        } else if da < -eps && db < -eps {
            -1.0
        } else {
            return true;
        };
        !corners.iter().all(|&q| sign * side(q) > eps)
    };
    Occluders::from_mesh_refs(
        scene
            .meshes
            .iter()
            .filter(|m| (0..m.triangle_count()).any(|i| can_shadow(m, i))),
        scene.origin,
    )
}

/// Unoccluded irradiance (shadow mode `none`): the closed form over the whole light.
pub fn unoccluded(lights: &[LinearLight], receivers: &[Receiver]) -> ShadowResult {
    let nl = lights.len();
    let t = Instant::now();
    let geoms: Vec<LightGeometry> = lights.iter().map(LightGeometry::of).collect();
    let mut irradiance = vec![0.0; receivers.len() * nl];
    irradiance
        .par_chunks_mut(nl.max(1))
        .zip(receivers.par_iter())
        .for_each(|(e, r)| {
            for (li, (l, g)) in lights.iter().zip(&geoms).enumerate() {
                e[li] = l.intensity * Kernel::with_geometry(g, r.x, r.n).integral(0.0, 1.0);
            }
        });
    ShadowResult {
        lights: nl,
        irradiance,
        visible_fraction: vec![1.0; receivers.len() * nl],
        intervals: None,
        stats: ShadowStats {
            builds: vec![None; nl],
            query_s: t.elapsed().as_secs_f64(),
            ..Default::default()
        },
    }
}
