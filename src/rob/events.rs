//! Silhouette events on the buffer: the visible light of a receiver from the mesh edges
//! that change the depth along the light, found by the ray-oriented buffer, instead of
//! from every triangle that meets the light triangle (soft shadow volumes for ray tracing,
//! Laine et al. 2005, applied to a segment; docs/design.md, "Silhouette events").
//!
//! Frame: the light's (`visibility::frame`), light from z = -1 to z = +1. For a receiver P,
//! the depth d(z) is the number of occluder faces that the open segment from P to the light
//! point (0, 0, z) crosses; the light is visible where d = 0. As z moves up the light, d
//! changes only where the segment sweeps over a mesh edge inside the light triangle, or
//! where the light itself passes through a face:
//! - an edge e = (u, v) crossing the triangle at a point projecting to z_e gives, for each
//!   face on it, +1 when the face lies on the side of the plane (P, u, v) that the segment
//!   enters above z_e (the side of +z), -1 otherwise. Two faces on opposite sides cancel
//!   (not a silhouette from P); on the same side they give +-2 (a silhouette); a boundary
//!   edge +-1; a non-manifold edge the sum. Computed from the edge's own ends and the faces'
//!   opposite vertices, so the two faces of an edge see one and the same event;
//! - a face the light crosses strictly inside at z_f gives +1 above z_f when P and the light
//!   above z_f are on opposite sides of its plane, -1 otherwise.
//!
//! Summing the steps from the lower end gives S(z) = d(z) - d(lower end). Since d >= 0 and
//! the light is visible exactly where d = 0, the visible set is {S = min S} when any light
//! is visible, and empty otherwise: one occlusion ray to the middle of the widest interval
//! of the lowest level decides (`visibility::Occlusion`: Embree in a render, the exact
//! segment test elsewhere). A second ray to the middle of the widest interval of another
//! level must find it blocked (the self-check); a receiver that fails it, or meets a
//! degenerate configuration (an edge through the light, a face seen edge-on, the light
//! meeting a face's edge or vertex), takes the exact triangle path (`visibility::Brute`),
//! and `QueryCounters::fallbacks` counts it.
//!
//! Which edges: faces are welded by their exact vertex coordinates; edges between two
//! faces of one plane with the faces on either side never are silhouettes and are left
//! out, and so are edges that no point of the light sees as a silhouette (`unseen_fold`:
//! such an edge is a silhouette from no receiver either); edge-on faces (whose plane holds
//! the axis) cast no shadow by the convention of `visibility::axis`, and degenerate faces
//! (zero area) none by the same measure-zero argument, so neither takes part. The buffer
//! over the remaining edges is the triangle buffer's scan-conversion over segments
//! (`SpanPlan::of_segments`): its five formulas admit every edge that can cross a
//! receiver's light triangle.

use std::cell::RefCell;
use std::sync::{Arc, OnceLock};
use std::time::Instant;

use glam::DVec3;
use rayon::prelude::*;

use super::cells::cell_index;
use super::cells::{Rob, SpanPlan};
use super::scan_conversion::{RobOptions, Thin, ITEM_MASK, SLABS, SLAB_SHIFT};
use super::topology::Topology;
use crate::light::LinearLight;
use crate::visibility::axis::{classify, AxisContact, Contact};
use crate::visibility::frame::{to_light_parameter, Cyl, LightFrame};
use crate::visibility::occluders::clippable;
use crate::visibility::{
    Brute, BuildStats, Laps, LightPlane, Occluders, Occlusion, QueryCounters, SegmentTest,
    VisibleSet,
};

/// Relative size below which a face's area, or the dihedral deviation between two faces
/// of an edge, counts as zero: a face (or a fold) that thin hides at most a sliver of the
/// light of relative size ~1e-12 from any receiver, below the 1e-9 to which the tests hold
/// the visible intervals, and deciding it exactly would need exact predicates on the
/// rotated coordinates.
const FLAT: f64 = 1e-12;

/// An orientation n . (P - u) (`FacePlane`) within this fraction of |v - u| |w - u| |P - u|
/// is not trusted to give its sign: the f64 evaluation errs by a few ulps of that product
/// (16 ulps covers the cross product of the differences, rounded once each, the difference
/// P - u and the dot).
const ORIENT_TOL: f64 = 16.0 * f64::EPSILON;

/// An edge crossing the light plane within this many ulps of its coordinates from the
/// axis meets the light itself (or nearly): which side of the light it passes is not
/// decided by its rounded crossing point.
const AXIS_TOL: f64 = 64.0 * f64::EPSILON;

/// A crossing point closer to the receiver than this fraction of the receiver's distance
/// from the axis projects onto the light with an error that rounding can make large; such
/// a receiver is answered by the triangle path (the horizon clip keeps a receiver's own
/// surface out of its light triangle, so this is an edge passing through the receiver).
const NEAR_P: f64 = 1e-7;

/// The (geometry, primitive) of a point on no triangle (`embree::NO_EXCLUSION`).
pub const NO_TRIANGLE: u32 = u32::MAX;

/// An event within this distance (frame z, the light being 2 long) of an end of the
/// light's part above the horizon shifts every level alike but over at most this much of
/// the light: whether it exists need not be decided. 1e-10 is 5e-11 of the light, below the
/// 1e-9 to which the tests hold the intervals.
const END_BAND: f64 = 1e-10;

/// A face the light's axis crosses strictly inside, at height z, with its (unnormalised)
/// normal.
#[derive(Clone, Copy, Debug)]
struct Pierce {
    z: f64,
    normal: DVec3,
}

/// How the light's axis meets a face kept for the events.
enum AxisMeet {
    /// Not at all.
    Apart,
    /// Strictly inside the face.
    Pierce(Pierce),
    /// At an edge or vertex of the face, at this height.
    Touch(f64),
}

/// The mesh edges of one light's occluders that can carry an event, with their faces'
/// planes, and the faces the light's axis meets.
#[derive(Debug, Default)]
pub struct EdgeSet {
    /// The edges, indexed by edge id (the pieces' `tri`, and the cells' entries once
    /// `plan` has mapped them).
    recs: Vec<EdgeRec>,
    /// The planes of a non-manifold edge's faces beyond its first two.
    more: Vec<FacePlane>,
    pierces: Vec<Pierce>,
    /// Heights where the axis meets a face at an edge or vertex of it.
    touches: Vec<f64>,
    /// Faces taken (after edge-on and degenerate ones), edges made and flat edges dropped.
    pub faces: usize,
    /// Edges before dropping the flat ones.
    pub welded: usize,
    /// Edges of two faces left out because no point of the light sees them as a
    /// silhouette (`unseen_fold`).
    pub unseen: usize,
}

/// One edge as a query reads it: its ends, and the planes of its first two faces (`faces`
/// in all; the others at `EdgeSet::more[more..]`). 128 bytes, aligned: the ends, read for
/// every candidate, fill one cache line, the faces the next.
#[repr(C, align(128))]
#[derive(Clone, Copy, Debug)]
struct EdgeRec {
    u: DVec3,
    v: DVec3,
    planes: [FacePlane; 2],
    faces: u32,
    more: u32,
    /// For an edge of two faces, the sides (`PLUS`, `MINUS`) of which both faces' planes
    /// can have some one light point (`light_sides`): the signs that a light point seeing
    /// the edge as a silhouette can give both; 0 for other edges.
    light: u8,
}

