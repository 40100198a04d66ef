//! Building the ray-oriented buffer: the cylindrical scan-conversion of the paper's section 3.3.4
//! (Fig. 3.9).
//!
//! Per triangle: back-face culling where it is valid (`Occluders::in_frame`), the mapping
//! into the light's frame, the cut into trapezia at the vertex angles and at theta = 0
//! (`pieces::decompose`, section 3.3.3), then per piece its spans (the piece restricted to
//! each sector it meets) with their bounds r_min, theta_min, theta_max, phi_max and psi_max
//! (`pieces::span_bounds_dir`, rounded outward to f32), stored in every band they may reach
//! (`cells::bands_of_span`). After all triangles, each cell's spans are sorted by r_min.
//!
//! The build runs in two phases: `SpanPlan::new` makes every span and counts each cell's
//! entries, and `SpanPlan::cells` lays out the cells of any contiguous range of sectors
//! (all of them for `Rob::build`), so that a light's buffer can be built and queried a
//! range at a time in bounded memory. With receivers given, a build keeps only the entries
//! one of them can read. Parallel over fixed chunks, so the output does not depend on the
//! thread count.

use std::f64::consts::TAU;
use std::ops::Range;
use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;
use rayon::prelude::*;

use super::cells::{
    bands_of_span, cell_index, CellArrays, Entry, PieceStore, Rob, Span, SpanPlan, ENTRY_BYTES,
};
use super::pieces::{decompose, decompose_segment, span_bounds_dir, Piece};
use crate::light::LinearLight;
use crate::visibility::axis::AxisContact;
use crate::visibility::frame::{hav_phi, sector_of, theta_of, LightFrame};
use crate::visibility::{BuildStats, Laps, Occluders};

/// Buffer resolution and options.
#[derive(Clone, Debug, PartialEq)]
pub struct RobOptions {
    /// Number of sectors n (theta), >= 1.
    pub sectors: u32,
    /// Number of bands m (phi/psi), >= 1.
    pub bands: u32,
    /// Back-face culling of closed meshes, applied only where `Occluders::cullable` says
    /// it is valid.
    pub cull: bool,
    /// Points that must lie outside a closed mesh for it to be culled (the eye).
    pub outside: Vec<DVec3>,
}

impl Default for RobOptions {
    fn default() -> Self {
        RobOptions {
            sectors: crate::limits::DEFAULT_SECTORS,
            bands: crate::limits::DEFAULT_BANDS,
            cull: false,
            outside: vec![],
        }
    }
}

/// `Rob::build_for` filters the buffer to its receivers only when there are at most this
/// many receivers per occluding triangle (see the measurements there).
pub const FILTER_RECEIVERS_PER_TRIANGLE: usize = 4;

/// Angular widening of a sector's theta range when a span is clipped to it, so that a
/// query whose theta rounds across the sector boundary still finds its spans valid.
const SECTOR_PAD: f64 = 1e-12;

/// Rounds down to f32, then one more ulp: the f64 value itself carries a few ulps of
/// rounding, which the extra f32 ulp (2^-24 relative) more than covers.
#[inline]
fn f32_down(x: f64) -> f32 {
    let f = x as f32;
    let f = if f as f64 > x { f.next_down() } else { f };
    f.next_down()
}

/// Rounds up to f32, then one more ulp (see f32_down).
#[inline]
fn f32_up(x: f64) -> f32 {
    let f = x as f32;
    let f = if (f as f64) < x { f.next_up() } else { f };
    f.next_up()
}

impl Rob {
    /// Builds the buffer of `light` over `occ`, every cell.
    pub fn build(light: &LinearLight, occ: &Occluders, opts: &RobOptions) -> Rob {
        Self::build_inner(light, occ, opts, None)
    }

