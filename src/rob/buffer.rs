//! The ray-oriented buffer: cylindrical scan-conversion (seed section 3.3.4, Fig. 3.9) and
//! the shadowing algorithm (section 3.3.5, Fig. 3.10).
//!
//! Frame and angles: frame.rs. The buffer has n sectors (theta) x m bands (phi/psi); cell
//! (i, j) lists the spans (piece restricted to sector i) that may reach section (i, j),
//! each with its bounds r_min, theta_min, theta_max, phi_max, psi_max stored as f32 rounded
//! outward, sorted by r_min. A query at P reads its one cell, walks the list while
//! r_min < r_P, applies the five formulas, and clips the light against each surviving
//! span's edge pair.

use std::f64::consts::TAU;
use std::time::Instant;

use glam::DVec3;
use rayon::prelude::*;

use super::clip::{subtract, subtract_within, LightPlane};
use super::frame::{band_of, bands_of_span, sector_of, Cyl, LightFrame};
use super::occluders::Occluders;
use super::pieces::{decompose, span_bounds, AxisContact, Piece};
use crate::light::LinearLight;

/// Buffer resolution and options.
#[derive(Clone, Debug, PartialEq)]
pub struct RobOptions {
    /// Number of sectors n (theta), >= 1.
    pub sectors: u32,
    /// Number of bands m (phi/psi), >= 1.
    pub bands: u32,
    /// Back-face culling of closed meshes, applied only where `Occluders::cullable` says
    /// it is valid.
    pub cull: bool,
    /// Points that must lie outside a closed mesh for it to be culled (the eye).
    pub outside: Vec<DVec3>,
}

impl Default for RobOptions {
    fn default() -> Self {
        RobOptions {
            sectors: 720,
            bands: 50,
            cull: false,
            outside: vec![],
        }
    }
}

/// What building the buffer took.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BuildStats {
    /// Triangles offered.
    pub triangles: usize,
    /// Triangles removed by back-face culling.
    pub culled: usize,
    /// Triangles edge-on to the light (no shadow by convention).
    pub edge_on: usize,
    /// Trapezia and triangles after the cut at vertex angles and theta = 0.
    pub pieces: usize,
    /// Spans (pieces restricted to one sector).
    pub spans: usize,
    /// Entries stored over all cells (a span in each band it may reach).
    pub entries: usize,
    /// Cells with at least one entry.
    pub cells_filled: usize,
    /// Bytes held by the buffer (cells, entries, pieces).
    pub bytes: usize,
    /// Wall time of the build, seconds.
    pub build_s: f64,
}

/// Per-query counters, summed over receivers by the caller.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct QueryCounters {
    /// Receivers queried.
    pub receivers: u64,
    /// Span entries read (r_min < r_P).
    pub tested: u64,
    /// Entries that passed the five formulas.
    pub passed: u64,
    /// Entries whose projection actually hid part of the still visible light.
    pub hid: u64,
}

impl std::ops::AddAssign for QueryCounters {
    fn add_assign(&mut self, o: Self) {
        self.receivers += o.receivers;
        self.tested += o.tested;
        self.passed += o.passed;
        self.hid += o.hid;
    }
}

/// Rounds down to f32, then one more ulp: the f64 value itself carries a few ulps of
/// rounding, which the extra f32 ulp (2^-24 relative) more than covers.
#[inline]
pub(crate) fn f32_down(x: f64) -> f32 {
    let f = x as f32;
    let f = if f as f64 > x { f.next_down() } else { f };
    f.next_down()
}

/// Rounds up to f32, then one more ulp (see f32_down).
#[inline]
pub(crate) fn f32_up(x: f64) -> f32 {
    let f = x as f32;
    let f = if (f as f64) < x { f.next_up() } else { f };
    f.next_up()
}

/// The ray-oriented buffer of one light.
#[derive(Debug)]
pub struct Rob {
    frame: LightFrame,
    n: u32,
    m: u32,
    /// Entries of cell c are cell_start[c]..cell_start[c + 1].
    cell_start: Vec<u32>,
    r_min: Vec<f32>,
    th_min: Vec<f32>,
    th_max: Vec<f32>,
    phi_max: Vec<f32>,
    psi_max: Vec<f32>,
    piece: Vec<u32>,
    pieces: Vec<Piece>,
    /// Heights where the axis line meets an occluder, for receivers on the axis.
    axis_hits: Vec<f64>,
    stats: BuildStats,
}

/// One stored entry before it is placed in its cell.
#[derive(Clone, Copy)]
struct Entry {
    cell: u32,
    r_min: f32,
    th: [f32; 2],
    phi_max: f32,
    psi_max: f32,
    piece: u32,
}

/// Angular widening of a sector's theta range when a span is clipped to it, so that a
/// query whose theta rounds across the sector boundary still finds its spans valid.
const SECTOR_PAD: f64 = 1e-12;

