//! The uniform 3D grid of the paper's section 3.2: g x g x g voxels over the bounding box of
//! the occluders and the light, each listing the triangles that touch it; a receiver's
//! light triangle (P and the light ends (0,0,-1), (0,0,+1)) is scan-converted through the
//! grid and the triangles of the voxels it touches are gathered, without duplicates.
//!
//! Frame: the light's (light centre at the origin, axis +z, half-length 1), f64; lengths
//! in frame units.
//!
//! Why the gathering is complete: a triangle T hides part of the light from P only if it
//! meets P's light triangle L at some point X. X lies in the grid's box (the box holds
//! every occluder), so in some closed voxel V; T and L both touch V, so V is among L's
//! voxels and T in V's list. Parts of L outside the box hold no occluder and are skipped.
//!
//! 3D scan-conversion: a triangle is clipped (Sutherland-Hodgman) to each x slab of its
//! bounding box, the piece to each y slab of the piece's bounding box, and the z range of
//! the final polygon gives the voxels of that column. In exact arithmetic this visits
//! exactly the voxels that the separating-axis test of Akenine-Moller (2001,
//! `triangle_box_overlap`) accepts, with work proportional to their number (about g^2 for
//! a light triangle crossing the grid) rather than to the volume of the triangle's
//! bounding box (g^3). Slabs are widened by a tiny margin so that rounding never drops a
//! voxel the triangle touches; the unit tests check that the visited set holds every
//! voxel SAT accepts and nothing SAT rejects on a box grown by 1e-6 of a voxel.

use std::time::Instant;

use glam::DVec3;
use rayon::prelude::*;

use super::{bucket, check_grid, FrameTriangles, ResolutionError, Scratch};
use crate::light::LinearLight;
use crate::visibility::{BuildStats, LightPlane, Occluders, QueryCounters};

/// A convex polygon, at most `CAP` vertices. Clipping a triangle by four planes gives at
/// most 7 (one more per plane); degenerate (collinear) inputs give no more.
#[derive(Clone, Copy)]
struct Poly {
    v: [DVec3; CAP],
    n: usize,
}

const CAP: usize = 12;

impl Poly {
    fn of(t: &[DVec3; 3]) -> Poly {
        let mut v = [DVec3::ZERO; CAP];
        v[..3].copy_from_slice(t);
        Poly { v, n: 3 }
    }

    /// The part with `sign * (x[axis] - bound) >= 0`.
    fn clip(&self, axis: usize, bound: f64, sign: f64) -> Poly {
        let mut out = Poly {
            v: [DVec3::ZERO; CAP],
            n: 0,
        };
        let mut push = |p: DVec3| {
            if out.n < CAP {
                out.v[out.n] = p;
                out.n += 1;
            }
        };
        for i in 0..self.n {
            let (a, b) = (self.v[i], self.v[(i + 1) % self.n]);
            let (fa, fb) = (sign * (a[axis] - bound), sign * (b[axis] - bound));
            if fa >= 0.0 {
                push(a);
            }
            if (fa >= 0.0) != (fb >= 0.0) {
                // fa and fb of strictly opposite sides, so fa - fb != 0 and t in [0, 1].
                let t = fa / (fa - fb);
                push(a + t * (b - a));
            }
        }
        out
    }

    fn slab(&self, axis: usize, lo: f64, hi: f64) -> Poly {
        self.clip(axis, lo, 1.0).clip(axis, hi, -1.0)
    }

    fn range(&self, axis: usize) -> (f64, f64) {
        let mut r = (f64::INFINITY, f64::NEG_INFINITY);
        for p in &self.v[..self.n] {
            r.0 = r.0.min(p[axis]);
            r.1 = r.1.max(p[axis]);
        }
        r
    }
}

