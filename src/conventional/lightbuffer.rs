//! The light buffer of Poulin and Amanatides (1990) for a linear light, as the paper uses it
//! in section 3.2: n sectors (infinite wedges 2 pi i / n <= theta < 2 pi (i + 1) / n around
//! the light's axis, `visibility::frame::sector_of`), each listing the triangles whose
//! theta range overlaps it.
//!
//! Frame: the light's (light centre at the origin, axis +z, half-length 1), f64; angles in
//! radians, distances in frame units.
//!
//! Why a sector suffices: a receiver P off the axis sees the light through its light
//! triangle, which lies in the half-plane theta = theta_P. A triangle that meets that
//! half-plane away from the axis has theta_P in its theta range; one that meets the axis
//! line is listed in every sector. So the receiver's sector lists every triangle that can
//! hide any of the light.
//!
//! A fair optimisation, the argument of the paper's formula (1): every point of P's light
//! triangle is at distance <= r_P from the axis, and only P itself reaches r_P, whose
//! image on the light is a single point. A triangle whose closest point to the axis is at
//! r_min >= r_P therefore hides nothing, and since each list is sorted by r_min, the
//! candidates of P are a prefix of its sector's list, found by binary search.

use std::f64::consts::{PI, TAU};
use std::time::Instant;

use glam::DVec3;
use rayon::prelude::*;

use super::{bucket, check_sectors, FrameTriangles, ResolutionError, Scratch};
use crate::light::LinearLight;
use crate::visibility::axis::{axis_contact, seg_r_min, AxisContact};
use crate::visibility::frame::{sector_of, theta_of, wrap};
use crate::visibility::{BuildStats, LightPlane, Occluders, QueryCounters};

/// Widening of a triangle's theta range (radians) before it is mapped to sectors, so that
/// the rounding of atan2 (a few ulps of 2 pi, ~1e-15) can never drop the receiver's
/// sector. A wider pad only lists a triangle in one more sector now and then.
const SECTOR_PAD: f64 = 1e-9;

/// Triangles whose unwrapped theta span comes within this of pi are listed everywhere:
/// the span of a triangle that misses the axis is < pi exactly, but near pi the wrap of
/// rounded vertex angles could pick the wrong side of the circle.
const NEAR_PI: f64 = 1e-6;

/// Relative downward rounding of r_min: `seg_r_min` is a few f64 operations (~1e-15
/// relative), so 1e-12 keeps the stored value below the exact one.
const R_DOWN: f64 = 1e-12;

/// Sector lists sorted by r_min (shared with `Combined`).
#[derive(Debug)]
pub(crate) struct SectorLists {
    n: u32,
    /// Entries of sector s are start[s]..start[s + 1].
    start: Vec<u32>,
    tri: Vec<u32>,
    r_min: Vec<f64>,
}

/// One chunk's (sector, triangle) pairs and the r_min of each of its triangles.
type ChunkLists = (Vec<(u32, u32)>, Vec<f64>);

/// Which sectors a triangle's theta range overlaps.
enum Span {
    All,
    /// First sector (may be negative or >= n: taken modulo n) and last, inclusive.
    Range(i64, i64),
}

/// The sector span and the (rounded-down) distance from the axis of triangle `t`.
fn bounds(t: &[DVec3; 3], n: u32) -> (Span, f64) {
    if let AxisContact::At(_) = axis_contact(t) {
        return (Span::All, 0.0);
    }
    let r_min = seg_r_min(t[0], t[1])
        .min(seg_r_min(t[1], t[2]))
        .min(seg_r_min(t[2], t[0]))
        * (1.0 - R_DOWN);
    // Unwrapped around the first vertex, as the buffer's cut into trapezia does: the projection misses the
    // origin, so its angular extent is that of its vertices and is < pi.
    let th0 = theta_of(t[0].x, t[0].y);
    let d1 = wrap(theta_of(t[1].x, t[1].y) - th0);
    let d2 = wrap(theta_of(t[2].x, t[2].y) - th0);
    let lo = th0 + d1.min(d2).min(0.0);
    let hi = th0 + d1.max(d2).max(0.0);
    if !(hi - lo < PI - NEAR_PI) {
        return (Span::All, r_min);
    }
    let k = n as f64 / TAU;
    let i0 = ((lo - SECTOR_PAD) * k).floor() as i64;
    let i1 = ((hi + SECTOR_PAD) * k).floor() as i64;
    if i1 - i0 + 1 >= n as i64 {
        (Span::All, r_min)
    } else {
        (Span::Range(i0, i1), r_min)
    }
}

