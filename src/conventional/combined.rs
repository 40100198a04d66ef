//! The combination of the light buffer and the 3D grid (the paper's section 3.2): a receiver's
//! candidates are the triangles present both in its sector's list and in the grid's
//! gathering along its light triangle.
//!
//! Frame: the light's (light centre at the origin, axis +z, half-length 1), f64; lengths
//! in frame units, angles in radians.
//!
//! Each selection alone is complete (lightbuffer.rs, grid.rs), so a triangle that hides
//! part of the light is in both lists and survives the intersection. The intersection is
//! computed by stamping the grid's gathering in the per-thread "last seen" array and then
//! filtering the sector's list (its prefix r_min < r_P, the same pruning as the light
//! buffer), so it costs one pass over each list; the candidates follow the sector's order.

use std::time::Instant;

use glam::DVec3;

use super::grid::VoxelGrid;
use super::lightbuffer::SectorLists;
use super::{check_grid, check_sectors, FrameTriangles, ResolutionError, Scratch};
use crate::light::LinearLight;
use crate::visibility::frame::theta_of;
use crate::visibility::{BuildStats, LightPlane, Occluders, QueryCounters};

/// Light buffer and grid over the same triangles.
#[derive(Debug)]
pub struct Combined {
    prep: FrameTriangles,
    lists: SectorLists,
    grid: VoxelGrid,
    stats: BuildStats,
}

impl Combined {
    /// Builds both structures: `sectors` in 1..=65536, `g` voxels per axis in 1..=512.
    pub fn build(
        light: &LinearLight,
        occ: &Occluders,
        sectors: u32,
        g: u32,
    ) -> Result<Combined, ResolutionError> {
        let t0 = Instant::now();
        let (n, g) = (check_sectors(sectors)?, check_grid(g)?);
        let prep = FrameTriangles::new(light, occ);
        let lists = SectorLists::build(&prep.tris, n)?;
        let grid = VoxelGrid::build(&prep.tris, g)?;
        let stats = BuildStats {
            entries: lists.entries() + grid.entries(),
            cells_filled: lists.filled() + grid.filled(),
            bytes: prep.bytes() + lists.bytes() + grid.bytes(),
            build_s: t0.elapsed().as_secs_f64(),
            ..prep.stats()
        };
        Ok(Combined {
            prep,
            lists,
            grid,
            stats,
        })
    }

    /// Build statistics (entries and cells summed over both structures).
    pub fn stats(&self) -> &BuildStats {
        &self.stats
    }

    /// (sectors, voxels per axis).
    pub fn resolution(&self) -> (u32, u32) {
        (self.lists.sectors(), self.grid.resolution())
    }

    fn select(&self, p: DVec3, lp: &LightPlane, s: &mut Scratch) {
        self.grid.gather(p, s, false);
        for &t in self.lists.prefix(theta_of(p.x, p.y), lp.r_p) {
            if s.seen(t) {
                s.cand.push(t);
            }
        }
    }

    /// Visible intervals of the light parameter s in [0, 1] seen from world point `x`
    /// (see `VisibleSet::visible`). `tested` counts the triangles common to both lists.
    pub fn visible(&self, x: DVec3, out: &mut Vec<[f64; 2]>, c: &mut QueryCounters) {
        self.prep
            .visible(x, out, c, |p, lp, s| self.select(p, lp, s));
    }

    /// Candidate selection alone (sector list, scan-conversion, gathering, comparison):
    /// the number of candidates of world point `x` (0 on the axis).
    pub fn select_only(&self, x: DVec3) -> usize {
        self.prep.select_only(x, |p, lp, s| self.select(p, lp, s))
    }
}