/// Voxel lists over a box (shared with `Combined`).
#[derive(Debug)]
pub(crate) struct VoxelGrid {
    g: u32,
    lo: DVec3,
    hi: DVec3,
    cell: DVec3,
    inv: DVec3,
    /// Largest absolute coordinate of the box, the scale of rounding in slab bounds.
    scale: f64,
    /// Entries of voxel v = (i g + j) g + k are start[v]..start[v + 1].
    start: Vec<u32>,
    tri: Vec<u32>,
}

impl VoxelGrid {
    pub fn build(tris: &[[DVec3; 3]], g: u32) -> Result<VoxelGrid, ResolutionError> {
        // The light segment is in the box, so every extent is at least 2 along z; the
        // margin keeps the x and y extents non-zero and the occluders strictly inside.
        let (mut lo, mut hi) = (DVec3::new(0.0, 0.0, -1.0), DVec3::new(0.0, 0.0, 1.0));
        for t in tris {
            for p in t {
                lo = lo.min(*p);
                hi = hi.max(*p);
            }
        }
        let margin = 1e-9 * (hi - lo).max_element();
        let (lo, hi) = (lo - margin, hi + margin);
        let cell = (hi - lo) / g as f64;
        let mut grid = VoxelGrid {
            g,
            lo,
            hi,
            cell,
            inv: DVec3::ONE / cell,
            scale: lo.abs().max(hi.abs()).max_element(),
            start: Vec::new(),
            tri: Vec::new(),
        };
        // Fixed chunks in order: each voxel lists its triangles by increasing index,
        // whatever the thread count.
        const CHUNK: usize = 1024;
        let parts: Vec<Vec<(u32, u32)>> = tris
            .par_chunks(CHUNK)
            .enumerate()
            .map(|(ci, chunk)| {
                let mut pairs = Vec::new();
                for (k, t) in chunk.iter().enumerate() {
                    let id = (ci * CHUNK + k) as u32;
                    grid.voxelize(t, |v| pairs.push((v as u32, id)));
                }
                pairs
            })
            .collect();
        let (start, tri) = bucket((g as usize).pow(3), &parts)?;
        grid.start = start;
        grid.tri = tri;
        Ok(grid)
    }

    /// Voxel index range along `axis` of [a, b] (already widened), clamped to the grid.
    #[inline]
    fn range(&self, axis: usize, a: f64, b: f64) -> Option<(usize, usize)> {
        if !(b >= self.lo[axis] && a <= self.hi[axis]) {
            return None;
        }
        let top = (self.g - 1) as f64;
        let i0 = ((a - self.lo[axis]) * self.inv[axis])
            .floor()
            .clamp(0.0, top);
        let i1 = ((b - self.lo[axis]) * self.inv[axis])
            .floor()
            .clamp(0.0, top);
        Some((i0 as usize, i1 as usize))
    }

    /// Calls `f` with every voxel that triangle `t` touches (closed voxels, widened).
    pub fn voxelize(&self, t: &[DVec3; 3], mut f: impl FnMut(usize)) {
        let g = self.g as usize;
        let mut scale = self.scale;
        for p in t {
            scale = scale.max(p.abs().max_element());
        }
        // Widening per axis: the clipped coordinates carry rounding of a few ulps of the
        // largest coordinate involved (1e-13 relative is ~450 ulps), and 1e-9 of a voxel
        // covers the rounding of the slab bounds themselves.
        let eps = self.cell * 1e-9 + DVec3::splat(1e-13 * scale);
        let tri = Poly::of(t);
        let (x0, x1) = tri.range(0);
        let Some((i0, i1)) = self.range(0, x0 - eps.x, x1 + eps.x) else {
            return;
        };
        for i in i0..=i1 {
            let a = self.lo.x + i as f64 * self.cell.x;
            let px = tri.slab(0, a - eps.x, a + self.cell.x + eps.x);
            if px.n == 0 {
                continue;
            }
            let (y0, y1) = px.range(1);
            let Some((j0, j1)) = self.range(1, y0 - eps.y, y1 + eps.y) else {
                continue;
            };
            for j in j0..=j1 {
                let b = self.lo.y + j as f64 * self.cell.y;
                let py = px.slab(1, b - eps.y, b + self.cell.y + eps.y);
                if py.n == 0 {
                    continue;
                }
                let (z0, z1) = py.range(2);
                let Some((k0, k1)) = self.range(2, z0 - eps.z, z1 + eps.z) else {
                    continue;
                };
                let base = (i * g + j) * g;
                for k in k0..=k1 {
                    f(base + k);
                }
            }
        }
    }

