//! Analytic shadows: per light, a light clipper (the ray-oriented buffer, a conventional
//! subdivision or the brute-force reference) gives the exact visible intervals, and the
//! closed forms of `light` integrate them after the horizon clip.
//!
//! `irradiance` is the one receiver x light loop of every analytic pass (render, compare,
//! stats, probe): lights streamed one at a time, each light's clipper built by the one
//! factory `build_clipper`, every receiver queried and integrated by `query_column`.

use std::time::Instant;

use rayon::prelude::*;

use super::groups::{collinear_groups, LightGroup};
use super::{PassOptions, Receiver, Selection, SelectionOptions, ShadowResult, ShadowStats};
use crate::conventional::{Combined, Grid, LightBuffer, ResolutionError};
use crate::light::{Kernel, LightGeometry, LinearLight};
use crate::rob::events::EventClipper;
use crate::rob::topology::Topology;
use crate::rob::{Rob, SpanPlan, ENTRY_BYTES};
use crate::scene::{Mesh, Scene};
use crate::specular::SpecularKernel;
use crate::visibility::{Brute, BuildStats, Occluders, QueryCounters, VisibleSet};
use glam::DVec3;

/// Receivers per parallel work item: large enough to amortise scheduling, small enough to
/// balance the load.
const CHUNK: usize = 256;

/// The most bytes of cells a light's ray-oriented buffer lays out at once in `irradiance`
/// (`PassOptions::cell_budget_bytes` by default): a buffer with more is laid out and
/// queried a range of sectors at a time. 8 MiB keeps an analytic render's peak memory
/// within 1.5x a sampled one's on the real scenes of 10^5 triangles, where a whole buffer
/// holds far more (docs/performance-log.md, "Memory on real scenes"); the ranges cost one extra frame mapping per receiver and light, and nothing
/// in the result.
pub const CELL_BUDGET_BYTES: usize = 8 << 20;

/// Under `Selection::Events`, a light (or row) with fewer occluder triangles than this is
/// answered by the triangle buffer: there clipping its few candidates costs less than the
/// events method's occlusion ray (scenes/sample-b.toml, 114 triangles: ratio to 16 rays
/// 0.27 with the triangle buffer, 0.41 with events; the F-16's 4,592: 1.42 against 0.88,
/// docs/results.md). Both are exact, so the choice changes only the time.
pub const EVENTS_MIN_TRIANGLES: usize = 1024;

/// Under `Selection::Events`, a light's edge buffer is filtered to its receivers (the
/// receiver filter and the wedge filter, `rob::events`) when there are at most this many
/// receivers a gathered occluder triangle; otherwise only where the triangle buffer's rule
/// (`Rob::filters`) would filter. The filters cost a pass over the receivers and a test of
/// every entry a light, and pay where a pixel reads many entries. Compare ratios to 16
/// rays, filtered / not (docs/performance-log.md): airplane-blocks (44 receivers a
/// triangle) 0.73-0.76 / 0.61-0.67 and teapot-grid (36) 0.64-0.75 / 0.59-0.61, against
/// Sponza (4.6) whose time falls by a quarter; the F-16 (65) neutral, sample A (15) within
/// noise. Both are exact, so the choice changes only the time.
pub const WEDGE_RECEIVERS_PER_TRIANGLE: usize = 8;

