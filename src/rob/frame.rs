//! The light's frame and the cylindrical coordinates of the ray-oriented buffer (seed
//! section 3.3.1).
//!
//! Frame: light centre at the origin, axis on +z, half-length 1, so the light runs from
//! (0,0,-1) (light parameter s = 0, endpoint `a`) to (0,0,+1) (s = 1, endpoint `b`); the light
//! parameter is `s = (z + 1) / 2`. A point P is `(r, theta, z)` with theta in [0, 2 pi]
//! (2 pi only by rounding), and
//! - `phi = atan2(r, z - 1)` in [0, pi]: the angle at (0,0,+1) between +z and the ray to P;
//! - `psi = atan2(r, -1 - z)` in [0, pi]: the angle at (0,0,-1) between -z and the ray to P;
//! - `phi + psi >= pi`, with equality on the light itself.
//!
//! All of it in f64: the frame is centred on the light, so a scene far from the world
//! origin keeps its digits.

use glam::DVec3;
use std::f64::consts::{PI, TAU};

use crate::light::LinearLight;

/// World <-> light frame.
#[derive(Clone, Copy, Debug)]
pub struct LightFrame {
    /// Light centre in world space.
    pub center: DVec3,
    /// Frame x axis in world space.
    pub ex: DVec3,
    /// Frame y axis in world space.
    pub ey: DVec3,
    /// Frame z axis (the light's unit axis, from a to b) in world space.
    pub ez: DVec3,
    /// Half the light's length: one frame unit in world units.
    pub half_len: f64,
}

impl LightFrame {
    /// The frame of `light`.
    pub fn new(light: &LinearLight) -> Self {
        let ez = light.axis();
        // Duff et al. 2017, "Building an orthonormal basis, revisited": continuous except
        // on a set of measure zero, and exactly orthonormal up to rounding.
        let sign = 1f64.copysign(ez.z);
        let a = -1.0 / (sign + ez.z);
        let b = ez.x * ez.y * a;
        let ex = DVec3::new(1.0 + sign * ez.x * ez.x * a, sign * b, -sign * ez.x);
        let ey = DVec3::new(b, sign + ez.y * ez.y * a, -ez.y);
        LightFrame {
            center: light.center(),
            ex,
            ey,
            ez,
            half_len: 0.5 * light.length(),
        }
    }

    /// A world point in the light's frame.
    #[inline]
    pub fn to_frame(&self, x: DVec3) -> DVec3 {
        let d = x - self.center;
        DVec3::new(d.dot(self.ex), d.dot(self.ey), d.dot(self.ez)) / self.half_len
    }

    /// The world point `origin + p` in the light's frame, computed as
    /// `p + (origin - center)`: for an origin near the light (both large, the scene far from
    /// the world origin) the difference is exact, and `p` keeps all its digits.
    #[inline]
    pub fn to_frame_from(&self, origin: DVec3, p: DVec3) -> DVec3 {
        let d = p + (origin - self.center);
        DVec3::new(d.dot(self.ex), d.dot(self.ey), d.dot(self.ez)) / self.half_len
    }

    /// A world direction in the light's frame (unit length preserved).
    #[inline]
    pub fn dir_to_frame(&self, v: DVec3) -> DVec3 {
        DVec3::new(v.dot(self.ex), v.dot(self.ey), v.dot(self.ez))
    }
}

/// theta of a frame point in [0, 2 pi]; 0 on the axis.
#[inline]
pub fn theta_of(x: f64, y: f64) -> f64 {
    let t = y.atan2(x);
    if t < 0.0 {
        t + TAU
    } else {
        t
    }
}

/// phi of a point at distance r from the axis and height z.
#[inline]
pub fn phi_of(r: f64, z: f64) -> f64 {
    r.atan2(z - 1.0)
}

/// psi of a point at distance r from the axis and height z.
#[inline]
pub fn psi_of(r: f64, z: f64) -> f64 {
    r.atan2(-1.0 - z)
}

/// Cylindrical coordinates and band angles of a frame point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cyl {
    /// Distance from the axis.
    pub r: f64,
    /// Rotation about the axis, [0, 2 pi].
    pub theta: f64,
    /// Height along the axis.
    pub z: f64,
    /// Angle at the upper end, [0, pi].
    pub phi: f64,
    /// Angle at the lower end, [0, pi].
    pub psi: f64,
}