    /// Gathers the triangles of the voxels that P's light triangle touches: marks each in
    /// the scratch stamps and, when `collect`, appends it to the candidates once.
    pub fn gather(&self, p: DVec3, s: &mut Scratch, collect: bool) {
        let lt = [p, DVec3::new(0.0, 0.0, -1.0), DVec3::new(0.0, 0.0, 1.0)];
        self.voxelize(&lt, |v| {
            let (a, b) = (self.start[v] as usize, self.start[v + 1] as usize);
            for &t in &self.tri[a..b] {
                if s.first_visit(t) && collect {
                    s.cand.push(t);
                }
            }
        });
    }

    pub fn resolution(&self) -> u32 {
        self.g
    }

    pub fn entries(&self) -> usize {
        self.tri.len()
    }

    pub fn filled(&self) -> usize {
        self.start.windows(2).filter(|w| w[1] > w[0]).count()
    }

    pub fn bytes(&self) -> usize {
        (self.start.len() + self.tri.len()) * 4
    }

    /// Centre and half-size of voxel (i, j, k).
    #[cfg(test)]
    fn voxel_box(&self, i: usize, j: usize, k: usize) -> (DVec3, DVec3) {
        let h = 0.5 * self.cell;
        let c = self.lo + DVec3::new(i as f64, j as f64, k as f64) * self.cell + h;
        (c, h)
    }
}

/// Whether triangle `t` and the closed axis-aligned box of centre `c` and half-sizes `h`
/// overlap: the separating-axis test of Akenine-Moller (2001), 13 axes (the box normals,
/// the triangle normal, and the 9 cross products of edges with box normals). Exact up to
/// rounding; a degenerate triangle reduces to the box-normal tests, which stay
/// conservative.
pub fn triangle_box_overlap(t: &[DVec3; 3], c: DVec3, h: DVec3) -> bool {
    let v = [t[0] - c, t[1] - c, t[2] - c];
    // Does the axis `a` separate? Triangle projection [min, max] against box radius.
    let separates = |a: DVec3| -> bool {
        let p = [a.dot(v[0]), a.dot(v[1]), a.dot(v[2])];
        let r = h.x * a.x.abs() + h.y * a.y.abs() + h.z * a.z.abs();
        p[0].min(p[1]).min(p[2]) > r || p[0].max(p[1]).max(p[2]) < -r
    };
    for k in 0..3 {
        let mut a = DVec3::ZERO;
        a[k] = 1.0;
        if separates(a) {
            return false;
        }
    }
    let e = [v[1] - v[0], v[2] - v[1], v[0] - v[2]];
    if separates(e[0].cross(e[1])) {
        return false;
    }
    for ek in e {
        for axis in [DVec3::X, DVec3::Y, DVec3::Z] {
            if separates(axis.cross(ek)) {
                return false;
            }
        }
    }
    true
}

/// The uniform grid with 3D scan-conversion of the light triangle.
#[derive(Debug)]
pub struct Grid {
    prep: FrameTriangles,
    grid: VoxelGrid,
    stats: BuildStats,
}

