//! The ray-oriented buffer's storage: sections and cells (the paper's section 3.3.1) holding, per
//! span, the five bounds of its shadow volume (section 3.3.2).
//!
//! Frame and angles: `visibility::frame`. The buffer has n sectors (theta) x m bands
//! (phi/psi); cell (i, j), sector * m + band, is section (i, j) and lists the spans (a
//! piece restricted to sector i) that may reach it. Each entry holds the span's bounds
//! r_min, theta_min, theta_max, phi_max and psi_max, stored as f32 rounded outward (r_min
//! and theta_min down, the rest up), and its piece: 24 bytes instead of the paper's 7 words,
//! as the list is an offset range (`cell_start`) and the bounds are f32. phi_max and psi_max
//! are stored as their haversines `(1 - cos) / 2`, which order points as the angles do and
//! cost no atan2; the bands are uniform in them. Each cell's entries are sorted by r_min
//! (section 3.3.4's last step) and laid out field by field, so that the query's five
//! formulas (section 3.3.2, applied in 3.3.5) run over contiguous f32 lanes.
//!
//! `SpanPlan` holds the spans before they are placed, so that the cells can be laid out a
//! range of sectors at a time (`scan_conversion`).

use std::ops::Range;
use std::sync::Arc;

use glam::DVec3;

use super::pieces::Piece;
use crate::visibility::frame::{sector_of, Cyl, LightFrame};
use crate::visibility::{BuildStats, LightPlane};

/// The ray-oriented buffer of one light, or of a contiguous range of its sectors
/// (`SpanPlan::cells`): a query must then come from a point of those sectors
/// (`SpanPlan::sector_of`), or it would miss the occluders of the others.
#[derive(Debug)]
pub struct Rob {
    pub(super) frame: LightFrame,
    pub(super) n: u32,
    pub(super) m: u32,
    /// The sectors held: `sectors.start..sectors.end` of 0..n.
    pub(super) sectors: Range<u32>,
    /// Entries of cell c = (sector - sectors.start) * m + band are
    /// cell_start[c]..cell_start[c + 1].
    pub(super) cell_start: Vec<u32>,
    /// All cells' entries, each cell's sorted by r_min, as structure of arrays so that the
    /// five formulas run over contiguous f32 lanes.
    pub(super) cells: CellArrays,
    /// Shared by every sector range of one plan.
    pub(super) pieces: Arc<PieceStore>,
    /// Heights where the axis line meets an occluder, for receivers on the axis.
    pub(super) axis_hits: Arc<Vec<f64>>,
    pub(super) stats: BuildStats,
}

/// The first phase of a build (the paper's Fig. 3.9 up to the spans): the light's pieces and every
/// span with its bounds and band range, sorted by (sector, r_min, piece), with the entry
/// count of every cell. The cells themselves, 24 bytes an entry and most of a buffer's
/// memory, are laid out from it for any contiguous range of sectors (`cells`), so that a
/// light's buffer can be built and queried a range at a time in bounded memory; a range
/// of all sectors is the whole buffer (`Rob::build`), entry for entry.
pub struct SpanPlan {
    pub(super) frame: LightFrame,
    pub(super) n: u32,
    pub(super) m: u32,
    pub(super) spans: Vec<Span>,
    /// Spans of sector i are spans[sector_start[i]..sector_start[i + 1]].
    pub(super) sector_start: Vec<usize>,
    /// Entries of each cell (sector * m + band), after the receiver filter.
    pub(super) counts: Vec<u32>,
    /// The receiver filter: per cell, the largest r of the receivers that read it.
    pub(super) r_max: Option<Vec<f64>>,
    pub(super) pieces: Arc<PieceStore>,
    pub(super) axis_hits: Arc<Vec<f64>>,
    /// Whether the scan thinned the entries (`Span::mask` then says which cells store a
    /// span); false: every band the receiver filter admits.
    pub(super) thinned: bool,
    /// What the plan took (entries, cells and bytes are those of the whole buffer).
    pub(super) stats: BuildStats,
}

/// One stored span in one cell: its bounds as f32 rounded outward, and its piece. 24 bytes,
/// read in order by the query's walk.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub(crate) struct Entry {
    /// Least distance from the axis, rounded down.
    pub(crate) r_min: f32,
    /// Least theta, rounded down.
    pub(crate) th_min: f32,
    /// Greatest theta, rounded up.
    pub(crate) th_max: f32,
    /// `hav(phi_max) = (1 - cos phi_max) / 2` (the haversine, not the angle), rounded up.
    pub(crate) hav_phi_max: f32,
    /// `hav(psi_max) = (1 - cos psi_max) / 2`, rounded up.
    pub(crate) hav_psi_max: f32,
    /// Id of its piece in the plan's `PieceStore`; in a plan over segments
    /// (`SpanPlan::of_segments`), the segment's own index, and in a thinned plan's cells
    /// also the slabs that need it above `scan_conversion::SLAB_SHIFT`.
    pub(crate) piece: u32,
}

