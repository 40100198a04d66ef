//! Analytic shadows: per light, a light clipper (the ray-oriented buffer or the
//! brute-force reference) gives the exact visible intervals, and the closed forms of
//! `light` integrate them after the horizon clip.

use std::time::Instant;

use rayon::prelude::*;

use super::{Accel, Receiver, ShadowResult, ShadowStats};
use crate::light::{Kernel, LinearLight};
use crate::rob::{Brute, Occluders, QueryCounters, Rob, RobOptions, VisibleSet};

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
    /// unoccluded everywhere.
    pub fn build(
        lights: &'a [LinearLight],
        occ: &Occluders,
        accel: Accel,
        opts: &RobOptions,
    ) -> Self {
        let t = Instant::now();
        let clippers = lights
            .iter()
            .map(|l| -> Option<Box<dyn VisibleSet + Send + 'a>> {
                if occ.is_empty() {
                    return None;
                }
                Some(match accel {
                    Accel::Rob => Box::new(Rob::build(l, occ, opts)),
                    Accel::Brute => Box::new(Brute::new(l, occ)),
                })
            })
            .collect();
        AnalyticLights {
            lights,
            clippers,
            build_s: t.elapsed().as_secs_f64(),
        }
    }

    /// Builds a clipper per light over that light's own occluders `occ[li]` (a subset of
    /// the scene that can shadow it, see `report::compare`); a light whose set is empty
    /// gets none (`ShadowStats::builds[li]` is None) and is unoccluded everywhere.
    pub fn build_each(
        lights: &'a [LinearLight],
        occ: &[Occluders],
        accel: Accel,
        opts: &RobOptions,
    ) -> Self {
        let t = Instant::now();
        let clippers = lights
            .iter()
            .zip(occ)
            .map(|(l, occ)| -> Option<Box<dyn VisibleSet + Send + 'a>> {
                if occ.is_empty() {
                    return None;
                }
                Some(match accel {
                    Accel::Rob => Box::new(Rob::build(l, occ, opts)),
                    Accel::Brute => Box::new(Brute::new(l, occ)),
                })
            })
            .collect();
        AnalyticLights {
            lights,
            clippers,
            build_s: t.elapsed().as_secs_f64(),
        }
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
                        for (li, light) in self.lights.iter().enumerate() {
                            self.visible(li, r.x, scratch, &mut c);
                            let k = Kernel::new(light, r.x, r.n);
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

/// Unoccluded irradiance (shadow mode `none`): the closed form over the whole light.
pub fn unoccluded(lights: &[LinearLight], receivers: &[Receiver]) -> ShadowResult {
    let nl = lights.len();
    let t = Instant::now();
    let mut irradiance = vec![0.0; receivers.len() * nl];
    irradiance
        .par_chunks_mut(nl.max(1))
        .zip(receivers.par_iter())
        .for_each(|(e, r)| {
            for (li, l) in lights.iter().enumerate() {
                e[li] = l.intensity * Kernel::new(l, r.x, r.n).integral(0.0, 1.0);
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
