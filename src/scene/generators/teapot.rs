//! The `teapot`: a body of revolution from the Utah teapot's symmetric patches, with a
//! spout and a handle swept as tubes along Bezier paths, each part closed.

use glam::{DVec2, DVec3};
use serde::Deserialize;

use super::builder::{sweep, sweep_triangles, sweep_vertices, Builder, Built, End, Section};
use super::{positive, triangle_limit};

/// `teapot`: a Utah-teapot-like pot standing on z = 0 with smooth normals, made of up to
/// three closed parts that interpenetrate (no CSG): the body, a surface of revolution of
/// the Utah teapot's profile curves (bottom, belly, shoulder, rim, a groove, the lid and
/// its knob; single pole vertices with triangle fans at the bottom and the knob), closed
/// by construction; the spout, a tapering tube swept along a curved path; and the handle,
/// a tube swept along a C-shaped path. The tube ends are capped (hidden inside the body at
/// the roots). The spout points along +x, the handle along -x.
///
/// Triangles: 5424 at `detail` = 1 (body 3456, spout 1104, handle 864); they grow as
/// `detail`^2 (about 1.1 million at `detail` = 14). Closed.
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TeapotParams {
    /// Overall height (bottom to top of the knob), scene units, > 0. Default 1.0; the
    /// belly's radius is then 0.635.
    pub scale: f64,
    /// Tessellation density, (0, 64]: divisions around and along every part scale
    /// linearly with it. Default 1.0.
    pub detail: f64,
    /// Include the spout. Default true.
    pub spout: bool,
    /// Include the handle. Default true.
    pub handle: bool,
}

impl Default for TeapotParams {
    fn default() -> Self {
        TeapotParams {
            scale: 1.0,
            detail: 1.0,
            spout: true,
            handle: true,
        }
    }
}

/// Piece of the teapot body's profile, in the (r, z) half plane, Utah teapot units
/// (height 3.15).
enum Piece {
    /// Cubic Bezier with its base number of intervals.
    Bezier([[f64; 2]; 4], usize),
    /// Straight segment with its base number of intervals.
    Line([f64; 2], [f64; 2], usize),
}

impl Piece {
    fn intervals(&self) -> usize {
        match self {
            Piece::Bezier(_, n) | Piece::Line(_, _, n) => *n,
        }
    }

    /// Point and derivative at parameter `t` in [0, 1].
    fn eval(&self, t: f64) -> (DVec2, DVec2) {
        match self {
            Piece::Bezier(p, _) => bezier(p, t),
            Piece::Line(a, b, _) => {
                let (a, b) = (DVec2::from_array(*a), DVec2::from_array(*b));
                (a + (b - a) * t, b - a)
            }
        }
    }
}

/// The profile, from the bottom pole up the outside, over the rim, down into the groove
/// around the lid and over the lid to the knob's pole. The Bezier control points are the
/// Utah teapot's (Newell's) rotationally symmetric patches; the straight piece closes the
/// gap between the rim and the lid.
const TEAPOT_PROFILE: &[Piece] = &[
    Piece::Bezier([[0.0, 0.0], [1.425, 0.0], [1.5, 0.075], [1.5, 0.15]], 5),
    Piece::Bezier([[1.5, 0.15], [1.5, 0.225], [2.0, 0.45], [2.0, 0.9]], 6),
    Piece::Bezier([[2.0, 0.9], [2.0, 1.35], [1.75, 1.875], [1.5, 2.4]], 8),
    Piece::Bezier(
        [[1.5, 2.4], [1.4375, 2.53125], [1.3375, 2.53125], [1.4, 2.4]],
        4,
    ),
    Piece::Line([1.4, 2.4], [1.3, 2.4], 1),
    Piece::Bezier([[1.3, 2.4], [1.3, 2.55], [0.4, 2.55], [0.2, 2.7]], 6),
    Piece::Bezier([[0.2, 2.7], [0.0, 2.85], [0.8, 3.15], [0.0, 3.15]], 7),
];

const TEAPOT_HEIGHT: f64 = 3.15;

/// Spout center line (x, z) and radii at its root and tip, Utah units.
const SPOUT_PATH: [[f64; 2]; 4] = [[1.55, 0.75], [2.55, 0.8], [2.55, 1.8], [3.1, 2.35]];
const SPOUT_RADII: [f64; 2] = [0.38, 0.13];
/// Handle center line (x, z) and radius, Utah units.
const HANDLE_PATH: [[f64; 2]; 4] = [[-1.4, 2.05], [-2.9, 2.3], [-3.0, 0.75], [-1.6, 0.65]];
const HANDLE_RADIUS: f64 = 0.13;

