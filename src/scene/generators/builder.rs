//! Building a generated mesh: geometry in f64 while it is made ([`Builder`]), closed
//! hexahedra, and circles swept along a path of sections (surfaces of revolution, tubes),
//! with their triangle and vertex counts known before anything is allocated so that the
//! limit on triangles is checked first.

use std::f64::consts::TAU;

use glam::DVec3;

use super::DEFAULT_ALBEDO;
use crate::scene::Mesh;

/// Geometry in f64 while it is built.
pub(super) struct Builder {
    pos: Vec<DVec3>,
    nrm: Option<Vec<DVec3>>,
    idx: Vec<[u32; 3]>,
}

pub(super) type Built = (Builder, bool);

impl Builder {
    pub(super) fn new(smooth: bool, vertices: usize, triangles: usize) -> Self {
        Builder {
            pos: Vec::with_capacity(vertices),
            nrm: smooth.then(|| Vec::with_capacity(vertices)),
            idx: Vec::with_capacity(triangles),
        }
    }

    #[inline]
    pub(super) fn vertex(&mut self, p: DVec3, n: DVec3) -> u32 {
        let i = self.pos.len() as u32;
        self.pos.push(p);
        if let Some(nrm) = &mut self.nrm {
            nrm.push(n.normalize_or(DVec3::Z));
        }
        i
    }

    #[inline]
    pub(super) fn tri(&mut self, a: u32, b: u32, c: u32) {
        self.idx.push([a, b, c]);
    }

    /// Quad a b c d (counter-clockwise seen from its front) as two triangles.
    #[inline]
    pub(super) fn quad(&mut self, a: u32, b: u32, c: u32, d: u32) {
        self.idx.push([a, b, c]);
        self.idx.push([a, c, d]);
    }

    pub(super) fn scale(&mut self, k: f64) {
        for p in &mut self.pos {
            *p *= k;
        }
    }

    /// Converts to the f32 mesh, checking what f32 could break: finite coordinates and
    /// triangles of non-zero area.
    pub(super) fn finish(self, kind: &str, closed: bool) -> Result<Mesh, String> {
        let positions: Vec<[f32; 3]> = self
            .pos
            .iter()
            .map(|p| [p.x as f32, p.y as f32, p.z as f32])
            .collect();
        if let Some(p) = positions.iter().find(|p| !p.iter().all(|x| x.is_finite())) {
            return Err(format!(
                "a vertex is not finite in f32 ({p:?}): the parameters are too large"
            ));
        }
        for (i, t) in self.idx.iter().enumerate() {
            let [a, b, c] = t.map(|k| {
                let p = positions[k as usize];
                DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
            });
            if (b - a).cross(c - a) == DVec3::ZERO {
                return Err(format!(
                    "triangle {i} has zero area in f32: the sizes are too small for f32 \
                     (relative to the coordinates' magnitude)"
                ));
            }
        }
        let normals = self.nrm.map(|n| {
            n.iter()
                .map(|v| [v.x as f32, v.y as f32, v.z as f32])
                .collect()
        });
        let mesh = Mesh {
            name: kind.to_string(),
            positions,
            normals,
            indices: self.idx,
            albedo: DEFAULT_ALBEDO,
            closed,
            ..Default::default()
        };
        debug_assert!(
            mesh.triangle_count() > 50_000 || mesh.is_closed_manifold() == closed,
            "generator `{kind}`: closed flag disagrees with is_closed_manifold"
        );
        Ok(mesh)
    }
}

/// Box corner order: corner `i` takes the max of x when bit 0 is set, of y for bit 1, of z
/// for bit 2. Faces as quads, counter-clockwise seen from outside.
pub(super) const HEXA_FACES: [[usize; 4]; 6] = [
    [0, 4, 6, 2], // -x
    [1, 3, 7, 5], // +x
    [0, 1, 5, 4], // -y
    [2, 6, 7, 3], // +y
    [0, 2, 3, 1], // -z
    [4, 5, 7, 6], // +z
];

/// Adds a closed hexahedron (12 triangles) from 8 corners in box order (see
/// [`HEXA_FACES`]); a mirrored corner set is reordered so that the faces point outward.
pub(super) fn hexa(b: &mut Builder, mut c: [DVec3; 8]) {
    let det = (c[1] - c[0]).dot((c[2] - c[0]).cross(c[4] - c[0]));
    if det < 0.0 {
        c = std::array::from_fn(|i| c[i ^ 1]);
    }
    let base = b.pos.len() as u32;
    for p in c {
        b.vertex(p, DVec3::Z);
    }
    for f in HEXA_FACES {
        let [p, q, r, s] = f.map(|k| base + k as u32);
        b.quad(p, q, r, s);
    }
}

pub(super) fn box_corners(lo: DVec3, hi: DVec3) -> [DVec3; 8] {
    std::array::from_fn(|i| {
        DVec3::new(
            if i & 1 != 0 { hi.x } else { lo.x },
            if i & 2 != 0 { hi.y } else { lo.y },
            if i & 4 != 0 { hi.z } else { lo.z },
        )
    })
}