/// A face (u, v, w) on an edge (u, v) as its events need it: n = (v - u) x (w - u), and
/// |v - u| |w - u|, the scale of the rounding error of n . (P - u). The sign of
/// n . (P - u) is minus that of the orientation (u - P, v - P, w - P), which says on which
/// side of the plane (P, u, v) the face lies (module doc), so the two faces of an edge give
/// opposite steps from P (cancel) exactly where the signs differ.
#[derive(Clone, Copy, Debug, Default)]
struct FacePlane {
    n: DVec3,
    scale: f64,
}

impl FacePlane {
    fn of(u: DVec3, v: DVec3, w: DVec3) -> FacePlane {
        let (e, f) = (v - u, w - u);
        FacePlane {
            n: e.cross(f),
            scale: e.length() * f.length(),
        }
    }
}

impl EdgeSet {
    /// The edges of frame triangles `tris` (the light's occluders, culled where valid),
    /// welded among themselves, with the faces taken as welded vertices and their ids
    /// (what the exact fallback is made of, without a second copy of the triangles).
    pub fn new(tris: Vec<[DVec3; 3]>) -> (EdgeSet, Vec<DVec3>, Vec<[u32; 3]>) {
        let mut topo = Topology::of(tris.iter().copied());
        let ids: Vec<u32> = (0..tris.len() as u32).collect();
        drop(tris);
        let verts = std::mem::take(&mut topo.pos);
        EdgeSet::from_topology(&topo, verts, &ids)
    }

    /// The edges of the faces `ids` of `topo`, whose welded vertices in the light's frame
    /// are `verts` (each computed as the occluders' corners are, so a face is its frame
    /// triangle bit for bit). Faces the clippers do not take (`clippable`), faces of zero
    /// area and edge-on faces are left out, and so are edges with two faces left that are
    /// flat or that no light point sees as a silhouette; returns the edges, `verts`, and
    /// the faces kept as welded vertices.
    pub fn from_topology(
        topo: &Topology,
        verts: Vec<DVec3>,
        ids: &[u32],
    ) -> (EdgeSet, Vec<DVec3>, Vec<[u32; 3]>) {
        let mut es = EdgeSet::default();
        let mut on = vec![false; topo.faces()];
        // Each face's part, in parallel and in order: left out (None), or kept with where
        // the axis meets it.
        let looks: Vec<Option<(u32, AxisMeet)>> = ids
            .par_iter()
            .map(|&f| {
                let t = topo.faces[f as usize].map(|i| verts[i as usize]);
                if !clippable(&t) {
                    return None;
                }
                let n = (t[1] - t[0]).cross(t[2] - t[0]);
                let scale = (t[1] - t[0]).length() * (t[2] - t[0]).length();
                if !(n.length() > FLAT * scale) {
                    return None;
                }
                match classify(&t) {
                    (AxisContact::EdgeOn, _) => None,
                    (AxisContact::At(z), Some((_, _, Contact::Inside))) => {
                        Some((f, AxisMeet::Pierce(Pierce { z, normal: n })))
                    }
                    (AxisContact::At(z), _) => Some((f, AxisMeet::Touch(z))),
                    _ => Some((f, AxisMeet::Apart)),
                }
            })
            .collect();
        let mut fv: Vec<[u32; 3]> = Vec::with_capacity(looks.len());
        for (f, axis) in looks.into_iter().flatten() {
            match axis {
                AxisMeet::Pierce(p) => es.pierces.push(p),
                AxisMeet::Touch(z) => es.touches.push(z),
                AxisMeet::Apart => {}
            }
            on[f as usize] = true;
            fv.push(topo.faces[f as usize]);
        }
        es.faces = fv.len();
        // Per edge, the number of its faces kept (FLAT_EDGE where those are a flat pair),
        // then the records of the edges that keep any, made in place in edge order: the
        // records are most of a light's memory, so they are sized exactly, never grown.
        const FLAT_EDGE: u32 = u32::MAX;
        const UNSEEN_EDGE: u32 = u32::MAX - 1;
        let kept = |k: usize| {
            topo.sides[topo.start[k] as usize..topo.start[k + 1] as usize]
                .iter()
                .filter(|s| on[s.0 as usize])
                .map(|s| verts[s.1 as usize])
        };
        let ends = |k: usize| {
            let (lo, hi) = topo.ends[k];
            (verts[lo as usize], verts[hi as usize])
        };
        let counts: Vec<u32> = (0..topo.edges())
            .into_par_iter()
            .map(|k| {
                let faces = kept(k).count() as u32;
                let mut opp = kept(k);
                match (faces, opp.next(), opp.next()) {
                    (2, Some(w0), Some(w1)) if flat(ends(k).0, ends(k).1, w0, w1) => FLAT_EDGE,
                    (2, Some(w0), Some(w1)) if unseen_fold(ends(k).0, ends(k).1, w0, w1) => {
                        UNSEEN_EDGE
                    }
                    _ => faces,
                }
            })
            .collect();
        // (edge, offset of its faces beyond two in `more`), for the edges given a record.
        let mut made: Vec<(u32, u32)> = Vec::new();
        let mut extra = 0u32;
        for (k, &n) in counts.iter().enumerate() {
            es.welded += (n > 0) as usize;
            es.unseen += (n == UNSEEN_EDGE) as usize;
            if n > 0 && n != FLAT_EDGE && n != UNSEEN_EDGE {
                made.push((k as u32, extra));
                extra += n.saturating_sub(2);
            }
        }
        es.recs = made
            .par_iter()
            .map(|&(k, more)| {
                let k = k as usize;
                let (u, v) = ends(k);
                let mut opp = kept(k).map(|w| FacePlane::of(u, v, w));
                let planes = [
                    opp.next().unwrap_or_default(),
                    opp.next().unwrap_or_default(),
                ];
                let light = if counts[k] == 2 {
                    light_sides(&planes[0], u) & light_sides(&planes[1], u)
                } else {
                    0
                };
                EdgeRec {
                    u,
                    v,
                    planes,
                    faces: counts[k],
                    more,
                    light,
                }
            })
            .collect();
        es.more.reserve_exact(extra as usize);
        for &(k, _) in made.iter().filter(|m| counts[m.0 as usize] > 2) {
            let (u, v) = ends(k as usize);
            es.more
                .extend(kept(k as usize).skip(2).map(|w| FacePlane::of(u, v, w)));
        }
        (es, verts, fv)
    }

    /// Number of edges kept (welded, less the flat ones).
    pub fn len(&self) -> usize {
        self.recs.len()
    }

    /// True when no edge is kept.
    pub fn is_empty(&self) -> bool {
        self.recs.is_empty()
    }
}

/// Whether the faces (u, v, w1) and (u, v, w2) lie in one plane on either side of their
/// edge (to `FLAT`): then the edge is never a silhouette.
fn flat(u: DVec3, v: DVec3, w1: DVec3, w2: DVec3) -> bool {
    let e = v - u;
    let (n1, n2) = (e.cross(w1 - u), e.cross(w2 - u));
    let vol = n1.dot(w2 - u);
    vol.abs() <= FLAT * n1.length() * (w2 - u).length() && n1.dot(n2) < 0.0
}

