//! Preconversion of polygons into trapezia (the paper's section 3.3.3) and their bounds.
//!
//! Frame: the light's (`visibility::frame`). A triangle is cut by the half-planes through the axis
//! and each of its vertices, so that between two consecutive vertex angles exactly two
//! edges bound each piece: the light plane at any theta inside meets the piece in one
//! segment between those two edges. The paper does not handle triangles that the light's
//! line passes through; here they are first fanned into sub-triangles around the point O
//! where the line meets them, each with O as a vertex on the axis (its "edge" is the single
//! point O), so that every piece spans less than pi in theta.
//!
//! Triangles in a plane that contains the axis (edge-on to the light) have no pieces: they
//! cast no shadow, by the convention of `visibility::axis`.

use glam::DVec3;
use std::f64::consts::TAU;

use crate::visibility::axis::{classify, cross2, seg_r2_min, AxisContact, Contact};
#[cfg(test)]
use crate::visibility::frame::phi_of;
use crate::visibility::frame::{haversine, theta_of, wrap};
use crate::visibility::LightPlane;

/// A trapezium (or triangle): the part of an occluder between two half-planes through the
/// axis, bounded by one pair of edges.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Piece {
    /// First bounding edge (a degenerate edge, a == b, is a point on the axis).
    pub e1: [DVec3; 2],
    /// Second bounding edge.
    pub e2: [DVec3; 2],
    /// theta range [lo, hi] within [0, 2 pi], hi - lo < pi.
    pub theta: [f64; 2],
    /// Index of the source triangle.
    pub tri: u32,
}

/// Pushes a piece with unwrapped theta range [lo, hi], split at theta = 0 / 2 pi.
///
/// `keep_empty`: the piece has a true angular width that rounding took away (a triangle
/// thinner than one ulp of theta, 4.4e-16 near 2 pi): it is kept with zero width, and the
/// exact edge-crossing test at query time decides what it hides. A piece that starts at a
/// theta rounded up to 2 pi is also stored at [2 pi, 2 pi], for receivers whose theta rounds
/// to 2 pi likewise.
fn push_piece(
    out: &mut Vec<Piece>,
    e1: [DVec3; 2],
    e2: [DVec3; 2],
    lo: f64,
    hi: f64,
    tri: u32,
    keep_empty: bool,
) {
    if !(hi > lo || (keep_empty && hi == lo)) {
        return;
    }
    let mut a = lo.rem_euclid(TAU);
    if a >= TAU || (a == 0.0 && lo != 0.0) {
        a = 0.0;
        out.push(Piece {
            e1,
            e2,
            theta: [TAU, TAU],
            tri,
        });
    }
    let b = a + (hi - lo);
    if b <= TAU {
        out.push(Piece {
            e1,
            e2,
            theta: [a, b],
            tri,
        });
    } else {
        out.push(Piece {
            e1,
            e2,
            theta: [a, TAU],
            tri,
        });
        out.push(Piece {
            e1,
            e2,
            theta: [0.0, b - TAU],
            tri,
        });
    }
}

/// A triangle with vertex `o` on the axis: one piece between the angles of the others.
fn fan_piece(out: &mut Vec<Piece>, o: DVec3, v1: DVec3, v2: DVec3, tri: u32) {
    let (t1, t2) = (theta_of(v1.x, v1.y), theta_of(v2.x, v2.y));
    if (v1.x == 0.0 && v1.y == 0.0) || (v2.x == 0.0 && v2.y == 0.0) {
        return;
    }
    let d = wrap(t2 - t1);
    let (lo, hi) = if d >= 0.0 { (t1, t1 + d) } else { (t1 + d, t1) };
    push_piece(out, [o, o], [v1, v2], lo, hi, tri, cross2(v1, v2) != 0.0);
}