impl Cyl {
    /// The coordinates of frame point `p`.
    #[inline]
    pub fn of(p: DVec3) -> Cyl {
        let r = p.x.hypot(p.y);
        Cyl {
            r,
            theta: theta_of(p.x, p.y),
            z: p.z,
            phi: phi_of(r, p.z),
            psi: psi_of(r, p.z),
        }
    }
}

/// Sector of theta among n: floor(n theta / 2 pi), clamped to n - 1.
#[inline]
pub fn sector_of(theta: f64, n: u32) -> u32 {
    ((theta * (n as f64 / TAU)) as u32).min(n - 1)
}

/// The band a query point reads: `min(m, floor(m phi / pi) + 1)` in the seed's 1-based
/// numbering, returned 0-based. Its band region holds the point's whole light triangle.
#[inline]
pub fn band_of(phi: f64, m: u32) -> u32 {
    ((phi * (m as f64 / PI)) as u32).min(m - 1)
}

/// The 0-based bands that must store a span with maxima phi_max, psi_max:
/// `m - m psi_max / pi <= j <= 1 + m phi_max / pi` (1-based, clamped). A query point P
/// reading band j_P with phi_P <= phi_max and psi_P <= psi_max always falls in this range,
/// because phi_P + psi_P >= pi. The range is widened by 1e-9 of a band on each side so that
/// rounding in this product can never drop the query's band.
#[inline]
pub fn bands_of_span(phi_max: f64, psi_max: f64, m: u32) -> (u32, u32) {
    let mf = m as f64;
    let lo = (mf - mf * psi_max / PI - 1e-9).ceil() - 1.0;
    let hi = (mf * phi_max / PI + 1e-9).floor();
    let lo = lo.max(0.0).min(mf - 1.0) as u32;
    let hi = hi.max(0.0).min(mf - 1.0) as u32;
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::Emission;
    use crate::rng::Rng;

    #[test]
    fn frame_maps_light_to_unit_segment() {
        let l = LinearLight::new(
            DVec3::new(1.0, 2.0, 3.0),
            DVec3::new(-2.0, 6.0, 3.5),
            [1.0; 3],
            1.0,
            Emission::Isotropic,
        )
        .unwrap();
        let f = LightFrame::new(&l);
        let a = f.to_frame(l.a);
        let b = f.to_frame(l.b);
        // Rounding of a few operations on O(1) values: 1e-14 is ~50 ulps.
        assert!((a - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-14, "{a}");
        assert!((b - DVec3::new(0.0, 0.0, 1.0)).length() < 1e-14, "{b}");
        assert!(f.ex.dot(f.ey).abs() < 1e-15 && f.ex.dot(f.ez).abs() < 1e-15);
        assert!((f.ex.cross(f.ey) - f.ez).length() < 1e-15);
    }

    #[test]
    fn query_band_always_stores_its_light_triangle() {
        // Inclusion property: every point X of P's light triangle has phi_X >= phi_P and
        // psi_X >= psi_P, so a span containing X is stored in P's band.
        let mut rng = Rng::new(3);
        for m in [1, 2, 7, 50, 1024] {
            for _ in 0..2000 {
                let (r, z) = (rng.range(0.0, 3.0), rng.range(-4.0, 4.0));
                let phi = phi_of(r, z);
                let jp = band_of(phi, m);
                // A random point of the light triangle.
                let (u, v) = (rng.next_f64(), rng.next_f64());
                let (u, v) = if u + v > 1.0 {
                    (1.0 - u, 1.0 - v)
                } else {
                    (u, v)
                };
                let zx = z + u * (-1.0 - z) + v * (1.0 - z);
                let rx = r * (1.0 - u - v);
                let (lo, hi) = bands_of_span(phi_of(rx, zx), psi_of(rx, zx), m);
                assert!(
                    lo <= jp && jp <= hi,
                    "m={m} r={r} z={z} jp={jp} lo={lo} hi={hi}"
                );
            }
        }
    }
}