/// A face's plane has a light point on its positive side (n . (L - u) > 0, `FacePlane`).
const PLUS: u8 = 1;
/// A face's plane has a light point on its negative side.
const MINUS: u8 = 2;

/// The sides (`PLUS`, `MINUS`) of face plane `f` of an edge from `u` on which some point
/// of the light (0, 0, z), z in [-1, 1], may lie: n . (L - u) is affine in z, so a side
/// that neither end of the light is on beyond the wedge filter's margin (`WEDGE_MARGIN`,
/// its error bound argued there for a box; the light is a box of no width) has no light
/// point on it.
fn light_sides(f: &FacePlane, u: DVec3) -> u8 {
    let mut sides = 0;
    for z in [-1.0, 1.0] {
        let d = DVec3::new(0.0, 0.0, z) - u;
        let o = f.n.dot(d);
        let tol = WEDGE_MARGIN * f.scale * d.abs().element_sum();
        // Written so that a NaN (never from finite frame coordinates) keeps both sides.
        if !(o < -tol) {
            sides |= PLUS;
        }
        if !(o > tol) {
            sides |= MINUS;
        }
    }
    sides
}

/// The sides swapped (`PLUS` for `MINUS`): a receiver's signs for the faces of the edge
/// where it has an event are the opposite of the light point's (`unseen_fold`).
fn opposite(sides: u8) -> u8 {
    ((sides & PLUS) << 1) | ((sides & MINUS) >> 1)
}

/// Whether the edge (u, v) of the faces (u, v, w1) and (u, v, w2), in the light's frame,
/// is a silhouette from no point of the light (0, 0, z), z in [-1, 1]: then it carries no
/// event for any receiver, and is left out. An event of a receiver P at light point L is
/// where the segment P L crosses the edge at a point q strictly between them; every plane
/// through the edge holds q, so P and L lie on opposite sides of each face's plane
/// (n . (P - u) = -t n . (L - u) with t = |P - q| / |L - q| > 0): the two faces' signs
/// (`FacePlane`) from P are the opposite of those from L, so they agree from P exactly
/// where they agree from L. The edge is left out where no side is shared by both faces'
/// `light_sides`; those it shares are kept in its record (`EdgeRec::light`), and the wedge
/// filter asks a receiver's box for their opposite.
fn unseen_fold(u: DVec3, v: DVec3, w1: DVec3, w2: DVec3) -> bool {
    light_sides(&FacePlane::of(u, v, w1), u) & light_sides(&FacePlane::of(u, v, w2), u) == 0
}

/// Why a receiver leaves the events path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Fallback {
    Degenerate,
    SelfCheck,
}

/// A run of one level between two event heights: (lo, hi, level).
type Run = (f64, f64, i32);

/// An event: (height, step).
type Event = (f64, i32);

thread_local! {
    /// A query's events (z, step) and level runs: reused, so that a query allocates
    /// nothing once they have grown.
    static SCRATCH: RefCell<(Vec<Event>, Vec<Run>, Vec<u32>)> =
        const { RefCell::new((Vec::new(), Vec::new(), Vec::new())) };
}

/// What the events clipper of one light keeps beside its buffer, shared by every range of
/// sectors: the edges' faces, the light, the frame triangles and the exact fallback made of
/// them on the first receiver that needs it.
#[derive(Debug)]
pub struct EventShared {
    pub edges: EdgeSet,
    light: LinearLight,
    frame: LightFrame,
    /// The faces (welded vertices, and their ids) the fallback is made of.
    verts: Vec<DVec3>,
    faces: Vec<[u32; 3]>,
    fallback: OnceLock<Brute>,
    /// Where the plan's entries carry their slabs (`scan_conversion::Thin`): per cell, the
    /// r from which a receiver is in slab 1 (`ReceiverBoxes::split`).
    split: Option<Vec<f64>>,
}

impl EventShared {
    /// The exact triangle path over the faces, made on first use.
    fn fallback(&self) -> &Brute {
        self.fallback.get_or_init(|| {
            let v = &self.verts;
            let tris = self
                .faces
                .iter()
                .map(|f| f.map(|i| v[i as usize]))
                .collect();
            Brute::of_frame(self.frame, tris)
        })
    }
}

/// The first phase of the events clipper of `light` over `occ` (see `Rob::build_for` for
/// `filter`): the edges, their buffer's plan, and what the ranges share. With `topology`,
/// the adjacency of the scene whose triangles `occ.face` numbers, the edges are taken from
/// it; otherwise the occluders are welded here.
pub fn plan(
    light: &LinearLight,
    occ: Occluders,
    opts: &RobOptions,
    filter: Option<&[DVec3]>,
    topology: Option<&Topology>,
) -> (SpanPlan, Arc<EventShared>) {
    let start = Instant::now();
    let mut laps = Laps::start();
    let frame = LightFrame::new(light);
    let cull = opts.cull.then(|| occ.cullable(light, &opts.outside));
    let triangles = occ.len();
    let ((edges, verts, faces), culled) = match (topology, occ.face.as_deref()) {
        (Some(topo), Some(face)) if face.len() == occ.len() => {
            // The faces are taken from the welded vertices in the frame: no frame
            // triangles are made (the fallback keeps the vertices and the faces' ids).
            let (idx, culled) = occ.kept(light, cull.as_deref());
            let ids: Vec<u32> = idx.iter().map(|&i| face[i as usize]).collect();
            let origin = occ.origin;
            drop(occ);
            drop(idx);
            laps.lap("cull");
            let verts = topo
                .pos
                .par_iter()
                .map(|&p| frame.to_frame_from(origin, p))
                .collect();
            (EdgeSet::from_topology(topo, verts, &ids), culled)
        }
        _ => {
            let (tris, _, culled) = occ.in_frame(&frame, light, cull.as_deref());
            drop(occ);
            laps.lap("cull and frame");
            (EdgeSet::new(tris), culled)
        }
    };
    laps.lap("edges");
    let (n, m) = (opts.sectors.max(1), opts.bands.max(1));
    let mut boxes = filter.map(|rs| ReceiverBoxes::of(&frame, rs, n, m));
    if boxes.is_some() {
        laps.lap("receiver boxes");
    }
    let r_max = boxes.as_mut().map(|b| std::mem::take(&mut b.r_max));
    let recs = &edges.recs;
    let wedge = |e: u32, cell: usize| {
        boxes
            .as_ref()
            .map_or(u8::MAX, |b| b.may_be_silhouette(&recs[e as usize])(cell))
    };
    let thin: Option<&Thin> = boxes.is_some().then_some(&wedge);
    let mut plan = SpanPlan::of_segments(frame, recs, |r| [r.u, r.v], opts, r_max, thin);
    // Where the scan thinned (its entries then carry their slabs), the query needs the
    // cells' splits.
    let split = boxes.and_then(|b| plan.thinned.then_some(b.split));
    laps.lap("scan");
    plan.stats.phases = laps.phases();
    plan.stats.triangles = triangles;
    plan.stats.culled = culled;
    plan.stats.unseen = edges.unseen;
    plan.stats.build_s = start.elapsed().as_secs_f64();
    let shared = EventShared {
        edges,
        light: light.clone(),
        frame,
        verts,
        faces,
        fallback: OnceLock::new(),
        split,
    };
    (plan, Arc::new(shared))
}