/// Analytic shadows of `receivers` in memory that does not grow with the number of
/// lights: one light at a time, its occluders gathered (`occluders_for`, less the surfaces
/// that hold it, `mounted`), its clipper built (`build_clipper`), every receiver queried
/// and integrated, and all of it freed before the next light. A row of collinear lights
/// (`groups`, where `SelectionOptions::light_rows`) is one such light: one clipper for
/// the segment covering the row, queried once per receiver, each light integrating its own
/// part of the visible intervals. The ray-oriented buffer's cells are in addition laid out
/// a range of sectors at a time when they would hold more than `pass.cell_budget_bytes`
/// (at least one sector's worth), each range queried by the receivers that read it;
/// nothing in the result depends on the budget.
///
/// `clipper` None: no occlusion at all (shadow mode `none`), every light whole.
///
/// `ShadowStats::build_s` counts the occluder gathering and the builds; `query_s` the
/// queries and integration; `pass.progress` hears of receiver-light pairs, builds counted
/// as part of the pairs they serve.
pub fn irradiance(
    scene: &Scene,
    receivers: &[Receiver],
    clipper: Option<(Selection, &SelectionOptions)>,
    pass: &PassOptions,
) -> Result<ShadowResult, ResolutionError> {
    let lights = &scene.lights;
    let mut acc = Accumulator::new(receivers.len(), lights.len(), pass);
    let rows = clipper.is_some_and(|(_, o)| o.light_rows);
    let groups = if rows {
        collinear_groups(lights)
    } else {
        (0..lights.len())
            .map(|i| LightGroup::single(i, &lights[i]))
            .collect()
    };
    // The receivers' reach, once for every light (in the first light's build time).
    let reach = std::cell::OnceCell::new();
    for group in groups {
        if (pass.cancel)() {
            break;
        }
        let t = Instant::now();
        // The surfaces holding the light hide none of it (see `mounted`).
        let gather = |l: &LinearLight| match clipper {
            Some(_) => {
                let reach = reach.get_or_init(|| ReceiverReach::of(scene, receivers));
                super::mounted::without_holders(occluders_within(scene, l, reach), l)
            }
            None => Occluders::default(),
        };
        let occ = gather(&group.union);
        let members: Vec<&LinearLight> = group.members.iter().map(|&i| &lights[i]).collect();
        if members.len() > 1 && !super::mounted::same_holders(&occ, &group.union, &members) {
            // A face holds one light of the row and not the row: light by light.
            drop(occ);
            for &i in &group.members {
                let single = LightGroup::single(i, &lights[i]);
                let t = Instant::now();
                acc.group(scene, receivers, clipper, &single, gather(&lights[i]), t)?;
            }
            continue;
        }
        acc.group(scene, receivers, clipper, &group, occ, t)?;
    }
    Ok(acc.finish())
}

/// The shadow pass's results and work as `irradiance` streams the lights.
struct Accumulator<'p, 'a> {
    pass: &'p PassOptions<'a>,
    nr: usize,
    nl: usize,
    irradiance: Vec<f64>,
    specular: Vec<f64>,
    fraction: Vec<f64>,
    intervals: Option<Vec<Vec<[f64; 2]>>>,
    builds: Vec<Option<BuildStats>>,
    build_s: f64,
    query_s: f64,
    split: Option<(f64, f64)>,
    counters: QueryCounters,
    done: u64,
    /// The receivers' points, gathered once, when the first buffer filters to them.
    points: std::sync::OnceLock<Vec<DVec3>>,
    /// The scene's adjacency, made once, when the first events clipper is built.
    topology: std::sync::OnceLock<Topology>,
}

impl<'p, 'a> Accumulator<'p, 'a> {
    fn new(nr: usize, nl: usize, pass: &'p PassOptions<'a>) -> Self {
        (pass.progress)(0, (nr * nl) as u64);
        Accumulator {
            pass,
            nr,
            nl,
            irradiance: vec![0.0; nr * nl],
            specular: vec![0.0; nr * nl],
            fraction: vec![0.0; nr * nl],
            intervals: pass.keep_intervals.then(|| vec![Vec::new(); nr * nl]),
            builds: vec![None; nl],
            build_s: 0.0,
            query_s: 0.0,
            split: pass.split_timing.then_some((0.0, 0.0)),
            counters: QueryCounters::default(),
            done: 0,
            points: std::sync::OnceLock::new(),
            topology: std::sync::OnceLock::new(),
        }
    }

