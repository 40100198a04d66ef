//! Analytic shadows: per light, a light clipper (the ray-oriented buffer or the
//! brute-force reference) gives the exact visible intervals, and the closed forms of
//! `light` integrate them after the horizon clip.

use std::time::Instant;

use rayon::prelude::*;

use super::{Accel, AccelOptions, Receiver, ShadowResult, ShadowStats};
use crate::conventional::{Combined, Grid, LightBuffer, ResolutionError};
use crate::light::{Kernel, LinearLight};
use crate::rob::{Brute, Occluders, QueryCounters, Rob, VisibleSet};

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
        let t = Instant::now();
        let points: Option<Vec<glam::DVec3>> = receivers.map(|rs| rs.iter().map(|r| r.x).collect());
        let mut clippers: Vec<Option<Box<dyn VisibleSet + Send + 'a>>> =
            Vec::with_capacity(lights.len());
        for l in lights {
            if occ.is_empty() {
                clippers.push(None);
                continue;
            }
            let (n, g) = (opts.rob.sectors, opts.grid);
            clippers.push(Some(match accel {
                Accel::Rob => {
                    let rob = Rob::build_for(l, occ, &opts.rob, points.as_deref());
                    // Nothing can shadow the receivers: keep no buffer at all.
                    if rob.is_empty() {
                        clippers.push(None);
                        continue;
                    }
                    Box::new(rob)
                }
                Accel::LightBuffer => Box::new(LightBuffer::build(l, occ, n)?),
                Accel::Grid => Box::new(Grid::build(l, occ, g)?),
                Accel::Combined => Box::new(Combined::build(l, occ, n, g)?),
                Accel::Brute => Box::new(Brute::new(l, occ)),
            }));
        }
        Ok(AnalyticLights {
            lights,
            clippers,
            build_s: t.elapsed().as_secs_f64(),
        })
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