/// Bytes of one stored entry.
pub const ENTRY_BYTES: usize = std::mem::size_of::<Entry>();

/// The entries of all cells, field by field (24 bytes an entry in all), as in `Entry`.
#[derive(Debug, Default)]
pub(super) struct CellArrays {
    pub(super) r_min: Vec<f32>,
    pub(super) th_min: Vec<f32>,
    pub(super) th_max: Vec<f32>,
    pub(super) hav_phi_max: Vec<f32>,
    pub(super) hav_psi_max: Vec<f32>,
    pub(super) piece: Vec<u32>,
}

impl CellArrays {
    pub(super) fn len(&self) -> usize {
        self.r_min.len()
    }
}

/// A span before it is placed: its sector, the bands it may reach, and its entry.
#[derive(Clone, Copy)]
pub(super) struct Span {
    pub(super) sector: u32,
    pub(super) bands: [u32; 2],
    /// Where the scan thinned the entries (`SpanPlan::thinned`): for band `bands[0] + j`,
    /// bits `SLABS j` up: the slabs of its cell that need the span (`Span::slabs`).
    pub(super) mask: u64,
    pub(super) entry: Entry,
}

/// The pieces of a plan, kept in the vectors the parallel scan made them in, one a chunk of
/// triangles, rather than copied into one: a build's peak memory then holds each piece
/// once. A piece's id is `chunk << shift | its index in the chunk`, with `shift` the bits
/// of the largest chunk's count, so ids increase in scan order exactly as the indices of
/// one concatenated list would, and sorting by id orders pieces the same way.
#[derive(Debug, Default)]
pub(crate) struct PieceStore {
    parts: Vec<Vec<Piece>>,
    shift: u32,
    len: usize,
}

impl PieceStore {
    /// A store for `chunks` chunks of at most `largest` pieces each. Ids are u32: the
    /// chunks' bits and the pieces' bits must fit in 32, which holds up to 2^32 pieces in
    /// all (a scan of 512-triangle chunks would need some 10^8 triangles to exceed it, far
    /// beyond memory); past that, ids would wrap, so the build is refused before that.
    pub(super) fn with_shift(chunks: usize, largest: usize) -> PieceStore {
        let shift = usize::BITS - largest.leading_zeros();
        assert!(
            ((chunks as u64) << shift) <= 1u64 << 32,
            "{chunks} chunks of up to {largest} pieces exceed 32-bit piece ids"
        );
        PieceStore {
            parts: Vec::with_capacity(chunks),
            shift,
            len: 0,
        }
    }

    /// The id of the first piece of chunk `ci`.
    pub(super) fn base(&self, ci: usize) -> u32 {
        ((ci as u64) << self.shift) as u32
    }

    /// Appends the pieces of the next chunk.
    pub(super) fn push(&mut self, part: Vec<Piece>) {
        self.len += part.len();
        self.parts.push(part);
    }

    /// The piece with id `id`.
    #[inline]
    pub(super) fn get(&self, id: u32) -> &Piece {
        let id = id as u64;
        &self.parts[(id >> self.shift) as usize][(id & ((1u64 << self.shift) - 1)) as usize]
    }

    /// Bytes held by the pieces and the chunks' vectors.
    pub(super) fn bytes(&self) -> usize {
        self.len * std::mem::size_of::<Piece>() + self.parts.len() * 24
    }
}

/// The cell (sector * m + band) read by a receiver with rotation theta and haversine
/// `hav_phi` of its phi: the one place both the build's receiver filter and the query derive it, so
/// that they agree exactly.
#[inline]
pub(super) fn cell_index(theta: f64, hav_phi: f64, n: u32, m: u32) -> u32 {
    sector_of(theta, n) * m + band_of(hav_phi, m)
}

/// The band a query point reads, from its `hav(phi)` u: `min(m, floor(m u) + 1)` in the
/// paper's 1-based numbering (with u in place of phi / pi), returned 0-based. Its band
/// region holds the point's whole light triangle.
#[inline]
pub fn band_of(u: f64, m: u32) -> u32 {
    ((u * m as f64) as u32).min(m - 1)
}

/// The 0-based bands that must store a span whose haversines reach at most u_max
/// (`hav(phi)`) and v_max (`hav(psi)`): `m - m v_max <= j <= 1 + m u_max` (1-based,
/// clamped). A query point P reading band j_P with u_P <= u_max and v_P <= v_max always
/// falls in this range, because u_P + v_P >= 1 (phi_P + psi_P >= pi). The range is widened
/// by 1e-9 of a band on each side so that rounding in this product can never drop the
/// query's band.
#[inline]
pub fn bands_of_span(u_max: f64, v_max: f64, m: u32) -> (u32, u32) {
    let mf = m as f64;
    let lo = (mf - mf * v_max - 1e-9).ceil() - 1.0;
    let hi = (mf * u_max + 1e-9).floor();
    let lo = lo.max(0.0).min(mf - 1.0) as u32;
    let hi = hi.max(0.0).min(mf - 1.0) as u32;
    (lo, hi)
}