/// Cuts triangle `t` (frame coordinates) into pieces; returns its axis contact.
pub fn decompose(t: &[DVec3; 3], tri: u32, out: &mut Vec<Piece>) -> AxisContact {
    let (contact, point) = classify(t);
    match (contact, point) {
        (AxisContact::EdgeOn, _) => {}
        (_, Some((o, k, kind))) => match kind {
            Contact::Vertex => fan_piece(out, o, t[(k + 1) % 3], t[(k + 2) % 3], tri),
            Contact::Inside => {
                for j in 0..3 {
                    fan_piece(out, o, t[j], t[(j + 1) % 3], tri);
                }
            }
            Contact::Edge => {
                fan_piece(out, o, t[(k + 1) % 3], t[(k + 2) % 3], tri);
                fan_piece(out, o, t[(k + 2) % 3], t[k], tri);
            }
        },
        _ => {
            // Angular order from the exact orientation of the projected vertices (the
            // triangle misses the axis, so it spans less than pi around it), not from the
            // rounded theta, which cannot order a triangle thinner than its ulp. A
            // three-element sorting network: no comparator consistency is assumed.
            let before = |a: DVec3, b: DVec3| cross2(a, b) > 0.0;
            let mut v = [t[0], t[1], t[2]];
            for (i, j) in [(0, 1), (1, 2), (0, 1)] {
                if before(v[j], v[i]) {
                    v.swap(i, j);
                }
            }
            let [lo, mid, hi] = v;
            let a0 = theta_of(lo.x, lo.y);
            // Unwrapped angles, made monotone (rounding may not agree with the exact order).
            let d1 = wrap(theta_of(mid.x, mid.y) - a0).max(0.0);
            let d2 = wrap(theta_of(hi.x, hi.y) - a0).max(d1);
            let (a1, a2) = (a0 + d1, a0 + d2);
            push_piece(
                out,
                [lo, mid],
                [lo, hi],
                a0,
                a1,
                tri,
                cross2(lo, mid) != 0.0,
            );
            push_piece(
                out,
                [mid, hi],
                [lo, hi],
                a1,
                a2,
                tri,
                cross2(mid, hi) != 0.0,
            );
        }
    }
    contact
}

/// Cuts segment `s` (frame coordinates; a mesh edge for `rob::events`) into pieces whose
/// two bounding edges are the segment itself, so that the light plane at any theta inside
/// a piece meets it in one point. A segment whose projection passes through the axis is cut
/// there into its two halves, each in one half-plane through the axis (zero width in
/// theta, kept: the exact crossing test at query time decides). A segment on the axis
/// itself has no piece: only an edge-on face (dropped) could hold it. Returns the contact
/// of the segment's line with the axis only as `AxisContact::None` (the events' own axis
/// cases are found from the faces).
pub fn decompose_segment(s: &[DVec3; 2], id: u32, out: &mut Vec<Piece>) -> AxisContact {
    let [u, v] = *s;
    let on = |p: DVec3| p.x == 0.0 && p.y == 0.0;
    let zero_width = |out: &mut Vec<Piece>, e: [DVec3; 2], off: DVec3| {
        let t = theta_of(off.x, off.y);
        push_piece(out, e, e, t, t, id, true);
    };
    match (on(u), on(v)) {
        (true, true) => {}
        (true, false) => zero_width(out, [u, v], v),
        (false, true) => zero_width(out, [u, v], u),
        (false, false) => {
            let c = cross2(u, v);
            if c != 0.0 {
                let (tu, tv) = (theta_of(u.x, u.y), theta_of(v.x, v.y));
                let d = wrap(tv - tu);
                let (lo, hi) = if d >= 0.0 { (tu, tu + d) } else { (tu + d, tu) };
                push_piece(out, [u, v], [u, v], lo, hi, id, true);
            } else if u.x * v.x + u.y * v.y > 0.0 {
                // Radial: one half-plane.
                zero_width(out, [u, v], u);
            } else {
                // Through the axis line: split where its projection meets the origin.
                let d = v - u;
                let t = (-(u.x * d.x + u.y * d.y) / (d.x * d.x + d.y * d.y)).clamp(0.0, 1.0);
                let o = DVec3::new(0.0, 0.0, u.z + t * d.z);
                zero_width(out, [u, o], u);
                zero_width(out, [o, v], v);
            }
        }
    }
    AxisContact::None
}