impl Rob {
    /// Builds the buffer of `light` over `occ`.
    pub fn build(light: &LinearLight, occ: &Occluders, opts: &RobOptions) -> Rob {
        let start = Instant::now();
        let (n, m) = (opts.sectors.max(1), opts.bands.max(1));
        let frame = LightFrame::new(light);
        let cull = opts.cull.then(|| occ.cullable(light, &opts.outside));
        let (tris, _src, culled) = occ.in_frame(&frame, light, cull.as_deref());

        // Cylindrical scan-conversion, in parallel over fixed chunks of triangles so that
        // piece numbering (and so the output) does not depend on the thread count.
        const CHUNK: usize = 4096;
        struct Part {
            pieces: Vec<Piece>,
            entries: Vec<Entry>,
            axis: Vec<f64>,
            edge_on: usize,
            spans: usize,
        }
        let parts: Vec<Part> = tris
            .par_chunks(CHUNK)
            .enumerate()
            .map(|(ci, chunk)| {
                let mut part = Part {
                    pieces: Vec::with_capacity(chunk.len() * 2),
                    entries: Vec::new(),
                    axis: Vec::new(),
                    edge_on: 0,
                    spans: 0,
                };
                for (k, t) in chunk.iter().enumerate() {
                    match decompose(t, (ci * CHUNK + k) as u32, &mut part.pieces) {
                        AxisContact::EdgeOn => part.edge_on += 1,
                        AxisContact::At(z) => part.axis.push(z),
                        AxisContact::None => {}
                    }
                }
                for (pi, p) in part.pieces.iter().enumerate() {
                    let [a, b] = p.theta;
                    let (i0, i1) = (sector_of(a, n), sector_of(b, n));
                    for i in i0..=i1 {
                        let lo = (TAU * i as f64 / n as f64 - SECTOR_PAD).max(a);
                        let hi = (TAU * (i + 1) as f64 / n as f64 + SECTOR_PAD).min(b);
                        if hi < lo {
                            continue;
                        }
                        part.spans += 1;
                        let (r_min, phi_max, psi_max) = span_bounds(p, lo, hi);
                        let phi_up = f32_up(phi_max);
                        let psi_up = f32_up(psi_max);
                        let (b0, b1) = bands_of_span(phi_up as f64, psi_up as f64, m);
                        let e = Entry {
                            cell: 0,
                            r_min: f32_down(r_min).max(0.0),
                            th: [f32_down(lo), f32_up(hi)],
                            phi_max: phi_up,
                            psi_max: psi_up,
                            piece: pi as u32,
                        };
                        for j in b0..=b1 {
                            part.entries.push(Entry {
                                cell: i * m + j,
                                ..e
                            });
                        }
                    }
                }
                part
            })
            .collect();

        // Concatenate in chunk order, renumbering pieces.
        let mut pieces = Vec::with_capacity(parts.iter().map(|p| p.pieces.len()).sum());
        let mut counts = vec![0u32; (n * m) as usize + 1];
        let mut axis_hits = Vec::new();
        let (mut edge_on, mut spans) = (0, 0);
        for p in &parts {
            for e in &p.entries {
                counts[e.cell as usize + 1] += 1;
            }
        }
        for c in 1..counts.len() {
            counts[c] += counts[c - 1];
        }
        let total = counts[(n * m) as usize] as usize;
        let cell_start = counts.clone();
        let mut fill = counts;
        let mut slots: Vec<Entry> = Vec::with_capacity(total);
        // SAFETY-free scatter: place into a vector of default entries.
        slots.resize(
            total,
            Entry {
                cell: 0,
                r_min: 0.0,
                th: [0.0; 2],
                phi_max: 0.0,
                psi_max: 0.0,
                piece: 0,
            },
        );
        for p in parts {
            let base = pieces.len() as u32;
            for e in &p.entries {
                let at = fill[e.cell as usize] as usize;
                fill[e.cell as usize] += 1;
                slots[at] = Entry {
                    piece: e.piece + base,
                    ..*e
                };
            }
            pieces.extend_from_slice(&p.pieces);
            axis_hits.extend_from_slice(&p.axis);
            edge_on += p.edge_on;
            spans += p.spans;
        }
        // Sort each cell by r_min (ties by piece, for determinism).
        let mut cells: Vec<&mut [Entry]> = Vec::with_capacity((n * m) as usize);
        let mut rest = slots.as_mut_slice();
        for c in 0..(n * m) as usize {
            let len = (cell_start[c + 1] - cell_start[c]) as usize;
            let (head, tail) = rest.split_at_mut(len);
            cells.push(head);
            rest = tail;
        }
        let cells_filled = cells.iter().filter(|c| !c.is_empty()).count();
        cells.par_iter_mut().for_each(|c| {
            c.sort_unstable_by(|x, y| x.r_min.total_cmp(&y.r_min).then(x.piece.cmp(&y.piece)))
        });

        let mut rob = Rob {
            frame,
            n,
            m,
            cell_start,
            r_min: slots.iter().map(|e| e.r_min).collect(),
            th_min: slots.iter().map(|e| e.th[0]).collect(),
            th_max: slots.iter().map(|e| e.th[1]).collect(),
            phi_max: slots.iter().map(|e| e.phi_max).collect(),
            psi_max: slots.iter().map(|e| e.psi_max).collect(),
            piece: slots.iter().map(|e| e.piece).collect(),
            pieces,
            axis_hits,
            stats: BuildStats::default(),
        };
        rob.stats = BuildStats {
            triangles: occ.len(),
            culled,
            edge_on,
            pieces: rob.pieces.len(),
            spans,
            entries: total,
            cells_filled,
            bytes: rob.bytes(),
            build_s: start.elapsed().as_secs_f64(),
        };
        rob
    }