/// One cross-section of a swept surface: a circle of radius `r` about `c` in the plane
/// spanned by `n` and `b`, with `t` = `n` x `b` the direction of travel. The vertex normal
/// is `nr` * radial + `nt` * `t`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Section {
    pub(super) c: DVec3,
    pub(super) n: DVec3,
    pub(super) b: DVec3,
    pub(super) t: DVec3,
    pub(super) r: f64,
    pub(super) nr: f64,
    pub(super) nt: f64,
}

impl Section {
    /// A section perpendicular to z (for surfaces of revolution about z).
    pub(super) fn about_z(c: DVec3, r: f64, nr: f64, nt: f64) -> Self {
        Section {
            c,
            n: DVec3::X,
            b: DVec3::Y,
            t: DVec3::Z,
            r,
            nr,
            nt,
        }
    }

    /// A section perpendicular to x, travelling along +x (`n` = y, `b` = z), with a
    /// purely radial normal: a cylinder-like loft along x (the airplane's fuselage and
    /// nacelles).
    pub(super) fn along_x(c: DVec3, r: f64) -> Self {
        Section {
            c,
            n: DVec3::Y,
            b: DVec3::Z,
            t: DVec3::X,
            r,
            nr: 1.0,
            nt: 0.0,
        }
    }
}

/// How a swept surface ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum End {
    /// The end section is a single point (its radius is ignored), joined by a fan.
    Pole,
    /// A flat cap (fan plus a narrow annulus, so that it can shade flat).
    Cap,
    /// Left open.
    Open,
}

/// Radius of a cap's inner ring, relative to the section's.
pub(super) const CAP_RING: f64 = 0.99;

/// Triangles made by [`sweep`].
pub(super) fn sweep_triangles(sections: usize, q: usize, start: End, end: End) -> u64 {
    let poles = (start == End::Pole) as usize + (end == End::Pole) as usize;
    let rings = sections.saturating_sub(poles) as u64;
    let q = q as u64;
    let mut n = 2 * q * rings.saturating_sub(1);
    for e in [start, end] {
        n += match e {
            End::Pole => q,
            End::Cap => 3 * q,
            End::Open => 0,
        };
    }
    n
}

/// Vertices made by [`sweep`].
pub(super) fn sweep_vertices(sections: usize, q: usize, start: End, end: End) -> usize {
    let mut n = sections * q;
    for e in [start, end] {
        match e {
            End::Pole => n = n + 1 - q,
            End::Cap => n += q + 1,
            End::Open => {}
        }
    }
    n
}

/// Sweeps a circle with `q` divisions through `secs`, consecutive sections forming bands of
/// quads. Outward (counter-clockwise from outside) when the surface lies to the right of
/// its direction of travel, seen with the section's `n` x `b` = `t`: e.g. a profile going
/// up the outside of a solid of revolution about z, or a tube travelling along `t`.
/// Requires at least one ring section besides the poles.
pub(super) fn sweep(b: &mut Builder, secs: &[Section], q: usize, start: End, end: End) {
    let trig: Vec<(f64, f64)> = (0..q)
        .map(|j| {
            let a = TAU * j as f64 / q as f64;
            (a.cos(), a.sin())
        })
        .collect();
    let first = usize::from(start == End::Pole);
    let last = secs.len() - usize::from(end == End::Pole);
    debug_assert!(last > first);
    let at = |base: u32, j: usize| base + (j % q) as u32;
    let mut prev: Option<u32> = None;
    let mut first_ring = 0;
    for s in &secs[first..last] {
        let base = b.pos.len() as u32;
        for &(c, sn) in &trig {
            let radial = s.n * c + s.b * sn;
            b.vertex(s.c + radial * s.r, radial * s.nr + s.t * s.nt);
        }
        match prev {
            Some(p) => {
                for j in 0..q {
                    b.quad(at(p, j), at(p, j + 1), at(base, j + 1), at(base, j));
                }
            }
            None => first_ring = base,
        }
        prev = Some(base);
    }
    let last_ring = prev.expect("a ring section");
    for (e, ring, s, forward) in [
        (start, first_ring, secs[0], false),
        (end, last_ring, secs[secs.len() - 1], true),
    ] {
        let outward = if forward { s.t } else { -s.t };
        match e {
            End::Open => {}
            End::Pole => {
                let nt = if s.nt != 0.0 { s.nt.signum() } else { 1.0 };
                let p = b.vertex(s.c, s.t * nt);
                for j in 0..q {
                    if forward {
                        b.tri(at(ring, j), at(ring, j + 1), p);
                    } else {
                        b.tri(p, at(ring, j + 1), at(ring, j));
                    }
                }
            }
            End::Cap => {
                let inner = b.pos.len() as u32;
                for &(c, sn) in &trig {
                    let radial = s.n * c + s.b * sn;
                    b.vertex(s.c + radial * (s.r * CAP_RING), outward);
                }
                let center = b.vertex(s.c, outward);
                for j in 0..q {
                    let (o0, o1) = (at(ring, j), at(ring, j + 1));
                    let (i0, i1) = (at(inner, j), at(inner, j + 1));
                    if forward {
                        b.quad(o0, o1, i1, i0);
                        b.tri(center, i0, i1);
                    } else {
                        b.quad(o0, i0, i1, o1);
                        b.tri(center, i1, i0);
                    }
                }
            }
        }
    }
}