    /// Builds the buffer of `light` over `occ` for queries at the world points `receivers`
    /// only (or anywhere, with None): with the receivers, the buffer is filtered to them
    /// (`build_filtered`) when the occluders are many next to the receivers, where the
    /// filter pays for itself (`FILTER_RECEIVERS_PER_TRIANGLE`), and built whole otherwise.
    pub fn build_for(
        light: &LinearLight,
        occ: &Occluders,
        opts: &RobOptions,
        receivers: Option<&[DVec3]>,
    ) -> Rob {
        // The filter costs a frame transform and an atan2 per receiver and saves the entries
        // no receiver reads: it pays up to ~15,000 triangles against ~200,000 receivers and
        // loses at 10^6 (`penumbra scaling` and the shipped scenes: docs/performance-log.md,
        // "The receiver filter").
        let filter = receivers.filter(|rs| Self::filters(occ, rs.len()));
        Self::build_inner(light, occ, opts, filter)
    }

    /// Whether `build_for` filters a buffer over `occ` to `receivers` points (see there);
    /// a caller that must gather the points can skip that work otherwise.
    pub fn filters(occ: &Occluders, receivers: usize) -> bool {
        occ.len().saturating_mul(FILTER_RECEIVERS_PER_TRIANGLE) >= receivers
    }

    /// Builds the buffer of `light` over `occ` with only the cells that one of the world
    /// points `receivers` reads filled, and with only the entries one of them can read (a
    /// query elsewhere could miss occluders, so such a buffer must only be queried at
    /// those points).
    pub fn build_filtered(
        light: &LinearLight,
        occ: &Occluders,
        opts: &RobOptions,
        receivers: &[DVec3],
    ) -> Rob {
        Self::build_inner(light, occ, opts, Some(receivers))
    }

    fn build_inner(
        light: &LinearLight,
        occ: &Occluders,
        opts: &RobOptions,
        filter: Option<&[DVec3]>,
    ) -> Rob {
        let start = Instant::now();
        let plan = SpanPlan::new(light, occ, opts, filter);
        let mut rob = plan.cells(0..plan.n);
        rob.stats.build_s = start.elapsed().as_secs_f64();
        rob
    }
}

impl SpanPlan {
    /// The spans of `light`'s buffer over `occ` (see `Rob::build_for` for `filter`: with
    /// it, only the spans and entries some of those points can read are kept).
    pub fn new(
        light: &LinearLight,
        occ: &Occluders,
        opts: &RobOptions,
        filter: Option<&[DVec3]>,
    ) -> SpanPlan {
        Self::with_occluders(light, std::borrow::Cow::Borrowed(occ), opts, filter)
    }

    /// `new` over occluders it may free once they are mapped into the light's frame, before
    /// the scan (a build's peak memory then holds the triangles once).
    pub fn new_owned(
        light: &LinearLight,
        occ: Occluders,
        opts: &RobOptions,
        filter: Option<&[DVec3]>,
    ) -> SpanPlan {
        Self::with_occluders(light, std::borrow::Cow::Owned(occ), opts, filter)
    }

    /// The build's phases: the occluders into the light's frame (culled where valid), the
    /// receiver filter, the parallel scan-conversion, the spans gathered and sorted, and
    /// each cell's entry count.
    fn with_occluders(
        light: &LinearLight,
        occ: std::borrow::Cow<'_, Occluders>,
        opts: &RobOptions,
        filter: Option<&[DVec3]>,
    ) -> SpanPlan {
        let start = Instant::now();
        let mut laps = Laps::start();
        let frame = LightFrame::new(light);
        let cull = opts.cull.then(|| occ.cullable(light, &opts.outside));
        let (tris, _, culled) = occ.in_frame(&frame, light, cull.as_deref());
        let triangles = occ.len();
        drop(cull);
        drop(occ);
        laps.lap("cull and frame");
        let r_max =
            filter.map(|rs| receiver_reach(&frame, rs, opts.sectors.max(1), opts.bands.max(1)));
        laps.lap("receiver reach");
        let mut plan = Self::from_items(frame, opts, &tris, decompose, r_max, None, false);
        laps.lap("scan");
        plan.stats.triangles = triangles;
        plan.stats.culled = culled;
        plan.stats.build_s = start.elapsed().as_secs_f64();
        plan.stats.phases = laps.phases();
        plan
    }