    /// One group of lights over its occluders `occ` (gathered since `t`): its clipper built,
    /// every receiver queried and every light of the group integrated.
    fn group(
        &mut self,
        scene: &Scene,
        receivers: &[Receiver],
        clipper: Option<(Selection, &SelectionOptions)>,
        group: &LightGroup,
        occ: Occluders,
        t: Instant,
    ) -> Result<(), ResolutionError> {
        let members: Vec<Member> = group
            .members
            .iter()
            .map(|&li| Member {
                li,
                light: &scene.lights[li],
                geom: LightGeometry::of(&scene.lights[li]),
            })
            .collect();
        let light = &group.union;
        let Some((selection, opts)) = clipper.filter(|_| !occ.is_empty()) else {
            self.build_s += t.elapsed().as_secs_f64();
            self.query(receivers, group, &members, None, None);
            return Ok(());
        };
        // A light with few occluders takes the triangle buffer even under the events
        // method: its few clips cost less than the events method's occlusion ray.
        let selection = match selection {
            Selection::Events if occ.len() < EVENTS_MIN_TRIANGLES => Selection::Rob,
            s => s,
        };
        let stats = match selection {
            Selection::Rob => {
                let gathered = vec![("gather", t.elapsed().as_secs_f64())];
                let filter = self.filter_points(&occ, receivers);
                let plan = SpanPlan::new_owned(light, occ, &opts.rob, filter);
                if plan.is_empty() {
                    self.build_s += t.elapsed().as_secs_f64();
                    self.query(receivers, group, &members, None, None);
                    return Ok(());
                }
                let wrap = |rob: Rob| -> Box<dyn VisibleSet> { Box::new(rob) };
                Some(self.query_plan(receivers, group, &members, &plan, (t, gathered), &wrap))
            }
            Selection::Events => {
                // Never skipped for an empty edge buffer: a face wider than every light
                // triangle hides without an edge inside one. Filtered to the receivers
                // (receiver and wedge filters) where they are few a triangle.
                let filter = if occ.len().saturating_mul(WEDGE_RECEIVERS_PER_TRIANGLE) >= self.nr {
                    Some(self.receiver_points(receivers))
                } else {
                    self.filter_points(&occ, receivers)
                };
                let mut gathered = vec![("gather", t.elapsed().as_secs_f64())];
                // Built by the pass's first events light, and timed as its phase.
                let topology = match self.topology.get() {
                    Some(topo) => topo,
                    None => {
                        let a = Instant::now();
                        let topo = self
                            .topology
                            .get_or_init(|| Topology::of_indexed(Occluders::scene_meshes(scene)));
                        gathered.push(("adjacency", a.elapsed().as_secs_f64()));
                        topo
                    }
                };
                let (plan, shared) =
                    crate::rob::events::plan(light, occ, &opts.rob, filter, Some(topology));
                let rays = self.pass.occlusion;
                let wrap = |rob: Rob| -> Box<dyn VisibleSet + '_> {
                    Box::new(EventClipper::new(rob, shared.clone(), rays))
                };
                Some(self.query_plan(receivers, group, &members, &plan, (t, gathered), &wrap))
            }
            _ => {
                let c = build_clipper(light, &occ, selection, opts, None)?;
                self.build_s += t.elapsed().as_secs_f64();
                let b = c.as_ref().map(|c| c.build_stats());
                self.query(
                    receivers,
                    group,
                    &members,
                    c.as_deref().map(|c| c as _),
                    None,
                );
                b
            }
        };
        let first = group.members[0];
        for &li in &group.members {
            self.builds[li] = stats.clone().map(|mut b| {
                b.shared_with = (li != first).then_some(first);
                b
            });
        }
        Ok(())
    }

    /// The receivers' points where a buffer over `occ` is filtered to them
    /// (`Rob::filters`), gathered once for every light.
    fn filter_points(&self, occ: &Occluders, receivers: &[Receiver]) -> Option<&[DVec3]> {
        Rob::filters(occ, self.nr).then(|| self.receiver_points(receivers))
    }

    /// The receivers' points, gathered once for every light.
    fn receiver_points(&self, receivers: &[Receiver]) -> &[DVec3] {
        self.points
            .get_or_init(|| receivers.par_iter().map(|r| r.x).collect())
            .as_slice()
    }

    /// Lays out the plan's cells a range of sectors at a time (within the pass's cell
    /// budget), each range wrapped into its clipper by `wrap` and queried by the receivers
    /// that read it; returns the build's statistics (the most bytes held at once), with the
    /// build time since `t` (the gathering and the plan) plus the layouts, which it also
    /// adds to the pass's, and its phases: `gathered` (those timed before the plan: the
    /// gathering, and the scene's adjacency where this light built it), the plan's, then
    /// the layouts ("cells").
    fn query_plan<'w>(
        &mut self,
        receivers: &[Receiver],
        group: &LightGroup,
        members: &[Member],
        plan: &SpanPlan,
        (t, gathered): (Instant, Vec<(&'static str, f64)>),
        wrap: &dyn Fn(Rob) -> Box<dyn VisibleSet + 'w>,
    ) -> BuildStats {
        let mut build_s = t.elapsed().as_secs_f64();
        let mut layout_s = 0.0;
        let ranges = plan.ranges(self.pass.cell_budget_bytes / ENTRY_BYTES);
        // Receivers by the range of the sector they read, in receiver order; a point on the
        // axis reads no cell and goes to the first range.
        let by_range: Vec<Vec<u32>> = if ranges.len() == 1 {
            vec![Vec::new()]
        } else {
            let mut range_of = vec![0u32; plan.sectors() as usize];
            for (k, r) in ranges.iter().enumerate() {
                for s in r.clone() {
                    range_of[s as usize] = k as u32;
                }
            }
            let which: Vec<u32> = receivers
                .par_iter()
                .map(|r| plan.sector_of(r.x).map_or(0, |s| range_of[s as usize]))
                .collect();
            let mut v = vec![Vec::new(); ranges.len()];
            for (ri, &k) in which.iter().enumerate() {
                v[k as usize].push(ri as u32);
            }
            v
        };
        let mut held = 0usize;
        for (range, who) in ranges.iter().zip(&by_range) {
            let t = Instant::now();
            let rob = plan.cells(range.clone());
            layout_s += t.elapsed().as_secs_f64();
            held = held.max(rob.stats().bytes);
            let clipper = wrap(rob);
            let who = (ranges.len() > 1).then_some(who.as_slice());
            self.query(receivers, group, members, Some(clipper.as_ref()), who);
        }
        build_s += layout_s;
        let mut b = plan.stats().clone();
        b.bytes = held;
        b.groups = ranges.len();
        b.build_s = build_s;
        b.phases = gathered;
        b.phases.extend_from_slice(&plan.stats().phases);
        b.phases.push(("cells", layout_s));
        self.build_s += build_s;
        b
    }

    /// Queries `clipper` (None: no occluder) at the receivers `who` (None: all of them) and
    /// writes the columns of the group's lights, in batches of whole chunks (the same
    /// chunks, so the same results, as one call) with a progress report after each; then
    /// the split passes, where asked.
    fn query(
        &mut self,
        receivers: &[Receiver],
        group: &LightGroup,
        members: &[Member],
        clipper: Option<&dyn VisibleSet>,
        who: Option<&[u32]>,
    ) {
        let t = Instant::now();
        let (nr, nl) = (self.nr, self.nl);
        let n = who.map_or(nr, |w| w.len());
        let kernel_at = self.pass.kernel_at;
        for b0 in (0..n).step_by(PROGRESS_BATCH) {
            if (self.pass.cancel)() {
                return;
            }
            let b1 = (b0 + PROGRESS_BATCH).min(n);
            let (rs, kx, who, at, len) = match who {
                None => (
                    &receivers[b0..b1],
                    kernel_at.map(|k| &k[b0..b1]),
                    None,
                    b0 * nl,
                    (b1 - b0) * nl,
                ),
                Some(w) => (receivers, kernel_at, Some(&w[b0..b1]), 0, nr * nl),
            };
            self.counters += query_column(
                members,
                group,
                clipper,
                Targets {
                    receivers: rs,
                    kernel_at: kx,
                    who,
                },
                Column {
                    nl,
                    irradiance: &mut self.irradiance[at..at + len],
                    specular: &mut self.specular[at..at + len],
                    fraction: &mut self.fraction[at..at + len],
                    intervals: self.intervals.as_deref_mut().map(|v| &mut v[at..at + len]),
                },
            );
            self.done += ((b1 - b0) * members.len()) as u64;
            (self.pass.progress)(self.done, (nr * nl) as u64);
        }
        self.query_s += t.elapsed().as_secs_f64();
        if let (Some((sel, vis)), Some(c)) = (self.split.as_mut(), clipper) {
            let (s, v) = split_passes(c, receivers, who);
            *sel += s;
            *vis += v;
        }
    }

    fn finish(self) -> ShadowResult {
        ShadowResult {
            lights: self.nl,
            irradiance: self.irradiance,
            specular: self.specular,
            visible_fraction: self.fraction,
            intervals: self.intervals,
            stats: ShadowStats {
                builds: self.builds,
                build_s: self.build_s,
                query_s: self.query_s,
                counters: self.counters,
                rays: 0,
                select_s: self.split.map(|s| s.0),
                visible_s: self.split.map(|s| s.1),
            },
        }
    }
}

