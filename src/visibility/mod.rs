//! What every shadow method shares: the exact visible set of a linear light from a
//! receiver (the paper's sections 3.1 and 3.3.1), whatever structure selects the candidate
//! occluders. The ray-oriented buffer (`rob`) and the conventional methods
//! (`conventional`) are candidate selections built on this module; neither imports the
//! other, and this module imports neither.
//!
//! One concept a file:
//! - `frame`: the light's frame (light centre at the origin, axis on +z, half-length 1),
//!   cylindrical coordinates and the haversines of phi and psi, sectors, and the light
//!   parameter s = (z + 1) / 2 of the results;
//! - `occluders`: the scene triangles in f64, mapped into a light's frame, with the
//!   back-face culling decision;
//! - `light_plane`: a receiver's light plane and the light clip of one occluding segment;
//! - `intervals`: the set of visible light intervals and the sliver rule;
//! - `axis`: how a triangle meets the light's axis, and receivers on the axis;
//! - `brute`: the brute-force reference, and the whole-triangle clipper the conventional
//!   methods share;
//! - `counters`: the query counters and build statistics every method reports.

pub mod axis;
pub mod brute;
pub mod counters;
pub mod frame;
pub mod intervals;
pub mod light_plane;
pub mod occluders;

pub use brute::{Brute, SegmentTest};
pub use counters::{BuildStats, Laps, QueryCounters};
pub use frame::LightFrame;
pub use light_plane::LightPlane;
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

    /// `visible_coherent` for a receiver on a surface: `n` its unit normal (the horizon
    /// clip keeps the light above it, so the visible set may be answered there only: the
    /// integrals clip the rest away) and `own` the Embree (geometry, primitive) of its
    /// triangle, which a method that casts rays excludes as the sampled rays do. A method
    /// that needs neither answers as `visible_coherent`.
    fn visible_from(
        &self,
        x: DVec3,
        _n: Option<DVec3>,
        _own: (u32, u32),
        out: &mut Vec<[f64; 2]>,
        counters: &mut QueryCounters,
        hint: &mut Vec<u32>,
    ) {
        self.visible_coherent(x, out, counters, hint)
    }

    /// What building the structure took.
    fn build_stats(&self) -> BuildStats;

    /// Short name for reports (`rob`, `brute`, ...).
    fn name(&self) -> &'static str;

    /// Candidate selection alone, without clipping, for timing: the number of candidates
    /// selected for x (no default, so that no structure's selection-only pass silently does
    /// nothing). Brute force has no selection step: it selects every triangle, without work.
    fn select_only(&self, x: DVec3) -> usize;
}

/// Whether the open segment between two world points is blocked: the one ray a method may
/// cast (`rob::events` decides with it which level of its depth steps is the visible one).
/// Embree's occlusion ray in a render (`shadows::sampled::EmbreeOcclusion`), the exact
/// segment test against a light's occluders elsewhere (`brute::SegmentTest`).
pub trait Occlusion: Sync {
    /// True when the segment from `from` to `to` meets an occluder, the triangle `own`
    /// (Embree geometry, primitive) excepted, and ending short of `to` as the sampled
    /// shadow rays do (so a surface holding the light does not count).
    /// None where the ray cannot be cast (a non-finite direction).
    fn occluded(&self, from: DVec3, to: DVec3, own: (u32, u32)) -> Option<bool>;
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
    fn select_only(&self, _x: DVec3) -> usize {
        self.triangle_count()
    }
}