    /// The plan over segments already in `frame` (the mesh edges of `rob::events`, each
    /// item's ends given by `ends`, so the segments are not copied): each segment cut as a
    /// piece whose two bounding edges are the segment itself (`pieces::decompose_segment`),
    /// its spans and cells made as a triangle's are, so that a receiver's walk yields the
    /// segments that can cross its light triangle. The entries name the segment itself
    /// (its index in `items`), not its piece, and the pieces are not kept: the query reads
    /// one record a candidate. `r_max`: the receiver filter, per cell of `opts`' n x m the
    /// largest r of the receivers reading it (as `receiver_cell` computes it), or None for
    /// a plan that serves any point; `thin`: the thinning filter (`from_items`).
    pub(crate) fn of_segments<T: Sync>(
        frame: LightFrame,
        items: &[T],
        ends: fn(&T) -> [DVec3; 2],
        opts: &RobOptions,
        r_max: Option<Vec<f64>>,
        thin: Option<&Thin>,
    ) -> SpanPlan {
        let start = Instant::now();
        let mut plan = Self::from_items(
            frame,
            opts,
            items,
            |t, id, out| decompose_segment(&ends(t), id, out),
            r_max,
            thin,
            true,
        );
        plan.stats.build_s = start.elapsed().as_secs_f64();
        plan
    }

    /// The scan of `items` (frame triangles or segments) cut into pieces by `cut`: the
    /// receiver filter `r_max` (`receiver_reach`), the thinning filter `thin` (applied
    /// where the plan has at most 32 bands, a span's cells and slabs being kept in one
    /// u64, and at most 2^30 items), the
    /// parallel scan-conversion, the spans gathered and sorted, and each cell's entry
    /// count. The statistics' triangle counts are the caller's to fill.
    fn from_items<T: Sync>(
        frame: LightFrame,
        opts: &RobOptions,
        items: &[T],
        cut: impl Fn(&T, u32, &mut Vec<Piece>) -> AxisContact + Sync,
        r_max: Option<Vec<f64>>,
        thin: Option<&Thin>,
        name_items: bool,
    ) -> SpanPlan {
        let (n, m) = (opts.sectors.max(1), opts.bands.max(1));
        let thin =
            thin.filter(|_| m as usize * SLABS <= 64 && items.len() <= ITEM_MASK as usize + 1);
        let scan = Scan {
            thin,
            name_items,
            n,
            m,
            sector_needed: r_max.as_ref().map(|rm| {
                rm.chunks(m as usize)
                    .map(|c| c.iter().any(|&r| r > 0.0))
                    .collect()
            }),
            r_max: r_max.as_deref(),
            sector_limits: sector_limits(n),
        };
        // In parallel over fixed chunks of triangles so that piece numbering (and so the
        // output) does not depend on the thread count.
        let parts: Vec<Part> = items
            .par_chunks(CHUNK)
            .enumerate()
            .map(|(ci, chunk)| scan.chunk(ci, chunk, &cut))
            .collect();
        let g = gather(parts, name_items);
        let (spans, sector_start) = sort_spans(g.spans, n);
        let counts = scan.count_entries(&spans, &sector_start);
        drop(scan);
        let entries: u64 = counts.iter().map(|&c| c as u64).sum();
        let cells_filled = counts.iter().filter(|&&c| c > 0).count();
        let stats = BuildStats {
            triangles: items.len(),
            culled: 0,
            edge_on: g.edge_on,
            pieces: g.decomposed,
            spans: spans.len(),
            entries: entries as usize,
            thinned: g.thinned,
            unseen: 0,
            cells_filled,
            bytes: 0,
            groups: 0,
            build_s: 0.0,
            phases: Vec::new(),
            shared_with: None,
        };
        let mut plan = SpanPlan {
            frame,
            n,
            m,
            spans,
            sector_start,
            counts,
            r_max,
            pieces: Arc::new(g.pieces),
            axis_hits: Arc::new(g.axis_hits),
            thinned: thin.is_some(),
            stats,
        };
        plan.stats.bytes = plan.bytes() + entries as usize * ENTRY_BYTES;
        plan
    }

