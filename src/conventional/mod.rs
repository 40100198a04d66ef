//! The conventional candidate-selection methods that the paper measures before introducing
//! the ray-oriented buffer (the paper's section 3.2): the light buffer (sectors only), a uniform
//! 3D grid through which each receiver's light triangle is scan-converted, and their
//! combination (the triangles common to both lists).
//!
//! Frame and units: the light's frame of `visibility::frame` (light centre at the origin,
//! axis on +z, half-length 1; one frame unit is half the light's length), f64 throughout.
//! Results are in the light parameter s in [0, 1], as for every `VisibleSet`.
//!
//! All three clip whole triangles with the same clipper as the brute-force reference
//! (`visibility::brute::clip_triangle`), subtract with the same
//! `visibility::intervals::subtract`, stop once the light is fully hidden, drop edge-on
//! triangles and answer receivers on the axis from the axis crossings, exactly as `Brute`
//! does. They differ from it only in which triangles they clip, and every selection is
//! conservative, so their visible sets agree with `Brute`'s up to the order of
//! subtraction (rounding).
//!
//! Each query runs in two phases, as the paper times them: candidate selection (gathering
//! a deduplicated candidate list) and light clipping. `select_only` runs the first phase
//! alone, so that a timing tool can take clipping as the difference.

mod combined;
mod grid;
mod lightbuffer;

pub use combined::Combined;
pub use grid::triangle_box_overlap;
pub use grid::Grid;
pub use lightbuffer::LightBuffer;

use std::cell::RefCell;

use glam::DVec3;

use crate::visibility::axis::visible_on_axis;
use crate::visibility::brute::clip_triangles;
pub(crate) use crate::visibility::brute::FrameTriangles;
use crate::visibility::frame::to_light_parameter;
use crate::visibility::{BuildStats, LightPlane, QueryCounters, VisibleSet};

use crate::limits::{MAX_GRID, MAX_SECTORS_OR_BANDS as MAX_SECTORS};

/// A resolution outside what the structures accept.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum ResolutionError {
    /// Sector count 0 or above `limits::MAX_SECTORS_OR_BANDS`.
    #[error("light buffer with {0} sectors: expected 1..={MAX_SECTORS}")]
    Sectors(u32),
    /// Grid resolution 0 or above `limits::MAX_GRID`.
    #[error("grid with {0} voxels per axis: expected 1..={MAX_GRID}")]
    Grid(u32),
    /// More list entries than the u32 offsets can address.
    #[error("{0} list entries: more than the u32 offsets can address")]
    TooManyEntries(usize),
}

pub(crate) fn check_sectors(n: u32) -> Result<u32, ResolutionError> {
    crate::limits::count(n, MAX_SECTORS).map_err(|_| ResolutionError::Sectors(n))
}

pub(crate) fn check_grid(g: u32) -> Result<u32, ResolutionError> {
    crate::limits::count(g, MAX_GRID).map_err(|_| ResolutionError::Grid(g))
}

/// The conventional methods' uses of the frame triangles they share with `Brute`.
impl FrameTriangles {
    pub fn bytes(&self) -> usize {
        self.tris.len() * std::mem::size_of::<[DVec3; 3]>() + self.axis_hits.len() * 8
    }

    pub fn stats(&self) -> BuildStats {
        BuildStats {
            triangles: self.offered,
            edge_on: self.edge_on,
            ..Default::default()
        }
    }

    /// Light clipping of the candidates `ids` (frame z intervals in `out`, which starts as
    /// the whole light); stops once the light is fully hidden.
    pub fn clip(
        &self,
        lp: &LightPlane,
        ids: &[u32],
        out: &mut Vec<[f64; 2]>,
        c: &mut QueryCounters,
    ) {
        clip_triangles(lp, ids.iter().map(|&t| &self.tris[t as usize]), out, c);
    }

    /// The whole query around a selection `select(lp, scratch)` that leaves the
    /// deduplicated candidates in `scratch.cand`.
    pub fn visible(
        &self,
        x: DVec3,
        out: &mut Vec<[f64; 2]>,
        c: &mut QueryCounters,
        select: impl FnOnce(DVec3, &LightPlane, &mut Scratch),
    ) {
        let p = self.frame.to_frame(x);
        c.receivers += 1;
        match LightPlane::of(p) {
            None => visible_on_axis(p.z, self.axis_hits.iter().copied(), out),
            Some(lp) => with_scratch(self.tris.len(), |s| {
                select(p, &lp, s);
                c.tested += s.cand.len() as u64;
                self.clip(&lp, &s.cand, out, c);
            }),
        }
        to_light_parameter(out);
    }