/// Receivers a light queries between two progress reports: whole chunks (so that batching
/// changes no chunk, and no result), about 75 reports per light on a 640 x 480 image.
const PROGRESS_BATCH: usize = 16 * CHUNK;

/// A query's visible intervals, its coherence hint (`VisibleSet::visible_coherent`) and
/// one light's part of the intervals (`LightGroup::restrict`).
type Scratch = (Vec<[f64; 2]>, Vec<u32>, Vec<[f64; 2]>);

/// Where `query_column` hands a light's visible intervals (by its place in the group) when
/// they are kept.
type KeepFn<'k> = dyn FnMut(usize, &[[f64; 2]]) + 'k;

/// One light of a group as `query_column` integrates it.
struct Member<'l> {
    /// Its index in the scene: its column.
    li: usize,
    light: &'l LinearLight,
    geom: LightGeometry,
}

/// The receivers one call of `query_column` serves: `who` (indices into `receivers`) or,
/// when None, all of them; the irradiance kernel of receiver i is evaluated at
/// `kernel_at[i]` where given, else at its position.
#[derive(Clone, Copy)]
struct Targets<'t> {
    receivers: &'t [Receiver],
    kernel_at: Option<&'t [DVec3]>,
    who: Option<&'t [u32]>,
}

/// Where the results go: entry `ri * nl + li` of the receiver-major arrays, for the
/// group's lights li.
struct Column<'c> {
    nl: usize,
    irradiance: &'c mut [f64],
    specular: &'c mut [f64],
    fraction: &'c mut [f64],
    intervals: Option<&'c mut [Vec<[f64; 2]>]>,
}