/// One slab's box of `ReceiverBoxes`: centre, half extents, and its sector's axes.
type SlabBox = (DVec3, DVec3, (f64, f64));

/// Bounds of the receivers that read each cell, as boxes in the axes of the cell's sector
/// (radial, tangential, z about the sector's middle angle), for the wedge filter: an edge of
/// two faces is a silhouette from P only where P is on the same side of both faces' planes
/// taken with their faces' sides (module doc: the steps cancel otherwise), so an edge whose
/// two planes' signs are fixed and opposite over a box of receivers never carries an event
/// for any of them. Each cell's receivers are split into `SLABS` slabs by their distance r
/// from the axis (below and from the middle of the cell's r range), each with its own box:
/// a cell stores an edge that some slab needs, and tells the query which slabs do.
struct ReceiverBoxes {
    /// Per cell and slab (index cell * SLABS + slab): the box's centre (frame coordinates),
    /// half extents along the axes, and the axes (its sector's middle direction, cos and
    /// sin: kept with the box, so the filter finds them without dividing the cell by m);
    /// None where no receiver is in the slab.
    boxes: Vec<Option<SlabBox>>,
    /// Per cell: the r from which its receivers are in slab 1 (infinite for a cell no
    /// receiver reads).
    split: Vec<f64>,
    /// The receiver filter, per cell the largest r of its receivers (`receiver_reach`,
    /// computed in the same pass), until the plan takes it.
    r_max: Vec<f64>,
}

/// The relative margin by which both planes' signs must be fixed over a box: the f64
/// evaluation errs by some 1e-15 of |e| |w - u| |Q - u| (a cross product and a dot of
/// differences, each correct to a few ulps of itself), and the box is widened by 1e-9 of
/// its size and position for the receivers' rotation into it; 1e-9 is six orders above the
/// first and keeps every decision certain at the cost of the thinnest wedges.
const WEDGE_MARGIN: f64 = 1e-9;

/// Receivers a cell needs (as estimated from a sample) for them to be split into two
/// slabs.
const SPLIT_MIN_RECEIVERS: usize = 128;

/// One receiver in this many chooses the cells' splits.
const SPLIT_SAMPLE: usize = 16;

/// The slab of a receiver at distance `r` from the axis in a cell split at `split`: the
/// build and the query both decide it so, from the same r (`receiver_cell`'s, the light
/// plane's `r_p`: the same hypot).
#[inline]
fn slab_of(r: f64, split: f64) -> usize {
    (r >= split) as usize
}

impl ReceiverBoxes {
    fn of(frame: &LightFrame, rs: &[DVec3], n: u32, m: u32) -> ReceiverBoxes {
        let axes: Vec<(f64, f64)> = (0..n)
            .map(|i| {
                let t = std::f64::consts::TAU * (i as f64 + 0.5) / n as f64;
                (t.cos(), t.sin())
            })
            .collect();
        let cells = (n * m) as usize;
        // A receiver's cell, r and point in its sector's axes.
        let place = |x: DVec3| {
            let p = frame.to_frame(x);
            let (sector, cell, r) = super::scan_conversion::receiver_sector_cell(p, n, m);
            let (c, s) = axes[sector as usize];
            (
                cell as usize,
                r,
                DVec3::new(p.x * c + p.y * s, p.y * c - p.x * s, p.z),
            )
        };
        // In parallel over fixed chunks, a run of consecutive receivers in one cell
        // (neighbouring pixels, mostly) kept as one entry, the runs merged in order (min,
        // max and sums: the result does not depend on the chunks). First every
        // `SPLIT_SAMPLE`th receiver, for each cell's r range and a count of its receivers;
        // any split serves (the build and the query place a receiver by the same split),
        // so a sample chooses it. Then every receiver, for the slabs' boxes and r_max.
        let sampled: Vec<Vec<(usize, f64, f64, u32)>> = rs
            .par_chunks(4096)
            .map(|ch| {
                let mut out: Vec<(usize, f64, f64, u32)> = Vec::new();
                for &x in ch.iter().step_by(SPLIT_SAMPLE) {
                    let (cell, r, _) = place(x);
                    match out.last_mut() {
                        Some((k, lo, hi, c)) if *k == cell => {
                            (*lo, *hi, *c) = (lo.min(r), hi.max(r), *c + 1)
                        }
                        _ => out.push((cell, r, r, 1)),
                    }
                }
                out
            })
            .collect();
        let mut r_lo = vec![f64::INFINITY; cells];
        let mut r_hi = vec![f64::NEG_INFINITY; cells];
        let mut count = vec![0u32; cells];
        for (cell, lo, hi, c) in sampled.into_iter().flatten() {
            r_lo[cell] = r_lo[cell].min(lo);
            r_hi[cell] = r_hi[cell].max(hi);
            count[cell] += c;
        }
        // A cell read by few receivers gains less from two boxes than the second box test
        // of each of its entries costs: it keeps one slab (slab 1, from any r).
        let split: Vec<f64> = (0..cells)
            .map(|c| {
                if count[c] as usize * SPLIT_SAMPLE >= SPLIT_MIN_RECEIVERS && r_lo[c] < r_hi[c] {
                    0.5 * (r_lo[c] + r_hi[c])
                } else {
                    f64::NEG_INFINITY
                }
            })
            .collect();
        type Run = (usize, DVec3, DVec3, f64);
        let runs: Vec<Vec<Run>> = rs
            .par_chunks(4096)
            .map(|ch| {
                let mut out: Vec<Run> = Vec::new();
                for &x in ch {
                    let (cell, r, q) = place(x);
                    let v = cell * SLABS + slab_of(r, split[cell]);
                    match out.last_mut() {
                        Some((k, lo, hi, rm)) if *k == v => {
                            (*lo, *hi, *rm) = (lo.min(q), hi.max(q), rm.max(r))
                        }
                        _ => out.push((v, q, q, r)),
                    }
                }
                out
            })
            .collect();
        let mut lohi = vec![(DVec3::INFINITY, DVec3::NEG_INFINITY); cells * SLABS];
        let mut r_max = vec![0.0f64; cells];
        for (v, lo, hi, r) in runs.into_iter().flatten() {
            let b = &mut lohi[v];
            *b = (b.0.min(lo), b.1.max(hi));
            let rm = &mut r_max[v / SLABS];
            *rm = rm.max(r);
        }
        let boxes = lohi
            .iter()
            .enumerate()
            .map(|(v, &(lo, hi))| {
                if !(lo.cmple(hi).all() && lo.is_finite() && hi.is_finite()) {
                    return None;
                }
                let (c, s) = axes[v / SLABS / m as usize];
                let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
                let centre = DVec3::new(mid.x * c - mid.y * s, mid.x * s + mid.y * c, mid.z);
                let pad = WEDGE_MARGIN * (centre.length() + half.length());
                Some((centre, half + DVec3::splat(pad), (c, s)))
            })
            .collect();
        ReceiverBoxes {
            boxes,
            split,
            r_max,
        }
    }

