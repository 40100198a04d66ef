//! The light's frame and the cylindrical coordinates in it (the paper's section 3.3.1), shared by
//! every shadow method.
//!
//! Frame: light centre at the origin, axis on +z, half-length 1, so the light runs from
//! (0,0,-1) (light parameter s = 0, endpoint `a`) to (0,0,+1) (s = 1, endpoint `b`); the light
//! parameter is `s = (z + 1) / 2`. A point P is `(r, theta, z)` with theta in [0, 2 pi]
//! (2 pi only by rounding), and
//! - `phi = atan2(r, z - 1)` in [0, pi]: the angle at (0,0,+1) between +z and the ray to P;
//! - `psi = atan2(r, -1 - z)` in [0, pi]: the angle at (0,0,-1) between -z and the ray to P;
//! - `phi + psi >= pi`, with equality on the light itself.
//!
//! Visible sets are computed as frame z intervals and returned in the light parameter
//! (`to_light_parameter`).
//!
//! The methods never need the angles themselves, only their order: they work with the
//! haversines `hav(phi) = (1 - cos phi) / 2 = sin^2(phi / 2)` and `hav(psi)` in [0, 1]
//! (the buffer's band coordinates, the paper's section 3.3.1, uniform in them), increasing in the
//! angles, computed with a square root and a division instead of an atan2 (see
//! `haversine`). Since `hav(pi - psi) = 1 - hav(psi)`, `phi + psi >= pi` reads
//! `hav(phi) + hav(psi) >= 1`.
//!
//! All of it in f64: the frame is centred on the light, so a scene far from the world
//! origin keeps its digits.

use glam::DVec3;
use std::f64::consts::TAU;

use crate::light::LinearLight;

/// An angle difference wrapped into (-pi, pi] (one turn at most either way, as the
/// difference of two thetas in [0, 2 pi] is).
#[inline]
pub fn wrap(d: f64) -> f64 {
    if d > std::f64::consts::PI {
        d - TAU
    } else if d <= -std::f64::consts::PI {
        d + TAU
    } else {
        d
    }
}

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
        // Duff et al. 2017, "Building an orthonormal basis, revisited" (glam's
        // implementation): continuous except on a set of measure zero, and exactly
        // orthonormal up to rounding.
        let (ex, ey) = ez.any_orthonormal_pair();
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

/// phi of a point at distance r from the axis and height z (the tests' reference for
/// `hav_phi`).
#[cfg(test)]
pub(crate) fn phi_of(r: f64, z: f64) -> f64 {
    r.atan2(z - 1.0)
}

/// psi of a point at distance r from the axis and height z (the tests' reference for
/// `hav_psi`).
#[cfg(test)]
pub(crate) fn psi_of(r: f64, z: f64) -> f64 {
    r.atan2(-1.0 - z)
}

/// The haversine `hav(alpha) = (1 - cos alpha) / 2 = sin^2(alpha / 2)` in [0, 1] of the angle alpha
/// between an axis direction and the vector (r, dz) (r >= 0 its distance from the axis, with
/// `r2` = r^2, and dz its component along that direction): increasing in alpha, so it orders
/// points as the angle does. With `len = |(r, dz)|`, `cos alpha = dz / len`; for dz > 0 it is
/// written `r^2 / (2 len (len + dz))`, otherwise `(len - dz) / (2 len)`: both free of
/// cancellation, so the result has a few ulps of relative error even for alpha near 0,
/// where `1 - cos alpha` would lose every digit. 0 when len = 0.
#[inline]
pub fn haversine(r2: f64, dz: f64) -> f64 {
    let len = (r2 + dz * dz).sqrt();
    if !(len > 0.0) {
        return 0.0;
    }
    if dz > 0.0 {
        r2 / (2.0 * len * (len + dz))
    } else {
        (len - dz) / (2.0 * len)
    }
}

/// `hav(phi)` (phi the angle at the upper end, (0,0,+1)) of a point with squared axis
/// distance r2 and height z.
#[inline]
pub fn hav_phi(r2: f64, z: f64) -> f64 {
    haversine(r2, z - 1.0)
}

/// `hav(psi)` (psi the angle at the lower end, (0,0,-1), from -z) of a point with squared
/// axis distance r2 and height z.
#[inline]
pub fn hav_psi(r2: f64, z: f64) -> f64 {
    haversine(r2, -1.0 - z)
}