    /// Contiguous sector ranges covering 0..n in order, each holding at most `max_entries`
    /// entries (a single sector holding more gets a range of its own).
    pub fn ranges(&self, max_entries: usize) -> Vec<Range<u32>> {
        let m = self.m as usize;
        let mut out = Vec::new();
        let (mut lo, mut acc) = (0u32, 0usize);
        for i in 0..self.n {
            let e: usize = self.counts[i as usize * m..(i as usize + 1) * m]
                .iter()
                .map(|&c| c as usize)
                .sum();
            if i > lo && acc + e > max_entries {
                out.push(lo..i);
                (lo, acc) = (i, 0);
            }
            acc += e;
        }
        out.push(lo..self.n);
        out
    }

    /// The buffer's cells for the sectors `sectors` (a sub-range of 0..n): exactly the
    /// entries, in the same order, that the whole buffer holds in those cells.
    pub fn cells(&self, sectors: Range<u32>) -> Rob {
        let start = Instant::now();
        let (n, m) = (self.n, self.m);
        let sectors = sectors.start.min(n)..sectors.end.min(n).max(sectors.start.min(n));
        let (s0, s1) = (sectors.start as usize, sectors.end as usize);
        let mu = m as usize;
        let counts = &self.counts[s0 * mu..s1 * mu];
        let mut cell_start = Vec::with_capacity(counts.len() + 1);
        let mut acc = 0u64;
        cell_start.push(0u32);
        for &c in counts {
            acc += c as u64;
            // The u32 offsets address up to 2^32 entries (96 GiB of them): far beyond the
            // machine; saturate rather than wrap if it were ever exceeded.
            cell_start.push(acc.min(u32::MAX as u64) as u32);
        }
        let total = acc.min(u32::MAX as u64) as usize;
        let cells_filled = counts.iter().filter(|&&c| c > 0).count();
        // Scatter, sector by sector in parallel, straight into the cell arrays: each sector
        // owns one contiguous range of every array.
        let mut cells = CellArrays {
            r_min: vec![0.0; total],
            th_min: vec![0.0; total],
            th_max: vec![0.0; total],
            hav_phi_max: vec![0.0; total],
            hav_psi_max: vec![0.0; total],
            piece: vec![0; total],
        };
        let lens: Vec<usize> = (0..s1 - s0)
            .map(|i| (cell_start[(i + 1) * mu] - cell_start[i * mu]) as usize)
            .collect();
        fn split<'a, T>(mut v: &'a mut [T], lens: &[usize]) -> Vec<&'a mut [T]> {
            let mut out = Vec::with_capacity(lens.len());
            for &len in lens {
                let (head, tail) = v.split_at_mut(len.min(v.len()));
                out.push(head);
                v = tail;
            }
            out
        }
        let c = &mut cells;
        let (r, t0, t1, ph, ps, pc) = (
            split(&mut c.r_min, &lens),
            split(&mut c.th_min, &lens),
            split(&mut c.th_max, &lens),
            split(&mut c.hav_phi_max, &lens),
            split(&mut c.hav_psi_max, &lens),
            split(&mut c.piece, &lens),
        );
        let mut arrays: Vec<_> = r
            .into_iter()
            .zip(t0)
            .zip(t1)
            .zip(ph)
            .zip(ps)
            .zip(pc)
            .map(|(((((r, t0), t1), ph), ps), pc)| (r, t0, t1, ph, ps, pc))
            .collect();
        arrays
            .par_iter_mut()
            .enumerate()
            .for_each(|(k, (r, t0, t1, ph, ps, pc))| {
                let i = s0 + k;
                let base = cell_start[k * mu] as usize;
                let mut fill: Vec<usize> = (0..mu)
                    .map(|j| cell_start[k * mu + j] as usize - base)
                    .collect();
                for k in self.sector_start[i]..self.sector_start[i + 1] {
                    let s = &self.spans[k];
                    for j in s.bands[0]..=s.bands[1] {
                        if self.stores(k, i, j) {
                            let at = &mut fill[j as usize];
                            if *at < r.len() {
                                let e = &s.entry;
                                r[*at] = e.r_min;
                                t0[*at] = e.th_min;
                                t1[*at] = e.th_max;
                                ph[*at] = e.hav_phi_max;
                                ps[*at] = e.hav_psi_max;
                                pc[*at] = if self.thinned {
                                    e.piece | (s.slabs(j) as u32) << SLAB_SHIFT
                                } else {
                                    e.piece
                                };
                            }
                            *at += 1;
                        }
                    }
                }
            });
        drop(arrays);

        let mut rob = Rob {
            frame: self.frame,
            n,
            m,
            sectors,
            cell_start,
            cells,
            pieces: self.pieces.clone(),
            axis_hits: self.axis_hits.clone(),
            stats: BuildStats::default(),
        };
        rob.stats = BuildStats {
            entries: total,
            cells_filled,
            bytes: self.bytes() + rob.cells.len() * ENTRY_BYTES + rob.cell_start.len() * 4,
            groups: 1,
            build_s: self.stats.build_s + start.elapsed().as_secs_f64(),
            ..self.stats.clone()
        };
        rob
    }
}

