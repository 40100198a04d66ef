//! The ray-oriented buffer for linear light sources (the paper's chapter 3), made exact: a
//! candidate selection on top of `visibility` (the light's frame, the light-plane clip, the
//! visible-interval set and the on-axis cases, which it shares with every method).
//!
//! One file a section of the paper:
//! - `pieces`: the preconversion of triangles into trapezia and their bounds (3.3.3);
//! - `cells`: the storage, sections and cells holding each span's five bounds (3.3.1, 3.3.2);
//! - `scan_conversion`: the build, the cylindrical scan-conversion (3.3.4);
//! - `shadowing`: the query, the shadowing algorithm with its five formulas (3.3.5);
//! - `events`: silhouette events on a buffer over the mesh edges (not in the paper).

pub mod cells;
pub mod events;
pub mod pieces;
pub mod scan_conversion;
pub mod shadowing;
pub mod topology;

pub use cells::{Rob, SpanPlan, ENTRY_BYTES};
pub use scan_conversion::{RobOptions, FILTER_RECEIVERS_PER_TRIANGLE};

use glam::DVec3;

use crate::visibility::{BuildStats, QueryCounters, VisibleSet};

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
