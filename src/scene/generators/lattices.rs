//! The arrays of closed boxes of the paper's pictures: `grid` (the lattice of bars of
//! Picture 3.4) and `blocks` (the random columns of Picture 3.3).

use glam::DVec3;
use serde::Deserialize;

use super::builder::{box_corners, hexa, Builder, Built};
use super::{count, finite, positive, triangle_limit};
use crate::rng::Rng;

/// `grid`: the square lattice of bars of the paper's Picture 3.4, centred on the z axis.
/// `cells` + 1 bars run along x and as many along y, each a closed box (12 triangles), so
/// 24 (`cells` + 1) triangles, 216 by default; closed (a union of closed boxes), flat.
/// Bars along x span z in [`z`, `z` + `thickness`]; bars along y are inset vertically by
/// 1 % of min(`bar_width`, `thickness`) on both sides, and all bars overhang the lattice by
/// that amount past the outermost bars, so no two bars have coplanar overlapping faces.
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GridParams {
    /// Distance between the outermost bar center lines, scene units, > 0. Default 1.5.
    pub size: f64,
    /// Cells per side, 1 ..= 100000 (and 24 (cells + 1) <= 20 million). Default 8.
    pub cells: i64,
    /// Width of a bar, scene units, > 0 and < `size` / `cells`. Default 0.03.
    pub bar_width: f64,
    /// Vertical thickness of a bar, scene units, > 0. Default 0.03.
    pub thickness: f64,
    /// Height of the bars' bottom faces. Default 1.3 (above a default teapot).
    pub z: f64,
}

impl Default for GridParams {
    fn default() -> Self {
        GridParams {
            size: 1.5,
            cells: 8,
            bar_width: 0.03,
            thickness: 0.03,
            z: 1.3,
        }
    }
}

/// `blocks`: Picture 3.3's square blocks randomly pulled up or pushed down: an `n` x `n`
/// array of square columns, centred on the z axis, standing on z = 0, each a closed box with
/// a height drawn uniformly from [`min_height`, `max_height`] by `rng::Rng::new(seed)` (row
/// by row, x fastest). 12 n^2 triangles (1200 by default; n = 300 gives 1.08 million);
/// closed (a union of closed boxes), flat. With `gap = 0` neighbouring columns touch along
/// coplanar faces (their vertices stay separate).
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BlocksParams {
    /// Columns per side, 1 ..= 1290 (12 n^2 <= 20 million). Default 10.
    pub n: i64,
    /// Side of a column's square footprint, scene units, > 0. Default 0.1.
    pub cell: f64,
    /// Gap between neighbouring columns, scene units, >= 0. Default 0.0.
    pub gap: f64,
    /// Lowest column height, scene units, > 0. Default 0.05.
    pub min_height: f64,
    /// Highest column height, scene units, >= `min_height`. Default 0.25.
    pub max_height: f64,
    /// Seed of the heights (any integer; the same seed gives the same mesh). Default 1.
    pub seed: i64,
}

impl Default for BlocksParams {
    fn default() -> Self {
        BlocksParams {
            n: 10,
            cell: 0.1,
            gap: 0.0,
            min_height: 0.05,
            max_height: 0.25,
            seed: 1,
        }
    }
}

pub(super) fn grid(p: &GridParams) -> Result<Built, String> {
    let size = positive("size", p.size)?;
    let cells = count("cells", p.cells, 1, 100_000)?;
    let w = positive("bar_width", p.bar_width)?;
    let t = positive("thickness", p.thickness)?;
    let z = finite("z", p.z)?;
    let pitch = size / cells as f64;
    if w >= pitch {
        return Err(format!(
            "`bar_width` ({w}) must be less than `size` / `cells` ({pitch}), or the bars merge"
        ));
    }
    let bars = 2 * (cells + 1);
    let tris = 12 * bars as u64;
    triangle_limit("`cells`", tris)?;
    let d = 0.01 * w.min(t);
    let half = size / 2.0;
    let reach = half + w / 2.0 + d;
    let mut b = Builder::new(false, 8 * bars, tris as usize);
    for k in 0..=cells {
        let y = -half + pitch * k as f64;
        hexa(
            &mut b,
            box_corners(
                DVec3::new(-reach, y - w / 2.0, z),
                DVec3::new(reach, y + w / 2.0, z + t),
            ),
        );
    }
    for k in 0..=cells {
        let x = -half + pitch * k as f64;
        hexa(
            &mut b,
            box_corners(
                DVec3::new(x - w / 2.0, -reach, z + d),
                DVec3::new(x + w / 2.0, reach, z + t - d),
            ),
        );
    }
    Ok((b, true))
}

pub(super) fn blocks(p: &BlocksParams) -> Result<Built, String> {
    let n = count("n", p.n, 1, 100_000)?;
    let cell = positive("cell", p.cell)?;
    let gap = finite("gap", p.gap)?;
    if gap < 0.0 {
        return Err(format!("`gap` must be >= 0 (got {gap})"));
    }
    let h0 = positive("min_height", p.min_height)?;
    let h1 = finite("max_height", p.max_height)?;
    if h1 < h0 {
        return Err(format!(
            "`max_height` ({h1}) must be >= `min_height` ({h0})"
        ));
    }
    let tris = 12 * (n as u64) * (n as u64);
    triangle_limit("`n`", tris)?;
    let pitch = cell + gap;
    let start = -(n as f64 * cell + (n - 1) as f64 * gap) / 2.0;
    let mut rng = Rng::new(p.seed as u64);
    let mut b = Builder::new(false, 8 * n * n, tris as usize);
    for j in 0..n {
        let y = start + pitch * j as f64;
        for i in 0..n {
            let x = start + pitch * i as f64;
            let h = rng.range(h0, h1);
            hexa(
                &mut b,
                box_corners(DVec3::new(x, y, 0.0), DVec3::new(x + cell, y + cell, h)),
            );
        }
    }
    Ok((b, true))
}