/// Bounds of a piece restricted to theta in [t0, t1]: r_min and the haversines
/// `hav(phi_max)` and `hav(psi_max)` (`(1 - cos) / 2`, see `visibility::frame`), exact up to
/// rounding (the caller rounds them outward).
///
/// The restricted region is the convex quadrilateral between the two edges and the two
/// half-planes; it holds no axis point in its interior, so each extremum lies on its
/// boundary (for phi: the level sets of phi are cones with apex at (0,0,1), and a plane
/// tangent to such a cone touches it along a whole ray, which reaches the boundary).
pub fn span_bounds(p: &Piece, t0: f64, t1: f64) -> (f64, f64, f64) {
    span_bounds_dir(p, [t0.cos(), t0.sin()], [t1.cos(), t1.sin()])
}

/// `span_bounds` with the directions `[cos t, sin t]` of the two theta limits given (the
/// buffer build tabulates those of the sector boundaries and computes a piece's own once).
pub fn span_bounds_dir(p: &Piece, d0: [f64; 2], d1: [f64; 2]) -> (f64, f64, f64) {
    let plane = |d: [f64; 2]| LightPlane {
        d2_p: 1.0,
        ex: d[0],
        ey: d[1],
        r_p: 1.0,
        z_p: 0.0,
    };
    let (l0, l1) = (plane(d0), plane(d1));
    if p.e1 == p.e2 {
        segment_bounds(p.e1, &l0, &l1)
    } else {
        quadrilateral_bounds(p, &l0, &l1)
    }
}

/// `span_bounds_dir` of a segment's piece (`decompose_segment`, both edges the segment
/// `e`) between the half-planes `l0` and `l1`: the quadrilateral's corners pair up (c1 =
/// c0, c3 = c2) and two of its sides are single points, which add their point's r^2 and
/// no critical point (`phi_critical` of a point is None). So `quadrilateral_bounds`'
/// result bit for bit, from the two corners in the same order and the two sides between
/// them: half the work.
fn segment_bounds(e: [DVec3; 2], l0: &LightPlane, l1: &LightPlane) -> (f64, f64, f64) {
    let (a, b) = (l0.edge_point(e[0], e[1]), l1.edge_point(e[0], e[1]));
    let mut phi = PhiArgMax::default();
    let mut psi = PhiArgMax::default();
    for x in [a, b] {
        phi.point(x);
        psi.point(mirror(x));
    }
    let r2_min = seg_r2_min(a, a)
        .min(seg_r2_min(a, b))
        .min(seg_r2_min(b, b))
        .min(seg_r2_min(b, a));
    for (x, y) in [(a, b), (b, a)] {
        phi.critical(x, y);
        psi.critical(mirror(x), mirror(y));
    }
    (r2_min.sqrt(), phi.hav(), psi.hav())
}

/// `span_bounds_dir` of any piece between the half-planes `l0` and `l1`.
fn quadrilateral_bounds(p: &Piece, l0: &LightPlane, l1: &LightPlane) -> (f64, f64, f64) {
    let c = [
        l0.edge_point(p.e1[0], p.e1[1]),
        l0.edge_point(p.e2[0], p.e2[1]),
        l1.edge_point(p.e2[0], p.e2[1]),
        l1.edge_point(p.e1[0], p.e1[1]),
    ];
    let mut r2_min = f64::INFINITY;
    let mut phi = PhiArgMax::default();
    let mut psi = PhiArgMax::default();
    // Each corner once, then each side's interior critical point.
    for &x in &c {
        phi.point(x);
        psi.point(mirror(x));
    }
    for k in 0..4 {
        let (a, b) = (c[k], c[(k + 1) % 4]);
        r2_min = r2_min.min(seg_r2_min(a, b));
        phi.critical(a, b);
        psi.critical(mirror(a), mirror(b));
    }
    // sqrt is correctly rounded and monotone: the root of the least square is the least root.
    (r2_min.sqrt(), phi.hav(), psi.hav())
}

/// The point of largest phi seen so far, compared through cos phi = (z - 1) / |X - T|
/// (smaller cosine, larger angle) so that only the winner pays for an atan2.
#[derive(Clone, Copy, Debug)]
struct PhiArgMax {
    cos: f64,
    r2: f64,
    dz: f64,
}