fn bezier(p: &[[f64; 2]; 4], t: f64) -> (DVec2, DVec2) {
    let [a, b, c, d] = p.map(DVec2::from_array);
    let s = 1.0 - t;
    let pos = a * (s * s * s) + b * (3.0 * s * s * t) + c * (3.0 * s * t * t) + d * (t * t * t);
    let der = (b - a) * (3.0 * s * s) + (c - b) * (6.0 * s * t) + (d - c) * (3.0 * t * t);
    (pos, der)
}

fn scaled(base: usize, detail: f64) -> usize {
    ((base as f64 * detail).round() as usize).max(1)
}

/// Samples the body profile: points (r, z) and outward unit normals (nr, nz). Where two
/// pieces meet at a crease, the two one-sided normals are averaged.
fn teapot_profile(detail: f64) -> Vec<(DVec2, DVec2)> {
    let mut out: Vec<(DVec2, DVec2)> = Vec::new();
    let normal = |tangent: DVec2| DVec2::new(tangent.y, -tangent.x).normalize_or(DVec2::Y);
    for piece in TEAPOT_PROFILE {
        let n = scaled(piece.intervals(), detail);
        for k in 0..=n {
            let (pos, der) = piece.eval(k as f64 / n as f64);
            let nrm = normal(der);
            if k == 0 {
                if let Some(last) = out.last_mut() {
                    last.1 = (last.1 + nrm).normalize_or(nrm);
                    continue;
                }
            }
            out.push((pos, nrm));
        }
    }
    out
}

/// Sections of a tube along a planar (x, z) Bezier path with linearly varying radius.
fn tube_sections(path: &[[f64; 2]; 4], r0: f64, r1: f64, k: usize) -> Vec<Section> {
    (0..=k)
        .map(|i| {
            let t = i as f64 / k as f64;
            let (pos, der) = bezier(path, t);
            let tan = DVec3::new(der.x, 0.0, der.y);
            let speed = tan.length();
            let tan = tan / speed;
            let bn = DVec3::Y;
            let n = bn.cross(tan);
            // d r / d s, tilting the normal back on a widening tube.
            let slope = (r1 - r0) / speed;
            let len = (1.0 + slope * slope).sqrt();
            Section {
                c: DVec3::new(pos.x, 0.0, pos.y),
                n,
                b: bn,
                t: tan,
                r: r0 + (r1 - r0) * t,
                nr: 1.0 / len,
                nt: -slope / len,
            }
        })
        .collect()
}

pub(super) fn teapot(p: &TeapotParams) -> Result<Built, String> {
    let scale = positive("scale", p.scale)?;
    let detail = positive("detail", p.detail)?;
    if detail > 64.0 {
        return Err(format!("`detail` must be at most 64 (got {detail})"));
    }
    let body_q = scaled(48, detail).max(3);
    let profile = teapot_profile(detail);
    let body: Vec<Section> = profile
        .iter()
        .map(|&(rz, n)| Section::about_z(DVec3::new(0.0, 0.0, rz.y), rz.x, n.x, n.y))
        .collect();
    let mut parts: Vec<(Vec<Section>, usize, End)> = vec![(body, body_q, End::Pole)];
    if p.spout {
        let secs = tube_sections(
            &SPOUT_PATH,
            SPOUT_RADII[0],
            SPOUT_RADII[1],
            scaled(20, detail),
        );
        parts.push((secs, scaled(24, detail).max(3), End::Cap));
    }
    if p.handle {
        let secs = tube_sections(
            &HANDLE_PATH,
            HANDLE_RADIUS,
            HANDLE_RADIUS,
            scaled(24, detail),
        );
        parts.push((secs, scaled(16, detail).max(3), End::Cap));
    }
    let tris: u64 = parts
        .iter()
        .map(|(s, q, e)| sweep_triangles(s.len(), *q, *e, *e))
        .sum();
    triangle_limit("`detail`", tris)?;
    let verts = parts
        .iter()
        .map(|(s, q, e)| sweep_vertices(s.len(), *q, *e, *e))
        .sum();
    let mut b = Builder::new(true, verts, tris as usize);
    for (secs, q, e) in &parts {
        sweep(&mut b, secs, *q, *e, *e);
    }
    b.scale(scale / TEAPOT_HEIGHT);
    Ok((b, true))
}