    fn bytes(&self) -> usize {
        self.cell_start.len() * 4
            + self.r_min.len() * (5 * 4 + 4)
            + self.pieces.len() * std::mem::size_of::<Piece>()
            + self.axis_hits.len() * 8
    }

    /// Build statistics.
    pub fn stats(&self) -> &BuildStats {
        &self.stats
    }

    /// The light's frame.
    pub fn frame(&self) -> &LightFrame {
        &self.frame
    }

    /// Visible intervals of the light parameter s in [0, 1] (from a to b) seen from world
    /// point `x`, written into `out` (cleared first; sorted, disjoint). Allocates nothing
    /// once `out` has grown to the largest interval count seen.
    pub fn visible(&self, x: DVec3, out: &mut Vec<[f64; 2]>, counters: &mut QueryCounters) {
        let p = self.frame.to_frame(x);
        visible_in_frame(self, p, out, counters);
        to_light_parameter(out);
    }
}

/// Frame z intervals to light parameter s = (z + 1) / 2.
pub(crate) fn to_light_parameter(v: &mut [[f64; 2]]) {
    for iv in v.iter_mut() {
        *iv = [0.5 * (iv[0] + 1.0), 0.5 * (iv[1] + 1.0)];
    }
}

/// The receiver on the light's axis: the light is seen end-on, and an occluder crossing the
/// axis between the receiver and the light hides all of the light beyond the crossing.
pub(crate) fn visible_on_axis(
    z_p: f64,
    axis_hits: impl Iterator<Item = f64>,
    out: &mut Vec<[f64; 2]>,
) {
    out.clear();
    out.push([-1.0, 1.0]);
    if z_p.abs() <= 1.0 {
        // On the light itself: no meaningful shadow; the closed form gives 0 there.
        return;
    }
    for z in axis_hits {
        if out.is_empty() {
            break;
        }
        if z_p > 1.0 && z < z_p {
            subtract(out, -1.0, z.min(1.0));
        } else if z_p < -1.0 && z > z_p {
            subtract(out, z.max(-1.0), 1.0);
        }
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
    let cyl = Cyl::of(p);
    let cell = (sector_of(cyl.theta, rob.n) * rob.m + band_of(cyl.phi, rob.m)) as usize;
    let (s, e) = (
        rob.cell_start[cell] as usize,
        rob.cell_start[cell + 1] as usize,
    );
    let (theta, phi, psi) = (cyl.theta as f32, cyl.phi, cyl.psi);
    let r_p = cyl.r;
    for k in s..e {
        // Formula (1): sorted by r_min, so nothing further on can shadow P.
        if rob.r_min[k] as f64 >= r_p {
            break;
        }
        c.tested += 1;
        // Formulas (2)-(5). theta is compared in f32 against outward-rounded bounds, which
        // only admits more candidates; the exact test is the edge-pair crossing below.
        if !(rob.th_min[k] <= theta
            && theta <= rob.th_max[k]
            && phi <= rob.phi_max[k] as f64
            && psi <= rob.psi_max[k] as f64)
        {
            continue;
        }
        c.passed += 1;
        let pc = &rob.pieces[rob.piece[k] as usize];
        if let Some([lo, hi]) = clip_piece(&lp, pc) {
            if subtract_within(out, lo, hi, lp.sliver()) > 0.0 {
                c.hid += 1;
                if out.is_empty() {
                    return;
                }
            }
        }
    }
}

/// The light interval hidden by piece `pc` from the receiver of `lp`: the light plane must
/// cross both bounding edges (exact sign test, so a candidate admitted by the rounded
/// theta bounds but outside the piece hides nothing).
#[inline]
pub(crate) fn clip_piece(lp: &LightPlane, pc: &Piece) -> Option<[f64; 2]> {
    let q = |e: &[DVec3; 2]| -> Option<[f64; 2]> {
        let (da, db) = (lp.delta(e[0]), lp.delta(e[1]));
        if (da > 0.0 && db > 0.0) || (da < 0.0 && db < 0.0) {
            return None;
        }
        Some(lp.in_plane(lp.edge_point(e[0], e[1])))
    };
    let q0 = q(&pc.e1)?;
    let q1 = q(&pc.e2)?;
    lp.hidden(q0, q1)
}