/// Triangles per chunk of the parallel scan: small enough that a scene of a few thousand
/// triangles still splits across the cores.
const CHUNK: usize = 512;

/// The receiver filter: per cell, the largest r of the receivers `rs` that read it (0: none
/// reads it). A query walks only entries with r_min < r_P, so an entry with r_min >= that
/// largest r is never read by any of these receivers and is not stored. The r here is
/// computed exactly as the query computes it (same frame, same hypot), so the comparison is
/// exact, not a tolerance.
fn receiver_reach(frame: &LightFrame, rs: &[DVec3], n: u32, m: u32) -> Vec<f64> {
    // In parallel over fixed chunks: each chunk's (cell, r) pairs, a run of consecutive
    // receivers in one cell (neighbouring pixels, mostly) kept as one pair with the run's
    // largest r; then the maxima in one pass.
    let runs: Vec<Vec<(u32, f64)>> = rs
        .par_chunks(4096)
        .map(|ch| {
            let mut out: Vec<(u32, f64)> = Vec::new();
            for &x in ch {
                let (cell, r) = receiver_cell(frame.to_frame(x), n, m);
                match out.last_mut() {
                    Some((c, rm)) if *c == cell => *rm = rm.max(r),
                    _ => out.push((cell, r)),
                }
            }
            out
        })
        .collect();
    let mut r_max = vec![0.0f64; (n * m) as usize];
    for (cell, r) in runs.into_iter().flatten() {
        let rm = &mut r_max[cell as usize];
        *rm = rm.max(r);
    }
    r_max
}

/// The cell a query from frame point `p` reads, and its distance r from the axis, computed
/// exactly as the query computes them (same hypot, same theta and haversine).
pub(super) fn receiver_cell(p: DVec3, n: u32, m: u32) -> (u32, f64) {
    let (_, cell, r) = receiver_sector_cell(p, n, m);
    (cell, r)
}

/// `receiver_cell` with the cell's sector (its cell / m, without the division).
pub(super) fn receiver_sector_cell(p: DVec3, n: u32, m: u32) -> (u32, u32, f64) {
    let r = p.x.hypot(p.y);
    // psi is not needed here: the cell only (Cyl would compute it).
    let theta = theta_of(p.x, p.y);
    (
        sector_of(theta, n),
        cell_index(theta, hav_phi(r * r, p.z), n, m),
        r,
    )
}

/// Each sector's theta range, widened by SECTOR_PAD, with the directions of its ends.
fn sector_limits(n: u32) -> Vec<[(f64, [f64; 2]); 2]> {
    (0..n)
        .map(|i| {
            let lo = TAU * i as f64 / n as f64 - SECTOR_PAD;
            let hi = TAU * (i + 1) as f64 / n as f64 + SECTOR_PAD;
            [(lo, [lo.cos(), lo.sin()]), (hi, [hi.cos(), hi.sin()])]
        })
        .collect()
}