impl Default for PhiArgMax {
    fn default() -> Self {
        PhiArgMax {
            cos: f64::INFINITY,
            r2: 0.0,
            dz: 1.0,
        }
    }
}

impl PhiArgMax {
    /// Offers the point x. The apex itself (|X - T| = 0) has no angle and is skipped: the
    /// points around it on the same boundary carry the supremum.
    #[inline]
    fn point(&mut self, x: DVec3) {
        // Plain sqrt of the sum of squares (not hypot, slower: docs/performance-log.md,
        // "Smaller measurements behind code choices"): frame
        // coordinates are far from overflow, and a relative error of an ulp in the cosine
        // only reorders candidates whose angles agree to an ulp.
        let r2 = x.x * x.x + x.y * x.y;
        let dz = x.z - 1.0;
        let len = (r2 + dz * dz).sqrt();
        if len > 0.0 {
            let cos = dz / len;
            if cos < self.cos {
                *self = PhiArgMax { cos, r2, dz };
            }
        }
    }

    /// Offers the segment a-b: its ends and its one interior critical point (seg_phi_max).
    #[cfg(test)]
    fn segment(&mut self, a: DVec3, b: DVec3) {
        self.point(a);
        self.point(b);
        self.critical(a, b);
    }

    /// Offers the interior critical point of segment a-b, if it has one.
    #[inline]
    fn critical(&mut self, a: DVec3, b: DVec3) {
        if let Some(t) = phi_critical(a, b) {
            self.point(a + t * (b - a));
        }
    }

    /// phi of the best point, [0, pi]; 0 when no point was offered.
    #[cfg(test)]
    fn angle(&self) -> f64 {
        self.r2.sqrt().atan2(self.dz)
    }

    /// The haversine `(1 - cos phi) / 2` of the best point's phi; 0 when no point was
    /// offered.
    #[inline]
    fn hav(&self) -> f64 {
        if self.cos == f64::INFINITY {
            return 0.0;
        }
        haversine(self.r2, self.dz)
    }
}

/// The parameter in (0, 1) where d(cos phi)/dt = 0 along a-b, if any (see seg_phi_max).
#[inline]
fn phi_critical(a: DVec3, b: DVec3) -> Option<f64> {
    let v0 = a - DVec3::Z;
    let d = b - a;
    let (p, q, c, e, f) = (
        v0.z,
        d.z,
        v0.length_squared(),
        v0.dot(d),
        d.length_squared(),
    );
    let den = q * e - p * f;
    if den == 0.0 {
        return None;
    }
    let t = (p * e - q * c) / den;
    (t > 0.0 && t < 1.0).then_some(t)
}

#[inline]
fn mirror(p: DVec3) -> DVec3 {
    DVec3::new(p.x, p.y, -p.z)
}