    /// For edge `r`: per cell, the slabs (bit k: slab k) from some point of whose box `r`
    /// can be a silhouette (the others get no step from it): every slab with receivers
    /// but for an edge of two faces.
    fn may_be_silhouette<'b>(&'b self, r: &EdgeRec) -> impl Fn(usize) -> u8 + 'b {
        // Per face: n (`FacePlane`), whose sign of n . (Q - u) is fixed and opposite for the
        // two faces over a box where the edge is no silhouette; and the tolerance's scale.
        let planes = (r.faces == 2).then(|| r.planes.map(|f| (f.n, WEDGE_MARGIN * f.scale)));
        let u = r.u;
        // The signs a receiver with an event from the edge gives both faces: the opposite
        // of those of the light point it sees it at (`unseen_fold`).
        let wanted = opposite(r.light);
        move |cell: usize| {
            let mut bits = 0u8;
            for k in 0..SLABS {
                let Some((centre, half, (c, s))) = self.boxes[cell * SLABS + k] else {
                    continue;
                };
                let Some(planes) = planes else {
                    bits |= 1 << k;
                    continue;
                };
                let cu = centre - u;
                // |Q - u| over the box, bounded by L1 norms (no square root a box; the
                // margin is then at most sqrt(3) larger).
                let reach = cu.abs().element_sum() + half.element_sum();
                // The sides (`PLUS`, `MINUS`) of the plane that points of the box may be
                // on: one where the sign is fixed over the box, both where the box reaches
                // the plane.
                let sides = |(n, scale): (DVec3, f64)| -> u8 {
                    let mid = n.dot(cu);
                    let rad = half.x * (n.x * c + n.y * s).abs()
                        + half.y * (n.y * c - n.x * s).abs()
                        + half.z * n.z.abs();
                    let tol = scale * reach;
                    if mid - rad > tol {
                        PLUS
                    } else if mid + rad < -tol {
                        MINUS
                    } else {
                        PLUS | MINUS
                    }
                };
                if sides(planes[0]) & sides(planes[1]) & wanted != 0 {
                    bits |= 1 << k;
                }
            }
            bits
        }
    }
}

/// The events clipper of one light (or one range of its sectors): the edge buffer, what
/// the ranges share, and the occlusion ray.
pub struct EventClipper<'a> {
    rob: Rob,
    shared: Arc<EventShared>,
    /// None: the exact segment test over the frame triangles.
    rays: Option<&'a dyn Occlusion>,
}

impl<'a> EventClipper<'a> {
    /// The clipper over `rob` (a range of the plan's sectors).
    pub fn new(rob: Rob, shared: Arc<EventShared>, rays: Option<&'a dyn Occlusion>) -> Self {
        EventClipper { rob, shared, rays }
    }

    /// The whole clipper of `light` over `occ`, with the exact segment test for its rays.
    pub fn build(light: &LinearLight, occ: &Occluders, opts: &RobOptions) -> EventClipper<'a> {
        let (plan, shared) = plan(light, occ.clone(), opts, None, None);
        EventClipper::new(plan.cells(0..plan.sectors()), shared, None)
    }

    /// `build` for queries at the world points `receivers` only: the cells are filtered to
    /// them (the receiver filter and the wedge filter, as a render builds them), so a
    /// query elsewhere could miss events; the edges come from an adjacency of `occ` in
    /// world coordinates (`rob::topology`), as a render's come from the scene's.
    pub fn build_for(
        light: &LinearLight,
        occ: &Occluders,
        opts: &RobOptions,
        receivers: &[DVec3],
    ) -> EventClipper<'a> {
        // The edges from an adjacency of the occluders in their own coordinates, as a
        // render takes them from the scene's.
        let topo = Topology::of(occ.tris.iter().copied());
        let mut occ = occ.clone();
        occ.face = Some((0..occ.len() as u32).collect());
        let (plan, shared) = plan(light, occ, opts, Some(receivers), Some(&topo));
        EventClipper::new(plan.cells(0..plan.sectors()), shared, None)
    }

    fn occluded(&self, x: DVec3, y: DVec3, own: (u32, u32)) -> Option<bool> {
        match self.rays {
            Some(r) => r.occluded(x, y, own),
            None => SegmentTest {
                frame: self.rob.frame,
                tris: self.shared.fallback().triangles(),
            }
            .occluded(x, y, own),
        }
    }
}

