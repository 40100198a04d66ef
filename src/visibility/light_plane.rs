//! The light plane of a receiver and the light clip of one occluding segment (the paper's
//! sections 3.1 and 3.3.5, "calculate intersection ... project the intersection onto the
//! linear light"): the part of the light that one segment hides from a receiver.
//!
//! Everything is in the light's frame (`frame`): light from z = -1 to z = +1 on the axis.
//! A receiver P at (r_P, theta_P, z_P) sees the light through its light triangle (P and the
//! two light ends), which lies in the half-plane theta = theta_P. An occluder meets that
//! half-plane in a segment; the segment's part inside the light triangle, projected from P
//! onto the axis, is the hidden part of the light. In-plane coordinates are
//! `(rho, z)`: rho the signed distance from the axis towards P's side.

use glam::DVec3;

use super::intervals::SLIVER;

/// The plane of a receiver's light triangle.
#[derive(Clone, Copy, Debug)]
pub struct LightPlane {
    /// Unit radial direction towards P (frame x, y).
    pub ex: f64,
    /// See `ex`.
    pub ey: f64,
    /// Receiver distance from the axis, > 0.
    pub r_p: f64,
    /// Receiver height.
    pub z_p: f64,
    /// r_P^2 + z_P^2, the squared distance from the light's centre (for the thresholds).
    pub d2_p: f64,
}

impl LightPlane {
    /// The light plane of frame point `p`; None on the axis (r = 0), where the plane is
    /// undefined.
    #[inline]
    pub fn of(p: DVec3) -> Option<LightPlane> {
        let r_p = p.x.hypot(p.y);
        (r_p > 0.0).then(|| LightPlane {
            ex: p.x / r_p,
            ey: p.y / r_p,
            r_p,
            z_p: p.z,
            d2_p: r_p * r_p + p.z * p.z,
        })
    }

    /// The sliver threshold for this receiver: `SLIVER` times its distance from the light's
    /// centre in frame units (at least 1). Frame coordinates carry rounding relative to
    /// their size, and a receiver D half-lengths away sees occluders whose coordinates are
    /// ~D: the gap that rounding leaves between two triangles sharing an edge grows like D
    /// (measured: 2.3e-10 of the light at D = 4e6, where a fixed 1e-13 let light leak
    /// through a closed square under a light 1e-6 long).
    #[inline]
    pub fn sliver(&self) -> f64 {
        SLIVER * self.d2_p.sqrt().max(1.0)
    }

    /// Signed distance of a frame point from the plane containing the axis and P.
    #[inline]
    pub fn delta(&self, x: DVec3) -> f64 {
        x.y * self.ex - x.x * self.ey
    }

    /// (rho, z) of a frame point (projected into the plane).
    #[inline]
    pub fn in_plane(&self, x: DVec3) -> [f64; 2] {
        [x.x * self.ex + x.y * self.ey, x.z]
    }

    /// Where the edge a-b meets the plane, clamped to the edge. An edge lying in the plane,
    /// or a degenerate edge (a point on the axis), gives `a`.
    #[inline]
    pub fn edge_point(&self, a: DVec3, b: DVec3) -> DVec3 {
        self.edge_point_with(a, b, self.delta(a), self.delta(b))
    }

    /// `edge_point` with the ends' signed distances already known.
    #[inline]
    pub fn edge_point_with(&self, a: DVec3, b: DVec3, da: f64, db: f64) -> DVec3 {
        let den = da - db;
        if den == 0.0 {
            return a;
        }
        let t = (da / den).clamp(0.0, 1.0);
        a + t * (b - a)
    }