    /// Candidate count of the selection alone (0 on the axis, where no selection runs).
    pub fn select_only(
        &self,
        x: DVec3,
        select: impl FnOnce(DVec3, &LightPlane, &mut Scratch),
    ) -> usize {
        let p = self.frame.to_frame(x);
        match LightPlane::of(p) {
            None => 0,
            Some(lp) => with_scratch(self.tris.len(), |s| {
                select(p, &lp, s);
                s.cand.len()
            }),
        }
    }
}

/// Per-thread query scratch: a "last seen" stamp per triangle for deduplication without
/// clearing, and the candidate list. Reused across queries and across structures (a
/// stamp from another structure or an earlier query never equals the current `gen`).
#[derive(Default)]
pub(crate) struct Scratch {
    pub stamp: Vec<u32>,
    pub gen: u32,
    pub cand: Vec<u32>,
}

impl Scratch {
    /// Starts a query over `n` triangles: a fresh generation, an empty candidate list.
    fn begin(&mut self, n: usize) {
        if self.stamp.len() < n {
            self.stamp.resize(n, 0);
        }
        self.gen = self.gen.wrapping_add(1);
        if self.gen == 0 {
            // After 2^32 queries on one thread: clear once so old stamps cannot collide.
            self.stamp.iter_mut().for_each(|s| *s = 0);
            self.gen = 1;
        }
        self.cand.clear();
    }

    /// Marks triangle `t` seen; true the first time in this query.
    #[inline]
    pub fn first_visit(&mut self, t: u32) -> bool {
        let s = &mut self.stamp[t as usize];
        if *s == self.gen {
            false
        } else {
            *s = self.gen;
            true
        }
    }

    /// Whether triangle `t` was marked in this query.
    #[inline]
    pub fn seen(&self, t: u32) -> bool {
        self.stamp[t as usize] == self.gen
    }
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

fn with_scratch<R>(n: usize, f: impl FnOnce(&mut Scratch) -> R) -> R {
    SCRATCH.with(|s| {
        let mut s = s.borrow_mut();
        s.begin(n);
        f(&mut s)
    })
}

/// Offsets of per-cell lists built from (cell, item) pairs produced in a deterministic
/// order: a counting sort, so each cell's items keep that order.
pub(crate) fn bucket(
    cells: usize,
    parts: &[Vec<(u32, u32)>],
) -> Result<(Vec<u32>, Vec<u32>), ResolutionError> {
    let total: usize = parts.iter().map(Vec::len).sum();
    if total > u32::MAX as usize {
        return Err(ResolutionError::TooManyEntries(total));
    }
    let mut start = vec![0u32; cells + 1];
    for p in parts {
        for &(c, _) in p {
            start[c as usize + 1] += 1;
        }
    }
    for c in 1..start.len() {
        start[c] += start[c - 1];
    }
    let mut fill = start.clone();
    let mut items = vec![0u32; total];
    for p in parts {
        for &(c, t) in p {
            items[fill[c as usize] as usize] = t;
            fill[c as usize] += 1;
        }
    }
    Ok((start, items))
}

/// `VisibleSet` for a conventional method, each call its own method of the same name
/// (`select_only` included, so that a selection-only timing pass does the selection).
macro_rules! visible_set {
    ($t:ty, $name:literal) => {
        impl VisibleSet for $t {
            fn visible(&self, x: DVec3, out: &mut Vec<[f64; 2]>, counters: &mut QueryCounters) {
                <$t>::visible(self, x, out, counters)
            }
            fn build_stats(&self) -> BuildStats {
                self.stats().clone()
            }
            fn name(&self) -> &'static str {
                $name
            }
            fn select_only(&self, x: DVec3) -> usize {
                <$t>::select_only(self, x)
            }
        }
    };
}
visible_set!(LightBuffer, "lightbuffer");
visible_set!(Grid, "grid");
visible_set!(Combined, "combined");