/// Largest phi on segment a-b: at an end, or where d(cos phi)/dt = 0. With v(t) = a - T +
/// t (b - a), T = (0,0,1), cos phi = v_z / |v| = (p + q t) / sqrt(c + 2 e t + f t^2), whose
/// derivative vanishes at the single t = (p e - q c) / (q e - p f). The tests' oracle for
/// `PhiArgMax`, which compares cosines instead of angles.
#[cfg(test)]
fn seg_phi_max(a: DVec3, b: DVec3) -> f64 {
    let phi = |x: DVec3| phi_of(x.x.hypot(x.y), x.z);
    let m = phi(a).max(phi(b));
    match phi_critical(a, b) {
        Some(t) => m.max(phi(a + t * (b - a))),
        None => m,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn v(x: f64, y: f64, z: f64) -> DVec3 {
        DVec3::new(x, y, z)
    }

    /// A point of the cube [-3, 3]^3, coordinates drawn in x, y, z order.
    fn rand_point(rng: &mut Rng) -> DVec3 {
        let x = rng.range(-3.0, 3.0);
        let y = rng.range(-3.0, 3.0);
        v(x, y, rng.range(-3.0, 3.0))
    }

    #[test]
    fn a_segments_bounds_are_its_quadrilaterals_bit_for_bit() {
        let mut rng = Rng::new(41);
        let plane = |rng: &mut Rng| {
            let t = rng.next_f64() * TAU;
            LightPlane {
                d2_p: 1.0,
                ex: t.cos(),
                ey: t.sin(),
                r_p: 1.0,
                z_p: 0.0,
            }
        };
        for k in 0..20_000 {
            let (u, mut v) = (rand_point(&mut rng), rand_point(&mut rng));
            if k % 5 == 0 {
                // Through the axis, and along it.
                v = DVec3::new(-u.x, -u.y, v.z);
            }
            let (l0, l1) = (plane(&mut rng), plane(&mut rng));
            let p = Piece {
                e1: [u, v],
                e2: [u, v],
                theta: [0.0, 1.0],
                tri: 0,
            };
            let (a, b) = (
                segment_bounds([u, v], &l0, &l1),
                quadrilateral_bounds(&p, &l0, &l1),
            );
            assert_eq!(
                [a.0.to_bits(), a.1.to_bits(), a.2.to_bits()],
                [b.0.to_bits(), b.1.to_bits(), b.2.to_bits()],
                "{u} {v}"
            );
        }
    }

    #[test]
    fn arg_max_agrees_with_seg_phi_max() {
        let mut rng = Rng::new(12);
        for _ in 0..500 {
            let (a, b) = (rand_point(&mut rng), rand_point(&mut rng));
            let mut am = PhiArgMax::default();
            am.segment(a, b);
            // The same points compared through cosines instead of angles: equal to a few ulps.
            assert!((am.angle() - seg_phi_max(a, b)).abs() < 1e-14);
        }
    }

    #[test]
    fn seg_phi_max_matches_dense_sampling() {
        let mut rng = Rng::new(11);
        for _ in 0..500 {
            let (a, b) = (rand_point(&mut rng), rand_point(&mut rng));
            let m = seg_phi_max(a, b);
            let mut dense: f64 = 0.0;
            for i in 0..=2000 {
                let x = a + (i as f64 / 2000.0) * (b - a);
                dense = dense.max(phi_of(x.x.hypot(x.y), x.z));
            }
            // The exact maximum is at least every sample, up to rounding (1e-12).
            assert!(m >= dense - 1e-12, "{a} {b}: {m} < {dense}");
            // And dense sampling at 1/2000 of the segment comes within ~1e-3 of it.
            assert!(m - dense < 5e-3, "{a} {b}: {m} vs {dense}");
        }
    }

    #[test]
    fn pierced_triangle_becomes_three_fan_pieces() {
        let t = [v(1.0, -1.0, 0.5), v(0.0, 1.0, 0.5), v(-1.0, -1.0, 0.5)];
        let mut out = vec![];
        assert_eq!(decompose(&t, 0, &mut out), AxisContact::At(0.5));
        // One of the three fan triangles crosses theta = 0 and is split in two.
        assert_eq!(out.len(), 4, "{out:?}");
        let total: f64 = out.iter().map(|p| p.theta[1] - p.theta[0]).sum();
        assert!((total - TAU).abs() < 1e-12, "{total}");
    }

    #[test]
    fn edge_on_triangle_has_no_pieces() {
        let t = [v(1.0, 1.0, 0.0), v(2.0, 2.0, 1.0), v(-1.0, -1.0, 3.0)];
        let mut out = vec![];
        assert_eq!(decompose(&t, 0, &mut out), AxisContact::EdgeOn);
        assert!(out.is_empty());
    }

    #[test]
    fn ordinary_triangle_two_pieces_covering_its_angle() {
        let t = [v(2.0, 0.1, 0.0), v(1.0, 1.0, 1.0), v(0.5, 2.0, -1.0)];
        let mut out = vec![];
        assert_eq!(decompose(&t, 0, &mut out), AxisContact::None);
        assert_eq!(out.len(), 2);
        let lo = theta_of(2.0, 0.1);
        let hi = theta_of(0.5, 2.0);
        assert!((out[0].theta[0] - lo).abs() < 1e-15 && (out[1].theta[1] - hi).abs() < 1e-15);
    }
}
