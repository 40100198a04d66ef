//! The ray-oriented buffer for linear light sources (seed chapter 3), made exact.
//!
//! Phases, one file each: `frame` (the light's frame, cylindrical coordinates, sectors and
//! bands), `occluders` (scene triangles in f64 and back-face culling), `pieces` (trapezia
//! and their bounds), `buffer` (the cylindrical scan-conversion and the shadowing
//! algorithm), `clip` (the light clipper and the visible-interval set), `brute` (the
//! brute-force reference).

pub mod brute;
pub mod buffer;
pub mod clip;
pub mod frame;
pub mod occluders;
pub mod pieces;

pub use brute::Brute;
pub use buffer::{BuildStats, QueryCounters, Rob, RobOptions, SpanPlan, ENTRY_BYTES};
pub use occluders::Occluders;

use glam::DVec3;

/// A light clipper with some candidate-selection structure: the buffer, the brute-force
/// reference, or a conventional subdivision. All of them answer the same question with
/// the same clipper, so their visible sets agree to rounding.
pub trait VisibleSet: Sync {
    /// Visible intervals of the light parameter s in [0, 1] (from a to b) seen from world
    /// point `x`, written into `out` (cleared first; sorted, disjoint).
    fn visible(&self, x: DVec3, out: &mut Vec<[f64; 2]>, counters: &mut QueryCounters);

    /// `visible` for a run of neighbouring receivers: `hint` carries what the previous
    /// query of the run learnt (cleared at the start of a run). The visible set is the
    /// same as `visible`'s up to the order in which the hidden intervals are removed, so
    /// to rounding (see `Rob::visible_coherent`); a structure without such a hint
    /// answers as `visible`.
    fn visible_coherent(
        &self,
        x: DVec3,
        out: &mut Vec<[f64; 2]>,
        counters: &mut QueryCounters,
        _hint: &mut Vec<u32>,
    ) {
        self.visible(x, out, counters)
    }

    /// What building the structure took.
    fn build_stats(&self) -> BuildStats;

    /// Short name for reports (`rob`, `brute`, ...).
    fn name(&self) -> &'static str;

    /// Candidate selection alone, without clipping, for timing: the number of candidates
    /// selected for x. A structure without a selection step (brute force clips every
    /// triangle) does nothing and returns 0.
    fn select_only(&self, _x: DVec3) -> usize {
        0
    }
}

impl VisibleSet for Rob {
    fn visible(&self, x: DVec3, out: &mut Vec<[f64; 2]>, counters: &mut QueryCounters) {
        Rob::visible(self, x, out, counters)
    }
    fn visible_coherent(
        &self,
        x: DVec3,
        out: &mut Vec<[f64; 2]>,
        counters: &mut QueryCounters,
        hint: &mut Vec<u32>,
    ) {
        Rob::visible_coherent(self, x, out, counters, hint)
    }
    fn build_stats(&self) -> BuildStats {
        self.stats().clone()
    }
    fn name(&self) -> &'static str {
        "rob"
    }
    fn select_only(&self, x: DVec3) -> usize {
        Rob::select_only(self, x)
    }
}

impl VisibleSet for Brute {
    fn visible(&self, x: DVec3, out: &mut Vec<[f64; 2]>, counters: &mut QueryCounters) {
        Brute::visible(self, x, out, counters)
    }
    fn build_stats(&self) -> BuildStats {
        BuildStats {
            triangles: self.triangle_count(),
            ..Default::default()
        }
    }
    fn name(&self) -> &'static str {
        "brute"
    }
}