/// The spans ordered by (sector, r_min, piece), with where each sector's start (n + 1
/// offsets): bucketed by sector (a counting sort, stable), then each sector's sorted in
/// parallel. That one order sorts every cell (the scatter into cells keeps it). Each piece
/// has at most one span per sector, so the key is unique; in a plan over segments, whose
/// entries name the segment, a segment cut in two pieces (through the axis, or across
/// theta = 0) could repeat a key in a one-sector plan, and such ties keep one order too:
/// each sector is sorted on one thread from the same input, so nothing depends on the
/// thread count.
fn sort_spans(spans: Vec<Span>, n: u32) -> (Vec<Span>, Vec<usize>) {
    let mut start = vec![0usize; n as usize + 1];
    for s in &spans {
        start[s.sector as usize + 1] += 1;
    }
    for i in 0..n as usize {
        start[i + 1] += start[i];
    }
    let Some(&fill) = spans.first() else {
        return (spans, start);
    };
    let mut next = start.clone();
    let mut out = vec![fill; spans.len()];
    for s in &spans {
        let k = &mut next[s.sector as usize];
        out[*k] = *s;
        *k += 1;
    }
    drop(spans);
    let mut sectors: Vec<&mut [Span]> = Vec::with_capacity(n as usize);
    let mut rest = out.as_mut_slice();
    for i in 0..n as usize {
        let (head, tail) = rest.split_at_mut(start[i + 1] - start[i]);
        sectors.push(head);
        rest = tail;
    }
    sectors.par_iter_mut().for_each(|sec| {
        sec.sort_unstable_by(|x, y| {
            x.entry
                .r_min
                .total_cmp(&y.entry.r_min)
                .then(x.entry.piece.cmp(&y.entry.piece))
        })
    });
    (out, start)
}

/// What the scan of one chunk of triangles made.
struct Part {
    pieces: Vec<Piece>,
    /// Pieces made before those no span refers to were dropped.
    decomposed: usize,
    spans: Vec<Span>,
    axis: Vec<f64>,
    edge_on: usize,
    /// Entries the receiver filter admits that the thinning filter left out.
    thinned: usize,
}

/// A thinning filter of the scan: `thin(item, cell)` says which of the cell's `SLABS`
/// slabs of receivers (bit k: slab k) need the item's entry there, 0 where none does
/// (`rob::events`: an edge that is no silhouette from anywhere in a slab's box). A kept
/// entry carries its slabs' bits above `SLAB_SHIFT` of its id, for the query to test.
pub(crate) type Thin<'t> = dyn Fn(u32, usize) -> u8 + Sync + 't;

/// Slabs of a cell's receivers under a thinning filter (split by distance from the axis).
pub(crate) const SLABS: usize = 2;

/// Where a thinned entry's slab bits start in its id (`Thin`): ids stay below 2^30.
pub(crate) const SLAB_SHIFT: u32 = 30;

/// The id part of a thinned entry's `piece`.
pub(crate) const ITEM_MASK: u32 = (1 << SLAB_SHIFT) - 1;

/// The bits of a cell's slabs.
const SLAB_BITS: u8 = (1 << SLABS) - 1;

impl Span {
    /// Where the scan thinned the entries: the slabs (bit k: slab k) of band `band`'s cell
    /// that need the span, 0 where the cell does not store it.
    #[inline]
    pub(super) fn slabs(&self, band: u32) -> u8 {
        (self.mask >> ((band - self.bands[0]) as usize * SLABS)) as u8 & SLAB_BITS
    }
}

/// The scan-conversion's settings, shared by every chunk.
struct Scan<'f> {
    n: u32,
    m: u32,
    /// Per cell, the receiver filter's largest r (None: no filter).
    r_max: Option<&'f [f64]>,
    /// Per sector, whether a receiver reads one of its cells (None: no filter).
    sector_needed: Option<Vec<bool>>,
    /// The thinning filter, where the plan has one.
    thin: Option<&'f Thin<'f>>,
    /// Whether the entries name their item (segments: `of_segments`) rather than their
    /// piece, the pieces then dropped with their chunk.
    name_items: bool,
    sector_limits: Vec<[(f64, [f64; 2]); 2]>,
}