impl SectorLists {
    pub fn build(tris: &[[DVec3; 3]], n: u32) -> Result<SectorLists, ResolutionError> {
        // Fixed chunks, concatenated in order: the lists do not depend on the thread count.
        const CHUNK: usize = 4096;
        let per: Vec<ChunkLists> = tris
            .par_chunks(CHUNK)
            .enumerate()
            .map(|(ci, chunk)| {
                let mut pairs = Vec::with_capacity(chunk.len() * 2);
                let mut rs = Vec::with_capacity(chunk.len());
                for (k, t) in chunk.iter().enumerate() {
                    let id = (ci * CHUNK + k) as u32;
                    let (span, r) = bounds(t, n);
                    rs.push(r);
                    match span {
                        Span::All => pairs.extend((0..n).map(|s| (s, id))),
                        Span::Range(i0, i1) => {
                            pairs.extend((i0..=i1).map(|i| (i.rem_euclid(n as i64) as u32, id)))
                        }
                    }
                }
                (pairs, rs)
            })
            .collect();
        let r_tri: Vec<f64> = per.iter().flat_map(|p| p.1.iter().copied()).collect();
        let parts: Vec<Vec<(u32, u32)>> = per.into_iter().map(|p| p.0).collect();
        let (start, mut tri) = bucket(n as usize, &parts)?;
        let mut lists: Vec<&mut [u32]> = Vec::with_capacity(n as usize);
        let mut rest = tri.as_mut_slice();
        for s in 0..n as usize {
            let (head, tail) = rest.split_at_mut((start[s + 1] - start[s]) as usize);
            lists.push(head);
            rest = tail;
        }
        // Ties by triangle index, for determinism.
        lists.par_iter_mut().for_each(|l| {
            l.sort_unstable_by(|&a, &b| {
                r_tri[a as usize]
                    .total_cmp(&r_tri[b as usize])
                    .then(a.cmp(&b))
            })
        });
        let r_min = tri.iter().map(|&t| r_tri[t as usize]).collect();
        Ok(SectorLists {
            n,
            start,
            tri,
            r_min,
        })
    }

    /// The candidates of a receiver at angle theta and distance r_p: its sector's list up
    /// to the first r_min >= r_p.
    #[inline]
    pub fn prefix(&self, theta: f64, r_p: f64) -> &[u32] {
        let s = sector_of(theta, self.n) as usize;
        let (a, b) = (self.start[s] as usize, self.start[s + 1] as usize);
        let k = self.r_min[a..b].partition_point(|&r| r < r_p);
        &self.tri[a..a + k]
    }

    pub fn sectors(&self) -> u32 {
        self.n
    }

    pub fn entries(&self) -> usize {
        self.tri.len()
    }

    pub fn filled(&self) -> usize {
        self.start.windows(2).filter(|w| w[1] > w[0]).count()
    }

    pub fn bytes(&self) -> usize {
        self.start.len() * 4 + self.tri.len() * (4 + 8)
    }
}

/// The light buffer: sectors only, lists sorted by r_min.
#[derive(Debug)]
pub struct LightBuffer {
    prep: FrameTriangles,
    lists: SectorLists,
    stats: BuildStats,
}

impl LightBuffer {
    /// Builds the light buffer of `light` over `occ` with `sectors` sectors (1..=65536).
    pub fn build(
        light: &LinearLight,
        occ: &Occluders,
        sectors: u32,
    ) -> Result<LightBuffer, ResolutionError> {
        let t0 = Instant::now();
        let n = check_sectors(sectors)?;
        let prep = FrameTriangles::new(light, occ);
        let lists = SectorLists::build(&prep.tris, n)?;
        let stats = BuildStats {
            entries: lists.entries(),
            cells_filled: lists.filled(),
            bytes: prep.bytes() + lists.bytes(),
            build_s: t0.elapsed().as_secs_f64(),
            ..prep.stats()
        };
        Ok(LightBuffer { prep, lists, stats })
    }

    /// Build statistics (entries = list entries over all sectors).
    pub fn stats(&self) -> &BuildStats {
        &self.stats
    }

    /// Number of sectors.
    pub fn sectors(&self) -> u32 {
        self.lists.n
    }

    fn select(&self, p: DVec3, lp: &LightPlane, s: &mut Scratch) {
        let ids = self.lists.prefix(theta_of(p.x, p.y), lp.r_p);
        s.cand.extend_from_slice(ids);
    }

    /// Visible intervals of the light parameter s in [0, 1] seen from world point `x`
    /// (see `VisibleSet::visible`). `tested` counts the candidates (the sector's list up
    /// to r_min >= r_P), `passed` those the clipper found hiding a positive length, `hid`
    /// those that removed part of the still visible light.
    pub fn visible(&self, x: DVec3, out: &mut Vec<[f64; 2]>, c: &mut QueryCounters) {
        self.prep
            .visible(x, out, c, |p, lp, s| self.select(p, lp, s));
    }

    /// Candidate selection alone: the number of candidates of world point `x` (0 on the
    /// axis, where the axis crossings answer without a selection).
    pub fn select_only(&self, x: DVec3) -> usize {
        self.prep.select_only(x, |p, lp, s| self.select(p, lp, s))
    }
}