/// The per-receiver work of `query_column`: the group's clipper queried, each light of
/// the group integrated over its part of the visible intervals.
struct Integrate<'q> {
    members: &'q [Member<'q>],
    group: &'q LightGroup,
    clipper: Option<&'q dyn VisibleSet>,
    to: Targets<'q>,
}

impl Integrate<'_> {
    /// E, S and the visible fraction of receiver `ri` from each light of the group, into
    /// `out` (one entry a light); its intervals, light by light, to `keep` where given.
    fn one(
        &self,
        ri: usize,
        (visible, hint, part): &mut Scratch,
        c: &mut QueryCounters,
        out: &mut [[f64; 3]],
        mut keep: Option<&mut KeepFn>,
    ) {
        let r = &self.to.receivers[ri];
        match self.clipper {
            Some(v) => v.visible_from(r.x, Some(r.n), (r.geom, r.prim), visible, c, hint),
            None => {
                visible.clear();
                visible.push([0.0, 1.0]);
            }
        }
        // Evaluated at `kernel_at` where given (a copy only then).
        let at;
        let r = match self.to.kernel_at {
            Some(kx) => {
                at = Receiver { x: kx[ri], ..*r };
                &at
            }
            None => r,
        };
        let single = self.members.len() == 1;
        for (m, (o, mem)) in out.iter_mut().zip(self.members).enumerate() {
            let ivs: &[[f64; 2]] = if single {
                visible
            } else {
                self.group.restrict(m, visible, part);
                part
            };
            let (e, sp) = evaluate(mem.light, &mem.geom, r, ivs);
            *o = [e, sp, ivs.iter().map(|iv| iv[1] - iv[0]).sum()];
            if let Some(keep) = keep.as_deref_mut() {
                keep(m, ivs);
            }
        }
    }
}

fn fresh_scratch() -> Scratch {
    (Vec::new(), Vec::new(), Vec::new())
}

fn add_counters(mut a: QueryCounters, b: QueryCounters) -> QueryCounters {
    a += b;
    a
}

/// The E, S (`evaluate`), visible fraction and (where kept) visible intervals of the
/// group's lights `members` at the receivers of `to`, written into `col`: the group's
/// clipper queried once per receiver, each light integrating its part; with no clipper
/// every light is unoccluded. In parallel over fixed chunks of receivers, each computed
/// alone, so that nothing depends on the thread count.
fn query_column(
    members: &[Member],
    group: &LightGroup,
    clipper: Option<&dyn VisibleSet>,
    to: Targets,
    col: Column,
) -> QueryCounters {
    let work = Integrate {
        members,
        group,
        clipper,
        to,
    };
    match to.who {
        None => every_receiver(&work, col),
        Some(who) => some_receivers(&work, who, col),
    }
}