impl Grid {
    /// Builds a grid of g x g x g voxels (g in 1..=512) over `occ` and `light`.
    pub fn build(light: &LinearLight, occ: &Occluders, g: u32) -> Result<Grid, ResolutionError> {
        let t0 = Instant::now();
        let g = check_grid(g)?;
        let prep = FrameTriangles::new(light, occ);
        let grid = VoxelGrid::build(&prep.tris, g)?;
        let stats = BuildStats {
            entries: grid.entries(),
            cells_filled: grid.filled(),
            bytes: prep.bytes() + grid.bytes(),
            build_s: t0.elapsed().as_secs_f64(),
            ..prep.stats()
        };
        Ok(Grid { prep, grid, stats })
    }

    /// Build statistics (entries = list entries over all voxels).
    pub fn stats(&self) -> &BuildStats {
        &self.stats
    }

    /// Voxels per axis.
    pub fn resolution(&self) -> u32 {
        self.grid.g
    }

    fn select(&self, p: DVec3, _lp: &LightPlane, s: &mut Scratch) {
        self.grid.gather(p, s, true);
    }

    /// Visible intervals of the light parameter s in [0, 1] seen from world point `x`
    /// (see `VisibleSet::visible`). `tested` counts the distinct triangles gathered from
    /// the light triangle's voxels.
    pub fn visible(&self, x: DVec3, out: &mut Vec<[f64; 2]>, c: &mut QueryCounters) {
        self.prep
            .visible(x, out, c, |p, lp, s| self.select(p, lp, s));
    }

    /// Candidate selection alone (scan-conversion and gathering): the number of
    /// candidates of world point `x` (0 on the axis).
    pub fn select_only(&self, x: DVec3) -> usize {
        self.prep.select_only(x, |p, lp, s| self.select(p, lp, s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn rp(rng: &mut Rng, s: f64) -> DVec3 {
        DVec3::new(rng.range(-s, s), rng.range(-s, s), rng.range(-s, s))
    }

    #[test]
    fn scan_conversion_matches_separating_axis_test() {
        let mut rng = Rng::new(5);
        let tris: Vec<[DVec3; 3]> = (0..20)
            .map(|_| {
                let c = rp(&mut rng, 2.0);
                [c + rp(&mut rng, 1.0), c + rp(&mut rng, 1.0), c]
            })
            .collect();
        for g in [1, 2, 5, 13] {
            let grid = VoxelGrid::build(&tris, g).unwrap();
            let gu = g as usize;
            for _ in 0..200 {
                let c = rp(&mut rng, 3.0);
                let s = [0.01, 0.3, 2.0][rng.below(3) as usize];
                let t = [
                    c + rp(&mut rng, s),
                    c + rp(&mut rng, s),
                    c + rp(&mut rng, s),
                ];
                let mut got = vec![false; gu * gu * gu];
                grid.voxelize(&t, |v| got[v] = true);
                for i in 0..gu {
                    for j in 0..gu {
                        for k in 0..gu {
                            let (bc, h) = grid.voxel_box(i, j, k);
                            let v = (i * gu + j) * gu + k;
                            // Every voxel SAT accepts is visited; every visited voxel is
                            // accepted by SAT on a box grown by 1e-6 of a voxel (the scan's
                            // widening is 1e-9 of a voxel plus rounding).
                            if triangle_box_overlap(&t, bc, h) {
                                assert!(got[v], "g={g} {t:?} misses voxel {i},{j},{k}");
                            }
                            if got[v] {
                                assert!(
                                    triangle_box_overlap(&t, bc, h * (1.0 + 1e-6)),
                                    "g={g} {t:?} extra voxel {i},{j},{k}"
                                );
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn sat_separates_and_accepts() {
        let t = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        ];
        let h = DVec3::splat(0.1);
        assert!(triangle_box_overlap(&t, DVec3::new(0.2, 0.2, 0.05), h));
        // Beyond the hypotenuse: only the edge-cross axis separates.
        assert!(!triangle_box_overlap(&t, DVec3::new(0.65, 0.65, 0.0), h));
        // Above the plane.
        assert!(!triangle_box_overlap(&t, DVec3::new(0.2, 0.2, 0.2), h));
    }
}
