//! Querying the ray-oriented buffer: the shadowing algorithm of the paper's section 3.3.5
//! (Fig. 3.10).
//!
//! A receiver P is mapped into the light's frame, to (r_P, theta_P, z_P) and the haversines
//! of phi_P and psi_P (`visibility::frame::Cyl`); it reads its one cell (`cells::cell_index`)
//! and walks the cell's list, sorted by r_min, while r_min < r_P. Each entry that passes the
//! five formulas (section 3.3.2; `Formulas`, the one place they are written) has its piece
//! clipped against P's light plane (`clip_piece`), and the hidden part of the light is
//! removed from the visible set (`visibility::intervals`); the walk stops once the light is
//! fully hidden. A receiver on the axis (r_P = 0) reads no cell: the axis crossings answer
//! it (`visibility::axis::visible_on_axis`). Results are in the light parameter s in [0, 1].

use glam::DVec3;

use super::cells::{cell_index, Rob};
use super::pieces::Piece;
use crate::visibility::axis::visible_on_axis;
use crate::visibility::frame::{to_light_parameter, Cyl};
use crate::visibility::intervals::subtract_within;
use crate::visibility::{LightPlane, QueryCounters};

impl Rob {
    /// Visible intervals of the light parameter s in [0, 1] (from a to b) seen from world
    /// point `x`, written into `out` (cleared first; sorted, disjoint). Allocates nothing
    /// once `out` has grown to the largest interval count seen.
    pub fn visible(&self, x: DVec3, out: &mut Vec<[f64; 2]>, counters: &mut QueryCounters) {
        let p = self.frame.to_frame(x);
        visible_in_frame(self, p, out, counters);
        to_light_parameter(out);
    }

    /// `visible` for the next of a run of neighbouring receivers (adjacent pixels):
    /// `hint` holds the pieces that hid part of the light from the previous receiver of
    /// the run (empty at its start), and is replaced by this receiver's. Those pieces are
    /// clipped first: where they hide the whole light again (a receiver deep in umbra),
    /// the walk of the cell is skipped.
    ///
    /// Exact: clipping a piece is exact whatever the piece (`clip_piece` tests the light
    /// plane against its bounding edges, and `LightPlane::hidden` clips to the receiver's
    /// light triangle), so a hinted piece hides only what it really hides; and when the
    /// hint does not hide everything, the whole walk follows, as in `visible`. The visible
    /// set is then the light less the same union of hidden intervals, removed in another
    /// order: equal up to the sliver threshold's rounding (the tests hold it to brute
    /// force at 1e-9, as `visible`). The counters count the hinted clips as passed.
    pub fn visible_coherent(
        &self,
        x: DVec3,
        out: &mut Vec<[f64; 2]>,
        counters: &mut QueryCounters,
        hint: &mut Vec<u32>,
    ) {
        let p = self.frame.to_frame(x);
        let Some(lp) = LightPlane::of(p) else {
            hint.clear();
            visible_in_frame(self, p, out, counters);
            to_light_parameter(out);
            return;
        };
        counters.receivers += 1;
        out.clear();
        out.push([-1.0, 1.0]);
        let sliver = lp.sliver();
        // The hint's pieces that hide something here become the next hint; the rest go.
        let mut kept = 0;
        for k in 0..hint.len() {
            let piece = hint[k];
            counters.passed += 1;
            if let Some([lo, hi]) = clip_piece(&lp, self.pieces.get(piece)) {
                counters.clipped += 1;
                if subtract_within(out, lo, hi, sliver) > 0.0 {
                    counters.hid += 1;
                    hint[kept] = piece;
                    kept += 1;
                    if out.is_empty() {
                        hint.truncate(kept);
                        to_light_parameter(out);
                        return;
                    }
                }
            }
        }
        hint.truncate(kept);
        let hinted = kept;
        let cyl = Cyl::with_r(p, lp.r_p);
        let mut tested = 0u64;
        self.for_each_candidate(&cyl, &mut tested, |piece| {
            // Already removed: clipping it again would remove nothing.
            if hint[..hinted].contains(&piece) {
                return true;
            }
            counters.passed += 1;
            let pc = self.pieces.get(piece);
            if let Some([lo, hi]) = clip_piece(&lp, pc) {
                counters.clipped += 1;
                if subtract_within(out, lo, hi, sliver) > 0.0 {
                    counters.hid += 1;
                    hint.push(piece);
                    return !out.is_empty();
                }
            }
            true
        });
        counters.tested += tested;
        to_light_parameter(out);
    }
}