/// `query_column` for every receiver: written in place, receiver-major rows of nl.
fn every_receiver(work: &Integrate, col: Column) -> QueryCounters {
    let (members, receivers) = (work.members, work.to.receivers);
    let k = members.len();
    let nl = col.nl.max(1);
    let keep = col.intervals.is_some();
    let mut ivs: Vec<Option<&mut [Vec<[f64; 2]>]>> = match col.intervals {
        Some(v) => v.chunks_mut(CHUNK * nl).map(Some).collect(),
        None => (0..receivers.len().div_ceil(CHUNK)).map(|_| None).collect(),
    };
    col.irradiance
        .par_chunks_mut(CHUNK * nl)
        .zip(col.specular.par_chunks_mut(CHUNK * nl))
        .zip(col.fraction.par_chunks_mut(CHUNK * nl))
        .zip(ivs.par_iter_mut())
        .enumerate()
        .map_init(fresh_scratch, |scratch, (ch, (((e, sp), f), iv))| {
            let mut c = QueryCounters::default();
            let mut out = vec![[0.0; 3]; k];
            // A run per chunk: the chunks are fixed, so nothing depends on the thread
            // count.
            scratch.1.clear();
            let r0 = ch * CHUNK;
            for i in 0..CHUNK.min(receivers.len() - r0) {
                let mut put = |m: usize, v: &[[f64; 2]]| {
                    if let Some(iv) = iv.as_deref_mut() {
                        iv[i * nl + members[m].li] = v.to_vec();
                    }
                };
                let keep: Option<&mut KeepFn> = if keep { Some(&mut put) } else { None };
                work.one(r0 + i, scratch, &mut c, &mut out, keep);
                for (m, v) in members.iter().zip(&out) {
                    let at = i * nl + m.li;
                    [e[at], sp[at], f[at]] = *v;
                }
            }
            c
        })
        .reduce(QueryCounters::default, add_counters)
}

/// `query_column` for the receivers `who`: computed per chunk in parallel, then written in
/// order.
fn some_receivers(work: &Integrate, who: &[u32], col: Column) -> QueryCounters {
    let members = work.members;
    let k = members.len();
    let nl = col.nl.max(1);
    let keep = col.intervals.is_some();
    type Part = (Vec<[f64; 3]>, Vec<Vec<[f64; 2]>>, QueryCounters);
    let parts: Vec<Part> = who
        .par_chunks(CHUNK)
        .map_init(fresh_scratch, |scratch, ch| {
            let mut c = QueryCounters::default();
            let mut kept = Vec::new();
            let mut v = vec![[0.0; 3]; ch.len() * k];
            scratch.1.clear();
            for (i, &ri) in ch.iter().enumerate() {
                let mut put = |_: usize, iv: &[[f64; 2]]| kept.push(iv.to_vec());
                let keep: Option<&mut KeepFn> = if keep { Some(&mut put) } else { None };
                work.one(
                    ri as usize,
                    scratch,
                    &mut c,
                    &mut v[i * k..(i + 1) * k],
                    keep,
                );
            }
            (v, kept, c)
        })
        .collect();
    let mut ivs = col.intervals;
    let mut c = QueryCounters::default();
    for (ch, (v, kept, pc)) in who.chunks(CHUNK).zip(parts) {
        c += pc;
        let mut kept = kept.into_iter();
        for (&ri, vs) in ch.iter().zip(v.chunks(k)) {
            for (m, &[e, sp, f]) in members.iter().zip(vs) {
                let at = ri as usize * nl + m.li;
                (col.irradiance[at], col.specular[at], col.fraction[at]) = (e, sp, f);
                if let (Some(ivs), Some(iv)) = (ivs.as_deref_mut(), kept.next()) {
                    ivs[at] = iv;
                }
            }
        }
    }
    c
}

/// The timing split of one clipper over the receivers `who` (None: all): seconds of a
/// selection-only pass (`VisibleSet::select_only`) and of a visibility-only pass
/// (`visible_coherent` in the same runs as the full pass, no integration). Run after the
/// full pass, so on a structure already in cache: they split its time approximately.
fn split_passes(
    clipper: &dyn VisibleSet,
    receivers: &[Receiver],
    who: Option<&[u32]>,
) -> (f64, f64) {
    let index: Vec<u32>;
    let who = match who {
        Some(w) => w,
        None => {
            index = (0..receivers.len() as u32).collect();
            &index
        }
    };
    let t = Instant::now();
    let selected: usize = who
        .par_chunks(CHUNK)
        .map(|ch| {
            ch.iter()
                .map(|&ri| clipper.select_only(receivers[ri as usize].x))
                .sum::<usize>()
        })
        .sum();
    let select_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let hid: u64 = who
        .par_chunks(CHUNK)
        .map_init(
            || (Vec::new(), Vec::new()),
            |(scratch, hint): &mut (Vec<[f64; 2]>, Vec<u32>), ch| {
                let mut c = QueryCounters::default();
                hint.clear();
                for &ri in ch {
                    clipper.visible_coherent(receivers[ri as usize].x, scratch, &mut c, hint);
                }
                c.hid
            },
        )
        .sum();
    let visible_s = t.elapsed().as_secs_f64();
    // The counts are used so that neither pass can be optimised away.
    std::hint::black_box((selected, hid));
    (select_s, visible_s)
}