impl EventClipper<'_> {
    /// The visible light seen from world point `x` (normal `n` where on a surface, triangle
    /// `own`), in s in [0, 1]; see the module doc.
    pub fn visible_at(
        &self,
        x: DVec3,
        n: Option<DVec3>,
        own: (u32, u32),
        out: &mut Vec<[f64; 2]>,
        c: &mut QueryCounters,
    ) {
        c.receivers += 1;
        match self.events_path(x, n, own, out, c) {
            Ok(()) => to_light_parameter(out),
            Err(_) => {
                c.fallbacks += 1;
                c.receivers -= 1;
                self.shared.fallback().visible(x, out, c);
            }
        }
    }

    fn events_path(
        &self,
        x: DVec3,
        n: Option<DVec3>,
        own: (u32, u32),
        out: &mut Vec<[f64; 2]>,
        c: &mut QueryCounters,
    ) -> Result<(), Fallback> {
        let frame = &self.rob.frame;
        let p = frame.to_frame(x);
        let lp = LightPlane::of(p).ok_or(Fallback::Degenerate)?;
        let n = n.filter(|n| n.length_squared() > 0.0 && n.is_finite());
        let (zl, zh) = match n {
            Some(n) => horizon(frame, p, n),
            None => (-1.0, 1.0),
        };
        out.clear();
        if !(zh > zl) {
            return Ok(());
        }
        if self.shared.edges.touches.iter().any(|&z| z > zl && z < zh) {
            return Err(Fallback::Degenerate);
        }
        SCRATCH.with_borrow_mut(|(events, runs, cands)| {
            events.clear();
            self.edge_events(&lp, p, (zl, zh), events, cands, c)?;
            self.pierce_events(p, (zl, zh), events, c)?;
            events.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
            levels(events, (zl, zh), runs);
            self.decide(x, own, &lp, runs, out, c)
        })
    }

    /// The edge events of the receiver at frame point `p` inside its light triangle
    /// restricted to [zl, zh].
    fn edge_events(
        &self,
        lp: &LightPlane,
        p: DVec3,
        (zl, zh): (f64, f64),
        events: &mut Vec<(f64, i32)>,
        cands: &mut Vec<u32>,
        c: &mut QueryCounters,
    ) -> Result<(), Fallback> {
        let cyl = Cyl::with_r(p, lp.r_p);
        let mut tested = 0u64;
        let (r_p, z_p) = (lp.r_p, lp.z_p);
        let edges = &self.shared.edges;
        // The bit of this receiver's slab in a thinned plan's entries: an entry without it
        // is no silhouette from anywhere in the slab's box.
        let slab = self.shared.split.as_ref().map(|split| {
            let cell = cell_index(cyl.theta, cyl.hav_phi, self.rob.n, self.rob.m) as usize;
            1u32 << (SLAB_SHIFT as usize + slab_of(r_p, split[cell]))
        });
        // The candidates first, then their records: the records' loads are issued
        // together (each candidate's tests would otherwise wait for its record in turn).
        cands.clear();
        self.rob.for_each_candidate(&cyl, &mut tested, |piece| {
            c.passed += 1;
            match slab {
                Some(bit) if piece & bit == 0 => {}
                Some(_) => cands.push(piece & ITEM_MASK),
                None => cands.push(piece),
            }
            true
        });
        c.tested += tested;
        let touch: f64 = cands.iter().map(|&k| edges.recs[k as usize].u.x).sum();
        std::hint::black_box(touch);
        for &piece in cands.iter() {
            let r = &edges.recs[piece as usize];
            let (u, v) = (r.u, r.v);
            let (du, dv) = (lp.delta(u), lp.delta(v));
            if (du > 0.0 && dv > 0.0) || (du < 0.0 && dv < 0.0) {
                continue;
            }
            c.clipped += 1;
            // The faces' sides of P: +1 per face with n . (P - u) > 0, -1 per other face.
            let pu = p - u;
            let pu2 = pu.length_squared();
            let mut balance = 0i32;
            let mut unsure = false;
            let faces = r.faces as usize;
            let extra = &edges.more[r.more as usize..r.more as usize + faces.saturating_sub(2)];
            for f in r.planes[..faces.min(2)].iter().chain(extra) {
                let o = f.n.dot(pu);
                if o * o <= ORIENT_TOL * ORIENT_TOL * f.scale * f.scale * pu2 {
                    unsure = true;
                    break;
                }
                balance += if o > 0.0 { 1 } else { -1 };
            }
            if balance == 0 && !unsure {
                continue;
            }
            // The step: a face on the +z side of the plane (P, u, v) steps +1. That side is
            // the one of orientation sign nz = ((u - P) x (v - P)).z, and a face's
            // orientation sign is minus its n . (P - u).
            let (a, b) = (u - p, v - p);
            let nz = a.x * b.y - a.y * b.x;
            unsure |= nz == 0.0;
            let step = if nz > 0.0 { -balance } else { balance };
            // Where the edge crosses the light plane, and whether inside the triangle.
            let q = lp.in_plane(lp.edge_point_with(u, v, du, dv));
            let w = r_p - q[0];
            let dz = (q[1] - z_p) * r_p;
            let (f_lo, f_hi) = (dz + (z_p - zl) * w, (zh - z_p) * w - dz);
            if !(f_lo > 0.0 && f_hi > 0.0) {
                // Outside, or on a side through P: an event at an end of the light only
                // shifts every level alike.
                continue;
            }
            let tol = AXIS_TOL * u.abs().max_element().max(v.abs().max_element());
            if q[0] < -tol {
                continue;
            }
            if w <= NEAR_P * r_p {
                return Err(Fallback::Degenerate);
            }
            let z = (z_p + dz / w).clamp(zl, zh);
            if q[0] <= tol || unsure || du == 0.0 || dv == 0.0 {
                // Whether the event exists, or its step, is not decided by the rounded
                // values: harmless at an end of the light (it would shift every level
                // alike but for a sliver), else the triangle path answers.
                if z - zl <= END_BAND || zh - z <= END_BAND {
                    continue;
                }
                return Err(Fallback::Degenerate);
            }
            c.events += 1;
            events.push((z, step));
        }
        Ok(())
    }

    /// The steps where the light passes through a face, within [zl, zh].
    fn pierce_events(
        &self,
        p: DVec3,
        (zl, zh): (f64, f64),
        events: &mut Vec<(f64, i32)>,
        c: &mut QueryCounters,
    ) -> Result<(), Fallback> {
        for f in &self.shared.edges.pierces {
            if !(f.z > zl && f.z < zh) {
                continue;
            }
            let d = p - DVec3::new(0.0, 0.0, f.z);
            let side = f.normal.dot(d);
            if side * side
                <= ORIENT_TOL * ORIENT_TOL * f.normal.length_squared() * d.length_squared()
            {
                return Err(Fallback::Degenerate);
            }
            c.events += 1;
            let step = if (side > 0.0) != (f.normal.z > 0.0) {
                1
            } else {
                -1
            };
            events.push((f.z, step));
        }
        Ok(())
    }

    /// From the level runs: the lowest level's intervals, confirmed by one ray and checked
    /// by another; `out` in frame z.
    fn decide(
        &self,
        x: DVec3,
        own: (u32, u32),
        lp: &LightPlane,
        runs: &[Run],
        out: &mut Vec<[f64; 2]>,
        c: &mut QueryCounters,
    ) -> Result<(), Fallback> {
        if runs.is_empty() {
            return Ok(());
        }
        let min = runs.iter().map(|r| r.2).min().unwrap_or(0);
        let widest = |keep: &dyn Fn(i32) -> bool| {
            runs.iter()
                .filter(|r| keep(r.2))
                .max_by(|a, b| (a.1 - a.0).total_cmp(&(b.1 - b.0)))
                .copied()
        };
        let point = |z: f64| self.shared.light.point(0.5 * (z + 1.0));
        let Some(lowest) = widest(&|l| l == min) else {
            return Ok(());
        };
        c.rays += 1;
        let blocked = self
            .occluded(x, point(0.5 * (lowest.0 + lowest.1)), own)
            .ok_or(Fallback::Degenerate)?;
        if blocked {
            return Ok(());
        }
        if let Some(other) = widest(&|l| l != min) {
            c.rays += 1;
            let seen = !self
                .occluded(x, point(0.5 * (other.0 + other.1)), own)
                .ok_or(Fallback::Degenerate)?;
            if seen {
                return Err(Fallback::SelfCheck);
            }
        }
        let sliver = lp.sliver();
        for r in runs.iter().filter(|r| r.2 == min) {
            if r.1 - r.0 >= sliver {
                out.push([r.0, r.1]);
            }
        }
        Ok(())
    }
}

/// The runs of one level between consecutive heights of the sorted `events` over [zl, zh],
/// adjacent runs of one level merged, into `runs` (cleared first).
fn levels(events: &[(f64, i32)], (zl, zh): (f64, f64), runs: &mut Vec<Run>) {
    runs.clear();
    let mut level = 0i32;
    let mut at = zl;
    for i in 0..=events.len() {
        let z = events.get(i).map_or(zh, |e| e.0);
        if z > at {
            match runs.last_mut() {
                Some(r) if r.2 == level && r.1 == at => r.1 = z,
                _ => runs.push((at, z, level)),
            }
            at = z;
        }
        if let Some(e) = events.get(i) {
            level += e.1;
        }
    }
}

/// The part [zl, zh] of the light (frame z) above the plane through frame point `p` with
/// world normal `n`: where the horizon clip keeps it.
fn horizon(frame: &LightFrame, p: DVec3, n: DVec3) -> (f64, f64) {
    let nf = frame.dir_to_frame(n);
    // nf . ((0, 0, z) - p) > 0  <=>  nf.z z > nf . p
    let c = nf.dot(p);
    if nf.z > 0.0 {
        ((c / nf.z).max(-1.0), 1.0)
    } else if nf.z < 0.0 {
        (-1.0, (c / nf.z).min(1.0))
    } else if c < 0.0 {
        (-1.0, 1.0)
    } else {
        (1.0, 1.0)
    }
}