impl Rob {
    /// Walks the cell of a receiver with cylindrical coordinates `cyl` (r > 0) while
    /// r_min < r_P (formula (1): the list is sorted by r_min), counting the entries read in
    /// `tested`, and calls `f` on the piece of each entry that passes formulas (2)-(5)
    /// (`Formulas`); `f` returns false to stop the walk.
    #[inline]
    pub(super) fn for_each_candidate(
        &self,
        cyl: &Cyl,
        tested: &mut u64,
        mut f: impl FnMut(u32) -> bool,
    ) {
        // A point of a sector this range does not hold has no cell here (the caller
        // queries only points of the range, see `SpanPlan::sector_of`).
        let Some(cell) = (cell_index(cyl.theta, cyl.hav_phi, self.n, self.m) as usize)
            .checked_sub(self.first_cell())
        else {
            return;
        };
        if cell + 1 >= self.cell_start.len() {
            return;
        }
        let (s, e) = (
            self.cell_start[cell] as usize,
            self.cell_start[cell + 1] as usize,
        );
        let c = &self.cells;
        let q = Formulas::of(cyl);
        // Sixteen entries at a time, branch-free, into bit masks (a fixed-length loop the
        // compiler unrolls and vectorises); then the survivors in order. Formula (1) is
        // part of the mask, and since the cell is sorted by r_min the walk ends after the
        // first block whose last entry fails it: a linear walk of the prefix, which for the
        // few dozen entries a query reads costs less than a binary search's dependent
        // cache misses.
        const LANES: usize = 16;
        let block = |i: usize, n: usize| -> (u32, u32) {
            let mut inside = 0u32;
            let mut mask = 0u32;
            if n == LANES {
                let lane = |v: &[f32]| -> [f32; LANES] {
                    v[i..i + LANES].try_into().unwrap_or([0.0; LANES])
                };
                let (r0, t0, t1, p1, s1) = (
                    lane(&c.r_min),
                    lane(&c.th_min),
                    lane(&c.th_max),
                    lane(&c.hav_phi_max),
                    lane(&c.hav_psi_max),
                );
                for j in 0..LANES {
                    let (near, pass) = q.test(r0[j], t0[j], t1[j], p1[j], s1[j]);
                    inside |= (near as u32) << j;
                    mask |= (pass as u32) << j;
                }
            } else {
                // The same test entry by entry for a cell's short last block (padding it
                // into a full block measured slower: docs/performance-log.md, "Levers on the
                // shipped scenes").
                for j in 0..n {
                    let k = i + j;
                    let (near, pass) = q.test(
                        c.r_min[k],
                        c.th_min[k],
                        c.th_max[k],
                        c.hav_phi_max[k],
                        c.hav_psi_max[k],
                    );
                    inside |= (near as u32) << j;
                    mask |= (pass as u32) << j;
                }
            }
            (inside, mask)
        };
        let mut i = s;
        while i < e {
            let n = (e - i).min(LANES);
            let (inside, mut mask) = block(i, n);
            let near = inside.count_ones();
            *tested += near as u64;
            while mask != 0 {
                let j = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                if !f(c.piece[i + j]) {
                    return;
                }
            }
            if (near as usize) < n {
                return;
            }
            i += n;
        }
    }

    /// Candidate selection alone, for timing (`penumbra compare` splits query time into
    /// selection and clipping): the same walk of x's cell as `visible` (formula (1) ends
    /// it, formulas (2)-(5) filter it), counting the entries that pass, with no clipping.
    /// It walks the whole list, whereas `visible` stops once the light is fully hidden, so
    /// in umbra it does at least the selection work of the real query. Returns the count,
    /// which equals `QueryCounters::passed` of a `visible` call that never ends early.
    pub fn select_only(&self, x: DVec3) -> usize {
        let p = self.frame.to_frame(x);
        let Some(lp) = LightPlane::of(p) else {
            return self.axis_hits.len();
        };
        let cyl = Cyl::with_r(p, lp.r_p);
        let mut passed = 0;
        self.for_each_candidate(&cyl, &mut 0, |_| {
            passed += 1;
            true
        });
        passed
    }
}