/// The clipper of one light over `occ`, the one factory of every analytic method (None
/// for no occluder, or a buffer that holds nothing for the receivers it was filtered to).
pub fn build_clipper(
    light: &LinearLight,
    occ: &Occluders,
    selection: Selection,
    opts: &SelectionOptions,
    points: Option<&[DVec3]>,
) -> Result<Option<Box<dyn VisibleSet + Send>>, ResolutionError> {
    if occ.is_empty() {
        return Ok(None);
    }
    let (n, g) = (opts.rob.sectors, opts.grid);
    Ok(Some(match selection {
        Selection::Rob => {
            let rob = Rob::build_for(light, occ, &opts.rob, points);
            // Nothing can shadow the receivers: keep no buffer at all.
            if rob.is_empty() {
                return Ok(None);
            }
            Box::new(rob)
        }
        Selection::LightBuffer => Box::new(LightBuffer::build(light, occ, n)?),
        Selection::Grid => Box::new(Grid::build(light, occ, g)?),
        Selection::Combined => Box::new(Combined::build(light, occ, n, g)?),
        Selection::Brute => Box::new(Brute::new(light, occ)),
        Selection::Events => Box::new(EventClipper::build(light, occ, &opts.rob)),
    }))
}

/// E and S (the diffuse irradiance and the glossy term) of receiver `r` from one light,
/// from the light's visible intervals at r (before the horizon clip, which both integrals
/// apply): the per-(receiver, light) evaluation of every analytic loop.
#[inline]
pub fn evaluate(
    light: &LinearLight,
    geom: &LightGeometry,
    r: &Receiver,
    visible: &[[f64; 2]],
) -> (f64, f64) {
    let e = light.intensity * Kernel::with_geometry(geom, r.x, r.n).integral_over(visible);
    let s = if r.gloss.is_active() {
        light.intensity * SpecularKernel::new(geom, r.x, r.n, r.gloss).integral_over(visible)
    } else {
        0.0
    };
    (e, s)
}

/// Bounds of the receiver points (in parallel: min and max are exact, so any grouping gives
/// the same bounds).
pub fn receiver_bounds(rs: &[Receiver]) -> (DVec3, DVec3) {
    rs.par_iter().map(|r| (r.x, r.x)).reduce(
        || (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), (a, b)| (lo.min(a), hi.max(b)),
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
    occluders_within(scene, light, &ReceiverReach::of(scene, receivers))
}

/// What `occluders_for` needs of the receivers and the scene, the same for every light: the
/// receivers' bounds and the margin of "strictly" (64 roundings of the scene's size).
/// A pass computes it once for all its lights (the bounds read every receiver).
#[derive(Clone, Copy, Debug)]
pub struct ReceiverReach {
    lo: DVec3,
    hi: DVec3,
    margin: f64,
}

impl ReceiverReach {
    /// The reach of `receivers` in `scene`.
    pub fn of(scene: &Scene, receivers: &[Receiver]) -> ReceiverReach {
        let (lo, hi) = receiver_bounds(receivers);
        let (slo, shi) = scene.bounds();
        ReceiverReach {
            lo,
            hi,
            margin: 64.0 * (f64::EPSILON / 2.0) * (shi - slo).length().max(1.0),
        }
    }
}

/// `occluders_for` from the receivers' `reach` (`ReceiverReach::of` the same scene).
pub fn occluders_within(scene: &Scene, light: &LinearLight, reach: &ReceiverReach) -> Occluders {
    let ReceiverReach { lo, hi, margin } = *reach;
    if !(lo.cmple(hi).all()) {
        // No receiver: nothing to shadow.
        return Occluders::default();
    }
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
    Occluders::from_scene_where(scene, |m| (0..m.triangle_count()).any(|i| can_shadow(m, i)))
}