impl Scan<'_> {
    /// Whether an entry with this r_min in this cell can be read by some receiver.
    #[inline]
    fn wanted(&self, cell: usize, r_min: f32) -> bool {
        self.r_max.is_none_or(|rm| (r_min as f64) < rm[cell])
    }

    /// Chunk `ci` of the triangles: its pieces (section 3.3.3), their spans, and only the
    /// pieces some span refers to.
    fn chunk<T>(
        &self,
        ci: usize,
        chunk: &[T],
        cut: &impl Fn(&T, u32, &mut Vec<Piece>) -> AxisContact,
    ) -> Part {
        let mut part = Part {
            pieces: Vec::with_capacity(chunk.len() * 2),
            decomposed: 0,
            spans: Vec::with_capacity(chunk.len() * 4),
            axis: Vec::new(),
            edge_on: 0,
            thinned: 0,
        };
        for (k, t) in chunk.iter().enumerate() {
            match cut(t, (ci * CHUNK + k) as u32, &mut part.pieces) {
                AxisContact::EdgeOn => part.edge_on += 1,
                AxisContact::At(z) => part.axis.push(z),
                AxisContact::None => {}
            }
        }
        for (pi, p) in part.pieces.iter().enumerate() {
            self.spans_of(pi as u32, p, &mut part.spans, &mut part.thinned);
        }
        part.decomposed = part.pieces.len();
        if self.name_items {
            for sp in &mut part.spans {
                sp.entry.piece = part.pieces[sp.entry.piece as usize].tri;
            }
            part.pieces = Vec::new();
            part.spans.shrink_to_fit();
        } else {
            keep_referenced(&mut part);
        }
        part
    }

    /// The spans of piece `p` (id `pi` in its chunk): the piece restricted to each sector it
    /// meets, with its bounds rounded outward (section 3.3.2), kept where a receiver can read
    /// it (and, with a thinning filter, where it passes; the entries it leaves out are
    /// added to `thinned`).
    fn spans_of(&self, pi: u32, p: &Piece, out: &mut Vec<Span>, thinned: &mut usize) {
        let (n, m) = (self.n, self.m);
        let [a, b] = p.theta;
        let (i0, i1) = (sector_of(a, n), sector_of(b, n));
        let dir = |t: f64| [t.cos(), t.sin()];
        let (da, db) = (dir(a), dir(b));
        for i in i0..=i1 {
            if self.sector_needed.as_ref().is_some_and(|s| !s[i as usize]) {
                continue;
            }
            let [(lo_s, dlo_s), (hi_s, dhi_s)] = self.sector_limits[i as usize];
            // max(lo_s, a) and min(hi_s, b), with their directions.
            let (lo, dlo) = if lo_s >= a { (lo_s, dlo_s) } else { (a, da) };
            let (hi, dhi) = if hi_s <= b { (hi_s, dhi_s) } else { (b, db) };
            if hi < lo {
                continue;
            }
            let (r_min, hav_phi_max, hav_psi_max) = span_bounds_dir(p, dlo, dhi);
            let hav_phi_up = f32_up(hav_phi_max);
            let hav_psi_up = f32_up(hav_psi_max);
            let (b0, b1) = bands_of_span(hav_phi_up as f64, hav_psi_up as f64, m);
            let r_min = f32_down(r_min).max(0.0);
            let base = (i * m) as usize;
            let mask = match self.thin {
                // The thinning filter's cost is in reading the item's record: here, in item
                // order, it is read while it is in cache.
                Some(thin) => {
                    let mut mask = 0u64;
                    for j in b0..=b1 {
                        let cell = base + j as usize;
                        if self.wanted(cell, r_min) {
                            match thin(p.tri, cell) & SLAB_BITS {
                                0 => *thinned += 1,
                                bits => mask |= (bits as u64) << ((j - b0) as usize * SLABS),
                            }
                        }
                    }
                    mask
                }
                None => (b0..=b1).any(|j| self.wanted(base + j as usize, r_min)) as u64,
            };
            if mask == 0 {
                continue;
            }
            out.push(Span {
                sector: i,
                bands: [b0, b1],
                mask,
                entry: Entry {
                    r_min,
                    th_min: f32_down(lo),
                    th_max: f32_up(hi),
                    hav_phi_max: hav_phi_up,
                    hav_psi_max: hav_psi_up,
                    piece: pi,
                },
            });
        }
    }

    /// Entries of each cell (sector * m + band), after the receiver filter, sector by sector
    /// in parallel (a sector owns m consecutive cells).
    fn count_entries(&self, spans: &[Span], sector_start: &[usize]) -> Vec<u32> {
        let m = self.m as usize;
        let mut counts = vec![0u32; self.n as usize * m];
        counts.par_chunks_mut(m).enumerate().for_each(|(i, cnt)| {
            for s in &spans[sector_start[i]..sector_start[i + 1]] {
                for j in s.bands[0]..=s.bands[1] {
                    let kept = match self.thin {
                        Some(_) => s.slabs(j) != 0,
                        None => self.wanted(i * m + j as usize, s.entry.r_min),
                    };
                    if kept {
                        cnt[j as usize] += 1;
                    }
                }
            }
        });
        counts
    }
}