fn visible_in_frame(rob: &Rob, p: DVec3, out: &mut Vec<[f64; 2]>, c: &mut QueryCounters) {
    c.receivers += 1;
    let Some(lp) = LightPlane::of(p) else {
        visible_on_axis(p.z, rob.axis_hits.iter().copied(), out);
        return;
    };
    out.clear();
    out.push([-1.0, 1.0]);
    let cyl = Cyl::with_r(p, lp.r_p);
    let mut tested = 0u64;
    rob.for_each_candidate(&cyl, &mut tested, |piece| {
        c.passed += 1;
        let pc = rob.pieces.get(piece);
        if let Some([lo, hi]) = clip_piece(&lp, pc) {
            c.clipped += 1;
            if subtract_within(out, lo, hi, lp.sliver()) > 0.0 {
                c.hid += 1;
                // Stop once the whole light is hidden.
                return !out.is_empty();
            }
        }
        true
    });
    c.tested += tested;
}

/// The light interval hidden by piece `pc` from the receiver of `lp`: the light plane must
/// cross both bounding edges (exact sign test, so a candidate admitted by the rounded
/// theta bounds but outside the piece hides nothing).
#[inline]
fn clip_piece(lp: &LightPlane, pc: &Piece) -> Option<[f64; 2]> {
    let q = |e: &[DVec3; 2]| -> Option<[f64; 2]> {
        let (da, db) = (lp.delta(e[0]), lp.delta(e[1]));
        if (da > 0.0 && db > 0.0) || (da < 0.0 && db < 0.0) {
            return None;
        }
        Some(lp.in_plane(lp.edge_point_with(e[0], e[1], da, db)))
    };
    let q0 = q(&pc.e1)?;
    let q1 = q(&pc.e2)?;
    lp.hidden(q0, q1)
}

/// The five formulas of the paper's section 3.3.2 for one receiver P, in f32: an entry can shadow
/// P only if (1) r_min < r_P, (2) phi_P <= phi_max, (3) psi_P <= psi_max, (4) theta_min <=
/// theta_P and (5) theta_P <= theta_max. phi and psi are compared through their haversines,
/// which order as the angles do (`visibility::frame`) and are what the entries store.
#[derive(Clone, Copy, Debug)]
struct Formulas {
    /// The smallest f32 >= r_P.
    r_up: f32,
    /// theta_P, rounded to the nearest f32.
    theta: f32,
    /// hav(phi_P), rounded to the nearest f32.
    hav_phi: f32,
    /// hav(psi_P), rounded to the nearest f32.
    hav_psi: f32,
}

impl Formulas {
    /// The receiver's side of the formulas.
    #[inline]
    fn of(cyl: &Cyl) -> Formulas {
        // Formula (1), r_min < r_P, in f32 without loss: with r_up the smallest f32 >= r_P,
        // an f32 r_min is < r_P exactly when it is < r_up (the f32 below r_up is < r_P).
        let r_up = {
            let f = cyl.r as f32;
            if (f as f64) < cyl.r {
                f.next_up()
            } else {
                f
            }
        };
        // Formulas (2)-(5) in f32: rounding to the nearest f32 is monotone, so for a bound b
        // exactly representable in f32, x <= b in f64 implies x rounded to f32 <= b: no
        // candidate the f64 test accepts is lost; a few within half an f32 ulp of a bound
        // are admitted in addition, like those the outward rounding admits, and the exact
        // test (the edge-pair crossing of clip_piece) discards them.
        Formulas {
            r_up,
            theta: cyl.theta as f32,
            hav_phi: cyl.hav_phi as f32,
            hav_psi: cyl.hav_psi as f32,
        }
    }

    /// For an entry with these bounds: (formula (1), all five formulas). The walk reads on
    /// while the first holds; the entry is a candidate when the second does. Branch-free,
    /// so that a block of entries vectorises.
    #[inline(always)]
    fn test(
        &self,
        r_min: f32,
        th_min: f32,
        th_max: f32,
        hav_phi_max: f32,
        hav_psi_max: f32,
    ) -> (bool, bool) {
        let near = r_min < self.r_up;
        let ok = (th_min <= self.theta)
            & (self.theta <= th_max)
            & (self.hav_phi <= hav_phi_max)
            & (self.hav_psi <= hav_psi_max);
        (near, near & ok)
    }
}