/// Cylindrical coordinates of a frame point, with the haversines of its phi and psi.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cyl {
    /// Distance from the axis.
    pub r: f64,
    /// Rotation about the axis, [0, 2 pi].
    pub theta: f64,
    /// Height along the axis.
    pub z: f64,
    /// `hav(phi) = (1 - cos phi) / 2` in [0, 1], phi the angle at the upper end.
    pub hav_phi: f64,
    /// `hav(psi) = (1 - cos psi) / 2` in [0, 1], psi the angle at the lower end.
    pub hav_psi: f64,
}

impl Cyl {
    /// The coordinates of frame point `p`.
    #[inline]
    pub fn of(p: DVec3) -> Cyl {
        Self::with_r(p, p.x.hypot(p.y))
    }

    /// The coordinates of frame point `p` whose distance from the axis, `p.x.hypot(p.y)`,
    /// is already known as `r` (the light plane computes it too).
    #[inline]
    pub fn with_r(p: DVec3, r: f64) -> Cyl {
        let r2 = r * r;
        Cyl {
            r,
            theta: theta_of(p.x, p.y),
            z: p.z,
            hav_phi: hav_phi(r2, p.z),
            hav_psi: hav_psi(r2, p.z),
        }
    }
}

/// Sector of theta among n: floor(n theta / 2 pi), clamped to n - 1.
#[inline]
pub fn sector_of(theta: f64, n: u32) -> u32 {
    ((theta * (n as f64 / TAU)) as u32).min(n - 1)
}

/// Frame z intervals to light parameter s = (z + 1) / 2.
pub(crate) fn to_light_parameter(v: &mut [[f64; 2]]) {
    for iv in v.iter_mut() {
        *iv = [0.5 * (iv[0] + 1.0), 0.5 * (iv[1] + 1.0)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::Emission;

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
}

#[cfg(test)]
mod haversine_tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn haversine_is_one_minus_cos_over_two_and_keeps_digits_near_the_axis() {
        let mut rng = Rng::new(5);
        for _ in 0..10_000 {
            let (r, z) = (rng.range(0.0, 4.0), rng.range(-5.0, 5.0));
            let (u, v) = (hav_phi(r * r, z), hav_psi(r * r, z));
            // Against the angles: sin^2(alpha / 2) of atan2's angle, to a few ulps of 1
            // (atan2 and sin each err by an ulp; 1e-15 is ~5 ulps of the range [0, 1]).
            let s2 = |a: f64| (0.5 * a).sin().powi(2);
            assert!((u - s2(phi_of(r, z))).abs() < 1e-15, "r={r} z={z}");
            assert!((v - s2(psi_of(r, z))).abs() < 1e-15, "r={r} z={z}");
            // phi + psi >= pi reads u + v >= 1, up to rounding.
            assert!(u + v >= 1.0 - 1e-15, "r={r} z={z}: {u} + {v}");
        }
        // Near the axis beyond an end: u ~ (r / (2 dz))^2 with full relative precision,
        // where 1 - cos would give 0, as long as r^2 is a normal number (r > 1.5e-154;
        // below, u is subnormal, and in any case far below f32's range: it is stored as 0).
        for k in 1..150 {
            let r = 10f64.powi(-k);
            let u = hav_phi(r * r, 2.0);
            let want = (0.5 * phi_of(r, 2.0)).sin().powi(2);
            assert!(((u - want) / want).abs() < 1e-14, "r={r}: {u} vs {want}");
        }
    }

    #[test]
    fn haversine_orders_points_as_the_angle_does() {
        let mut rng = Rng::new(6);
        for _ in 0..10_000 {
            let (r1, z1, r2, z2) = (
                rng.range(0.0, 3.0),
                rng.range(-4.0, 4.0),
                rng.range(0.0, 3.0),
                rng.range(-4.0, 4.0),
            );
            let (a1, a2) = (phi_of(r1, z1), phi_of(r2, z2));
            // Angles further apart than their rounding must order their coordinates alike.
            if a1 < a2 - 1e-12 {
                assert!(hav_phi(r1 * r1, z1) < hav_phi(r2 * r2, z2));
            }
        }
    }
}