/// Keeps only the pieces some span of the part refers to (with a receiver filter most are
/// not: a piece no receiver can read), renumbered in their scan order so that ids still
/// sort as before and the cells' order is unchanged.
fn keep_referenced(part: &mut Part) {
    let mut new_id = vec![u32::MAX; part.pieces.len()];
    for sp in &part.spans {
        new_id[sp.entry.piece as usize] = 0;
    }
    let mut kept = 0u32;
    for id in new_id.iter_mut() {
        if *id == 0 {
            *id = kept;
            kept += 1;
        }
    }
    let mut k = 0;
    part.pieces.retain(|_| {
        k += 1;
        new_id[k - 1] != u32::MAX
    });
    for sp in &mut part.spans {
        sp.entry.piece = new_id[sp.entry.piece as usize];
    }
    // Exact sizes: every part is alive while they are gathered.
    part.pieces.shrink_to_fit();
    part.spans.shrink_to_fit();
}

/// The parts' pieces, kept in their chunks' vectors (see PieceStore), and their spans
/// gathered with their pieces' ids.
struct Gathered {
    pieces: PieceStore,
    spans: Vec<Span>,
    axis_hits: Vec<f64>,
    edge_on: usize,
    decomposed: usize,
    thinned: usize,
}

/// The parts of the scan in chunk order, gathered (see `Gathered`); with `name_items`, the
/// spans already name their items and keep their ids.
fn gather(parts: Vec<Part>, name_items: bool) -> Gathered {
    let mut pieces = PieceStore::with_shift(
        parts.len(),
        parts.iter().map(|p| p.pieces.len()).max().unwrap_or(0),
    );
    let mut g = Gathered {
        pieces: PieceStore::default(),
        spans: Vec::with_capacity(parts.iter().map(|p| p.spans.len()).sum()),
        axis_hits: Vec::new(),
        edge_on: 0,
        decomposed: 0,
        thinned: 0,
    };
    for (ci, p) in parts.into_iter().enumerate() {
        g.decomposed += p.decomposed;
        let base = if name_items { 0 } else { pieces.base(ci) };
        g.spans.extend(p.spans.iter().map(|s| {
            let mut s = *s;
            s.entry.piece |= base;
            s
        }));
        pieces.push(p.pieces);
        g.axis_hits.extend_from_slice(&p.axis);
        g.edge_on += p.edge_on;
        g.thinned += p.thinned;
    }
    g.pieces = pieces;
    g
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn spans_sort_by_sector_then_r_min_then_piece() {
        let mut rng = Rng::new(7);
        let n = 36;
        let spans: Vec<Span> = (0..5000u32)
            .map(|k| Span {
                sector: (rng.next_f64() * n as f64) as u32 % n,
                bands: [0, 0],
                mask: 1,
                entry: Entry {
                    // Few distinct r_min, so that the piece breaks ties.
                    r_min: (rng.next_f64() * 8.0).floor() as f32,
                    piece: k,
                    ..Default::default()
                },
            })
            .collect();
        let mut want = spans.clone();
        want.sort_by(|x, y| {
            x.sector
                .cmp(&y.sector)
                .then(x.entry.r_min.total_cmp(&y.entry.r_min))
                .then(x.entry.piece.cmp(&y.entry.piece))
        });
        let (got, start) = sort_spans(spans, n);
        let key = |s: &Span| (s.sector, s.entry.r_min.to_bits(), s.entry.piece);
        assert_eq!(
            got.iter().map(key).collect::<Vec<_>>(),
            want.iter().map(key).collect::<Vec<_>>()
        );
        for i in 0..n as usize {
            assert!(got[start[i]..start[i + 1]]
                .iter()
                .all(|s| s.sector == i as u32));
        }
        assert_eq!(start[n as usize], got.len());
    }
}