    /// The light-parameter interval [z_lo, z_hi] (frame z, within [-1, 1]) hidden by the
    /// in-plane segment q0-q1, or None when it hides nothing of positive length.
    ///
    /// The segment is clipped (Liang-Barsky) to the closed light triangle: rho >= 0,
    /// `f_lo = (z - z_P) r_P + (1 + z_P)(r_P - rho) >= 0` (projection at or above -1) and
    /// `f_hi = (1 - z_P)(r_P - rho) - (z - z_P) r_P >= 0` (at or below +1); f_lo + f_hi =
    /// 2 (r_P - rho), so the two also bound rho <= r_P. The clipped ends project from P to
    /// `z* = z_P + (z - z_P) r_P / (r_P - rho)`, monotone along a segment that does not
    /// pass through P. An end at P itself (r_P - rho <= 0) means the segment lies on a line
    /// through P, whose image is one point: nothing hidden.
    #[inline(always)]
    pub fn hidden(&self, q0: [f64; 2], q1: [f64; 2]) -> Option<[f64; 2]> {
        let (r_p, z_p) = (self.r_p, self.z_p);
        // A segment on a line through P projects to one point: nothing hidden. When P lies
        // in the occluder's plane (a receiver on its own surface with no offset) the exact
        // section is on such a line, but the computed one is only within rounding of it, and
        // its projection is then arbitrary (the buffer's trapezia and the brute-force
        // triangles gave different intervals). Within 64 ulps of collinear counts as on it:
        // that is a receiver within ~1e-14 of the segment's distance from the plane.
        // Compared through squares (no square roots on this hot path): frame coordinates
        // beyond 1e100 are dropped before they get here, so nothing overflows.
        let (ax, az) = (q0[0] - r_p, q0[1] - z_p);
        let (bx, bz) = (q1[0] - r_p, q1[1] - z_p);
        let (la2, lb2) = (ax * ax + az * az, bx * bx + bz * bz);
        let cross = ax * bz - az * bx;
        const K: f64 = 64.0 * f64::EPSILON;
        if !(cross * cross > (K * K) * (la2 * lb2)) {
            return None;
        }
        // Likewise an end within rounding of P (a receiver on the occluder's edge): the
        // section then starts at P, and its image is one point.
        let scale2 = self
            .d2_p
            .max(q0[0] * q0[0] + q0[1] * q0[1])
            .max(q1[0] * q1[0] + q1[1] * q1[1])
            .max(1.0);
        if la2.min(lb2) <= (K * K) * scale2 {
            return None;
        }
        let f = |q: [f64; 2]| -> [f64; 3] {
            let w = r_p - q[0];
            let dz = (q[1] - z_p) * r_p;
            [q[0], dz + (1.0 + z_p) * w, (1.0 - z_p) * w - dz]
        };
        let (f0, f1) = (f(q0), f(q1));
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for k in 0..3 {
            let (a, b) = (f0[k], f1[k]);
            if a < 0.0 && b < 0.0 {
                return None;
            }
            if a < 0.0 {
                t0 = t0.max(a / (a - b));
            } else if b < 0.0 {
                t1 = t1.min(a / (a - b));
            }
        }
        if !(t1 > t0) {
            return None;
        }
        let at = |t: f64| [q0[0] + t * (q1[0] - q0[0]), q0[1] + t * (q1[1] - q0[1])];
        let (c0, c1) = (at(t0), at(t1));
        let (w0, w1) = (r_p - c0[0], r_p - c1[0]);
        if !(w0 > 0.0 && w1 > 0.0) {
            return None;
        }
        let z0 = (z_p + (c0[1] - z_p) * (r_p / w0)).clamp(-1.0, 1.0);
        let z1 = (z_p + (c1[1] - z_p) * (r_p / w1)).clamp(-1.0, 1.0);
        let (lo, hi) = if z0 <= z1 { (z0, z1) } else { (z1, z0) };
        (hi > lo).then_some([lo, hi])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hidden_by_a_segment_parallel_to_the_light() {
        // P at r = 2, z = 0; a segment at rho = 1 from z = -0.25 to 0.25 projects from P to
        // z = -0.5 .. 0.5 (scale factor r_P / (r_P - rho) = 2).
        let lp = LightPlane::of(DVec3::new(2.0, 0.0, 0.0)).unwrap();
        let h = lp.hidden([1.0, -0.25], [1.0, 0.25]).unwrap();
        assert!(
            (h[0] + 0.5).abs() < 1e-15 && (h[1] - 0.5).abs() < 1e-15,
            "{h:?}"
        );
        // Behind the light (rho < 0): hides nothing.
        assert!(lp.hidden([-0.5, -0.25], [-0.5, 0.25]).is_none());
        // Behind the receiver (rho > r_P): nothing.
        assert!(lp.hidden([3.0, -0.25], [3.0, 0.25]).is_none());
        // A long segment crossing the whole triangle hides everything.
        let h = lp.hidden([1.0, -5.0], [1.0, 5.0]).unwrap();
        assert_eq!(h, [-1.0, 1.0]);
        // A segment through P along a line hides a point only.
        assert!(lp.hidden([2.0, 0.0], [1.0, 0.3]).is_none());
    }
}