impl SpanPlan {
    /// Bytes the plan holds (spans, counts, filter, pieces), without any cells.
    pub(super) fn bytes(&self) -> usize {
        self.spans.len() * std::mem::size_of::<Span>()
            + self.sector_start.len() * 8
            + self.counts.len() * 4
            + self.r_max.as_ref().map_or(0, |r| r.len() * 8)
            + self.pieces.bytes()
            + self.axis_hits.len() * 8
    }

    /// Whether an entry with this r_min in this cell can be read by some receiver of the
    /// filter (always, without one).
    #[inline]
    pub(super) fn wanted(&self, cell: usize, r_min: f32) -> bool {
        self.r_max
            .as_ref()
            .is_none_or(|rm| (r_min as f64) < rm[cell])
    }

    /// Whether span `k` (of sector `sector`, whose bands it covers include `band`) is
    /// stored in the cell (sector, band): the receiver filter's decision, and the thinning
    /// filter's where the scan had one.
    #[inline]
    pub(super) fn stores(&self, k: usize, sector: usize, band: u32) -> bool {
        let s = &self.spans[k];
        if self.thinned {
            s.slabs(band) != 0
        } else {
            self.wanted(sector * self.m as usize + band as usize, s.entry.r_min)
        }
    }

    /// Number of sectors n.
    pub fn sectors(&self) -> u32 {
        self.n
    }

    /// What the plan took; entries and cells are those of the whole buffer, bytes what the
    /// whole buffer would hold.
    pub fn stats(&self) -> &BuildStats {
        &self.stats
    }

    /// True when no receiver it was built for can be shadowed (see `Rob::is_empty`).
    pub fn is_empty(&self) -> bool {
        self.stats.entries == 0 && self.axis_hits.is_empty()
    }

    /// The sector whose cells a query from world point `x` reads, computed exactly as the
    /// query computes it; None for a point on the axis, which reads no cell (any range
    /// answers it).
    pub fn sector_of(&self, x: DVec3) -> Option<u32> {
        let p = self.frame.to_frame(x);
        let lp = LightPlane::of(p)?;
        let cyl = Cyl::with_r(p, lp.r_p);
        Some(cell_index(cyl.theta, cyl.hav_phi, self.n, self.m) / self.m)
    }
}

impl Rob {
    /// Index in 0..n*m of the first cell held.
    #[inline]
    pub(super) fn first_cell(&self) -> usize {
        (self.sectors.start * self.m) as usize
    }

    /// The sectors whose cells this buffer holds (0..n for a whole buffer).
    pub fn sectors(&self) -> Range<u32> {
        self.sectors.clone()
    }

    /// True when no receiver it was built for can be shadowed: no entry in any cell and no
    /// occluder on the axis.
    pub fn is_empty(&self) -> bool {
        self.cells.len() == 0 && self.axis_hits.is_empty()
    }

    /// Build statistics.
    pub fn stats(&self) -> &BuildStats {
        &self.stats
    }

    /// The light's frame.
    pub fn frame(&self) -> &LightFrame {
        &self.frame
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use crate::visibility::frame::{hav_phi, hav_psi};

    #[test]
    fn query_band_always_stores_its_light_triangle() {
        // Inclusion property: every point X of P's light triangle has phi_X >= phi_P and
        // psi_X >= psi_P (so the same of their haversines), so a span containing X is
        // stored in P's band.
        let mut rng = Rng::new(3);
        for m in [1, 2, 7, 50, 1024] {
            for _ in 0..2000 {
                let (r, z) = (rng.range(0.0, 3.0), rng.range(-4.0, 4.0));
                let jp = band_of(hav_phi(r * r, z), m);
                // A random point of the light triangle.
                let (u, v) = (rng.next_f64(), rng.next_f64());
                let (u, v) = if u + v > 1.0 {
                    (1.0 - u, 1.0 - v)
                } else {
                    (u, v)
                };
                let zx = z + u * (-1.0 - z) + v * (1.0 - z);
                let rx = r * (1.0 - u - v);
                let (lo, hi) = bands_of_span(hav_phi(rx * rx, zx), hav_psi(rx * rx, zx), m);
                assert!(
                    lo <= jp && jp <= hi,
                    "m={m} r={r} z={z} jp={jp} lo={lo} hi={hi}"
                );
            }
        }
    }
}