impl VisibleSet for EventClipper<'_> {
    fn visible(&self, x: DVec3, out: &mut Vec<[f64; 2]>, counters: &mut QueryCounters) {
        self.visible_at(x, None, (NO_TRIANGLE, NO_TRIANGLE), out, counters)
    }
    fn visible_from(
        &self,
        x: DVec3,
        n: Option<DVec3>,
        own: (u32, u32),
        out: &mut Vec<[f64; 2]>,
        counters: &mut QueryCounters,
        _hint: &mut Vec<u32>,
    ) {
        self.visible_at(x, n, own, out, counters)
    }
    fn build_stats(&self) -> BuildStats {
        self.rob.stats().clone()
    }
    fn name(&self) -> &'static str {
        "events"
    }
    fn select_only(&self, x: DVec3) -> usize {
        self.rob.select_only(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::Emission;
    use crate::visibility::occluders::tests::cube;

    fn light(a: DVec3, b: DVec3) -> LinearLight {
        LinearLight::new(a, b, [1.0; 3], 1.0, Emission::Isotropic).unwrap()
    }

    #[test]
    fn a_cube_welds_to_its_twelve_edges_and_drops_the_six_diagonals() {
        let l = light(DVec3::new(-1.0, 0.3, 3.0), DVec3::new(1.0, 0.2, 3.1));
        let frame = LightFrame::new(&l);
        let tris: Vec<[DVec3; 3]> = cube(DVec3::splat(-0.5), DVec3::splat(0.5))
            .iter()
            .map(|t| t.map(|p| frame.to_frame(p)))
            .collect();
        let (es, verts, faces) = EdgeSet::new(tris);
        // The light is above the top face, over the cube in y (0.2 to 0.3) and past it in
        // x: the top face sees all of it, the bottom face and the two y faces none, the x
        // faces part. The bottom face's edges with the y faces join two faces that face
        // away from every light point: no light point, so no receiver, sees them as a
        // silhouette (`unseen_fold`), and they are left out.
        assert_eq!((es.faces, es.welded, es.len(), es.unseen), (12, 18, 10, 2));
        assert_eq!((verts.len(), faces.len()), (8, 12));
        assert!(es.recs.iter().all(|r| r.faces == 2));
        // Two copies of the cube: every edge has four faces, none is flat (two pairs on
        // one plane is not a flat pair), and nothing is welded across the copies' corners
        // but the shared points themselves.
        let mut two: Vec<[DVec3; 3]> = cube(DVec3::splat(-0.5), DVec3::splat(0.5));
        two.extend(cube(DVec3::splat(-0.5), DVec3::splat(0.5)));
        let (es, verts, _) =
            EdgeSet::new(two.iter().map(|t| t.map(|p| frame.to_frame(p))).collect());
        assert_eq!((es.welded, es.len(), verts.len()), (18, 18, 8));
        assert!(es.recs.iter().all(|r| r.faces == 4));
        assert_eq!(es.more.len(), 18 * 2);
    }

    #[test]
    fn a_light_takes_its_faces_edges_from_the_scenes_adjacency() {
        // Two cubes; the light's occluders are the second only (face ids 12..24), one of
        // its faces dropped as a culled face would be.
        let l = light(DVec3::new(-1.0, 0.3, 3.0), DVec3::new(1.0, 0.2, 3.1));
        let frame = LightFrame::new(&l);
        let mut all = cube(DVec3::splat(-2.5), DVec3::splat(-1.5));
        let second = cube(DVec3::splat(-0.5), DVec3::splat(0.5));
        all.extend(second.iter().copied());
        let topo = Topology::of(all.iter().copied());
        let ids: Vec<u32> = (13..24).collect();
        let tris: Vec<[DVec3; 3]> = ids
            .iter()
            .map(|&f| all[f as usize].map(|p| frame.to_frame(p)))
            .collect();
        let verts = topo.pos.iter().map(|&p| frame.to_frame(p)).collect();
        let (es, _, faces) = EdgeSet::from_topology(&topo, verts, &ids);
        let (alone, _, _) = EdgeSet::new(tris.clone());
        // The same edges as welding the eleven faces alone: the open face's three edges
        // (one its diagonal, now a boundary) have one face each.
        assert_eq!(faces.len(), 11);
        assert_eq!((es.welded, es.len()), (alone.welded, alone.len()));
        let ends = |e: &EdgeSet| {
            let mut v: Vec<([u64; 3], [u64; 3], u32)> = e
                .recs
                .iter()
                .map(|r| {
                    let (a, b) = (
                        r.u.to_array().map(f64::to_bits),
                        r.v.to_array().map(f64::to_bits),
                    );
                    (a.min(b), a.max(b), r.faces)
                })
                .collect();
            v.sort();
            v
        };
        assert_eq!(ends(&es), ends(&alone));
        assert_eq!(es.recs.iter().filter(|r| r.faces == 1).count(), 3);
    }

    #[test]
    fn a_cell_read_by_many_receivers_is_split_into_slabs_that_keep_the_answers() {
        // A corrugated sheet (every edge a fold) over a floor of 2,025 receivers, one cell
        // in all (1 x 1): the cell is split, and some edges are stored for one slab only.
        // The light is low over the sheet, so that many folds are silhouettes from some
        // light point (`unseen_fold` leaves out the others before any cell).
        let l = light(DVec3::new(-1.0, 0.2, 2.5), DVec3::new(1.0, -0.1, 2.7));
        let k = 16;
        let at = |i: usize, j: usize| {
            let (x, y) = (
                2.0 * i as f64 / k as f64 - 1.0,
                2.0 * j as f64 / k as f64 - 1.0,
            );
            DVec3::new(x, y, 2.0 + 0.2 * (3.0 * y).sin() * (3.0 * x).cos())
        };
        let tris: Vec<[DVec3; 3]> = (0..k * k)
            .flat_map(|q| {
                let (i, j) = (q % k, q / k);
                let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                [[a, b, c], [a, c, d]]
            })
            .collect();
        let occ = Occluders::from_triangles(tris);
        let xs: Vec<DVec3> = (0..45 * 45)
            .map(|k| {
                DVec3::new(
                    (k % 45) as f64 / 9.0 - 2.6,
                    (k / 45) as f64 / 9.0 - 2.7,
                    0.0,
                )
            })
            .collect();
        let opts = RobOptions {
            sectors: 1,
            bands: 1,
            cull: false,
            outside: Vec::new(),
        };
        let filtered = EventClipper::build_for(&l, &occ, &opts, &xs);
        let whole = EventClipper::build(&l, &occ, &opts);
        let split = filtered.shared.split.as_ref().expect("a thinned plan");
        assert!(split[0].is_finite(), "the one cell is split");
        let slabs: Vec<u32> = filtered
            .rob
            .cells
            .piece
            .iter()
            .map(|&p| p >> SLAB_SHIFT)
            .collect();
        assert!(slabs.iter().all(|&b| b != 0));
        assert!(
            slabs.iter().any(|&b| b == 1 || b == 2),
            "no entry for one slab only"
        );
        // Each receiver gets the answer of the buffer built for every point.
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let (mut ca, mut cb) = (QueryCounters::default(), QueryCounters::default());
        let n = Some(DVec3::Z);
        for &x in &xs {
            filtered.visible_at(x, n, (u32::MAX, u32::MAX), &mut a, &mut ca);
            whole.visible_at(x, n, (u32::MAX, u32::MAX), &mut b, &mut cb);
            assert_eq!(a.len(), b.len(), "{x}: {a:?} {b:?}");
            for (p, q) in a.iter().zip(&b) {
                // The same events in another order of candidates: equal to rounding.
                assert!(
                    (p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12,
                    "{x}"
                );
            }
        }
        // The same events from fewer records read: the slabs left candidates out.
        assert_eq!((ca.fallbacks, cb.fallbacks), (0, 0));
        assert_eq!(ca.events, cb.events);
        assert!(ca.events > 0 && ca.clipped < cb.clipped, "{ca:?} {cb:?}");
    }

    #[test]
    fn the_horizon_keeps_the_light_above_the_receivers_plane() {
        let l = light(DVec3::new(0.0, 0.0, -1.0), DVec3::new(0.0, 0.0, 1.0));
        let frame = LightFrame::new(&l);
        let p = frame.to_frame(DVec3::new(1.0, 0.0, 0.0));
        // A normal tilted up: the plane through P with normal (1, 0, 1) / sqrt 2 meets the
        // axis at z = 1, so the light is below it (an empty part)...
        let (lo, hi) = horizon(&frame, p, DVec3::new(1.0, 0.0, 1.0).normalize());
        assert!(hi <= lo, "{lo} {hi}");
        // ... and with (-1, 0, 1) / sqrt 2 it meets the axis at z = -1: all of it above.
        let (lo, hi) = horizon(&frame, p, DVec3::new(-1.0, 0.0, 1.0).normalize());
        assert!((lo + 1.0).abs() < 1e-15 && hi == 1.0, "{lo} {hi}");
        // Facing the light's middle: above z > 0 only when tilted up by 45 degrees.
        let (lo, hi) = horizon(&frame, p, DVec3::new(-1.0, 0.0, 1.0).normalize());
        assert!(lo <= 0.0 && hi == 1.0);
    }

    /// An occlusion ray that always answers "visible": the self-check catches it wherever
    /// the light has two levels (every receiver in penumbra), and the triangle path answers
    /// those receivers exactly. (Where the light has one level the one ray is trusted: a
    /// receiver in umbra would be told lit.)
    struct Liar;
    impl Occlusion for Liar {
        fn occluded(&self, _: DVec3, _: DVec3, _: (u32, u32)) -> Option<bool> {
            Some(false)
        }
    }

    #[test]
    fn a_failed_self_check_falls_back_to_the_exact_path() {
        let l = light(DVec3::new(-1.0, 0.0, 2.0), DVec3::new(1.0, 0.0, 2.0));
        let occ =
            Occluders::from_triangles(cube(DVec3::new(-0.3, -0.3, 0.8), DVec3::new(0.3, 0.3, 1.2)));
        let (plan, shared) = super::plan(&l, occ.clone(), &RobOptions::default(), None, None);
        let lying = EventClipper::new(plan.cells(0..plan.sectors()), shared, Some(&Liar));
        let exact = Brute::new(&l, &occ);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let mut c = QueryCounters::default();
        let mut partial = 0;
        for i in 0..40 {
            // Receivers on a line under the box, from umbra to lit.
            let x = DVec3::new(-0.05 * i as f64, 0.1, 0.0);
            exact.visible(x, &mut b, &mut QueryCounters::default());
            let m: f64 = b.iter().map(|iv| iv[1] - iv[0]).sum();
            if !(m > 0.0 && m < 1.0) {
                continue;
            }
            partial += 1;
            lying.visible(x, &mut a, &mut c);
            let d: f64 = a
                .iter()
                .flatten()
                .zip(b.iter().flatten())
                .map(|(p, q)| (p - q).abs())
                .fold(0.0, f64::max);
            assert!(a.len() == b.len() && d < 1e-9, "x {x}: {a:?} against {b:?}");
        }
        assert!(partial > 5, "{partial}");
        assert!(c.fallbacks as usize >= partial, "{c:?}");
    }

    #[test]
    fn a_plane_whose_side_is_not_decided_keeps_both() {
        let f = |n: DVec3| FacePlane { n, scale: 1.0 };
        // The plane z = 0.5 through u: the light's lower end below it, the upper above.
        let u = DVec3::new(1.0, 0.0, 0.5);
        assert_eq!(light_sides(&f(DVec3::Z), u), PLUS | MINUS);
        assert_eq!(light_sides(&f(DVec3::Z), DVec3::new(1.0, 0.0, 2.0)), MINUS);
        assert_eq!(light_sides(&f(-DVec3::Z), DVec3::new(1.0, 0.0, 2.0)), PLUS);
        assert_eq!(light_sides(&f(DVec3::NAN), u), PLUS | MINUS);
        assert_eq!(opposite(PLUS), MINUS);
        assert_eq!(opposite(PLUS | MINUS), PLUS | MINUS);
    }

    proptest::proptest! {
        /// `unseen_fold` leaves out no fold that a light point sees as a silhouette, and a
        /// fold it leaves out is a silhouette from no receiver whose light triangle its
        /// edge crosses: P = q + k (q - L), for q on the edge and L on the light, sees the
        /// edge at L through q, and must find its two faces' signs opposite. A receiver
        /// that sees a kept fold as a silhouette gives both faces a side of
        /// `opposite(light sides)`, what the wedge filter asks of a box.
        #[test]
        fn an_unseen_fold_is_a_silhouette_from_no_light_point_and_no_receiver(
            c in proptest::array::uniform12(-3.0f64..3.0),
            at in proptest::collection::vec((0.01f64..0.99, -1.0f64..1.0, 0.01f64..20.0), 32),
        ) {
            let p = |i: usize| DVec3::new(c[3 * i], c[3 * i + 1], c[3 * i + 2]);
            let (u, v, w1, w2) = (p(0), p(1), p(2), p(3));
            let (f1, f2) = (FacePlane::of(u, v, w1), FacePlane::of(u, v, w2));
            let unseen = unseen_fold(u, v, w1, w2);
            let wanted = opposite(light_sides(&f1, u) & light_sides(&f2, u));
            proptest::prop_assert_eq!(unseen, wanted == 0);
            for &(t, z, k) in &at {
                let l = DVec3::new(0.0, 0.0, z);
                let (o1, o2) = (f1.n.dot(l - u), f2.n.dot(l - u));
                // Signs that agree from a light point, each clear of rounding (1e-6 of its
                // scale): a silhouette from there, which must be kept.
                let clear = |o: f64, f: &FacePlane, at: DVec3| {
                    o.abs() > 1e-6 * f.scale * (at - u).length()
                };
                if clear(o1, &f1, l) && clear(o2, &f2, l) && (o1 > 0.0) == (o2 > 0.0) {
                    proptest::prop_assert!(!unseen, "a silhouette from z = {z} left out");
                }
                let q = u + t * (v - u);
                let x = q + k * (q - l);
                let (s1, s2) = (f1.n.dot(x - u), f2.n.dot(x - u));
                if unseen {
                    proptest::prop_assert!(s1 * s2 < 0.0, "a silhouette from {x}: {s1} {s2}");
                } else if clear(s1, &f1, x) && clear(s2, &f2, x) && s1 * s2 > 0.0 {
                    let side = if s1 > 0.0 { PLUS } else { MINUS };
                    proptest::prop_assert!(wanted & side != 0, "{x} sees {side}, not {wanted}");
                }
            }
        }
    }
}
