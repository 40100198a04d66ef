//! The light model (docs/light-model.md): linear lights, their emission profiles, the horizon
//! clip and the closed-form irradiance over a visible interval of the light.
//!
//! Units: positions in world units; `intensity` I0 is radiant intensity per unit length, so
//! the irradiance `E(x) = I0 * integral` comes out in the scene's units.

pub mod reference;

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Angular emission profile of each element of a linear light.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Emission {
    /// Each element emits `I0 dt` equally in every direction.
    Isotropic,
    /// A thin Lambertian cylinder: `I0 sin(alpha) dt` at angle alpha from the axis.
    Tube,
}

/// Why a light is rejected.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LightError {
    /// An endpoint, the colour or the intensity is NaN or infinite.
    #[error("light has a non-finite {what}: expected finite numbers")]
    NonFinite {
        /// Which field.
        what: &'static str,
    },
    /// `a == b` (or a length that underflows to zero).
    #[error("light has zero length (a = b = {a:?}): expected two distinct endpoints")]
    ZeroLength {
        /// The endpoint.
        a: [f64; 3],
    },
    /// `a != b`, but the segment is too short against its distance from the origin for its
    /// direction to be represented: below 1e3 ulps of the larger coordinate, the axis is
    /// mostly rounding error.
    #[error(
        "light is too short to be represented at its distance from the origin (a = {a:?}, \
         b = {b:?}: length {length:e} at distance {distance:e}): expected a length above \
         {min:e} there (1e3 ulps of the coordinates), or the light nearer the origin"
    )]
    TooShort {
        /// First endpoint.
        a: [f64; 3],
        /// Second endpoint.
        b: [f64; 3],
        /// |b - a|.
        length: f64,
        /// The larger coordinate magnitude of the endpoints.
        distance: f64,
        /// The shortest length accepted at that distance.
        min: f64,
    },
    /// `b - a` overflows, or is so long that its square does.
    #[error(
        "light is too long to be represented (a = {a:?}, b = {b:?}: length {length:e}): \
         expected a length of at most {max:e} (its square must stay finite)"
    )]
    TooLong {
        /// First endpoint.
        a: [f64; 3],
        /// Second endpoint.
        b: [f64; 3],
        /// |b - a| (infinite where the difference overflows).
        length: f64,
        /// The largest length accepted.
        max: f64,
    },
    /// The light reaches too far against the meshes' size for the receiver offset
    /// ([`MAX_REACH_OVER_EXTENT`]).
    #[error(
        "light (length {length:e}) reaches {ratio:.3e} times the meshes' extent ({extent:.3e} \
         across): expected lights within {max:e} times it, where the receiver offset \
         (1.1e-13 of the scene's size) stays below 1.1e-6 of the geometry; shorten the light \
         or bring it nearer"
    )]
    Reach {
        /// |b - a|.
        length: f64,
        /// The diagonal of the box around the meshes and the light, over the meshes' own.
        ratio: f64,
        /// The meshes' diagonal.
        extent: f64,
        /// The largest ratio accepted.
        max: f64,
    },
    /// Negative intensity or colour.
    #[error("light has a negative {what}: expected a value >= 0")]
    Negative {
        /// Which field.
        what: &'static str,
    },
}

/// A linear light from `a` to `b`.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearLight {
    /// First endpoint (light parameter s = 0).
    pub a: DVec3,
    /// Second endpoint (s = 1).
    pub b: DVec3,
    /// Linear RGB colour.
    pub color: [f64; 3],
    /// Radiant intensity per unit length, I0.
    pub intensity: f64,
    /// Emission profile.
    pub emission: Emission,
    /// Display radius: the lamp is drawn as an emissive capsule of this radius around the
    /// segment, in primary visibility only (it casts and receives no shadow); 0 draws
    /// nothing. Default `DEFAULT_LAMP_RADIUS` times the length.
    pub radius: f64,
}

/// The longest light accepted: its squared length, and the squared distances of points
/// about as far, stay finite in f64 (1e150 squared is 1e300).
pub const MAX_LIGHT_LENGTH: f64 = 1e150;

/// How far the lights may reach against the size of the geometry they light: the scene's
/// bounding box with a light in it may be at most this many times the diagonal of the
/// meshes' own box. Both shadow methods test a receiver from a point moved off its surface
/// by a margin that covers the analytic side's f64 rounding in the light's frame, whose
/// coordinates span the whole scene, lights included: 1024 roundings of the scene's size,
/// 1.1e-13 of it (`render::primary::hit_offset`). Within this ratio that margin stays
/// below 1.1e-6 of the geometry, a tenth of a pixel of a 4K view of it; a light 2e12
/// long over a floor 5 across would lift every receiver by 0.2 and make the irradiance
/// wrong by percents, so such a scene is refused rather than rendered wrong.
pub const MAX_REACH_OVER_EXTENT: f64 = 1e7;

/// Default display radius of a lamp, as a fraction of its length.
pub const DEFAULT_LAMP_RADIUS: f64 = 0.01;

impl LinearLight {
    /// The radiance a camera ray sees on the lamp: that of a Lambertian cylinder of the
    /// display radius rho that emits the light's intensity, I0 = 2 rho Le (docs/light-model.md),
    /// so Le = I0 / (2 rho), times the colour (for an isotropic light, the same display
    /// radiance by convention). Zero where the lamp is not drawn.
    pub fn lamp_radiance(&self) -> [f64; 3] {
        if self.radius > 0.0 {
            self.color.map(|c| c * self.intensity / (2.0 * self.radius))
        } else {
            [0.0; 3]
        }
    }

    /// A validated light: finite endpoints at a distance that defines an axis, finite
    /// non-negative colour and intensity.
    pub fn new(
        a: DVec3,
        b: DVec3,
        color: [f64; 3],
        intensity: f64,
        emission: Emission,
    ) -> Result<Self, LightError> {
        if !a.is_finite() || !b.is_finite() {
            return Err(LightError::NonFinite { what: "endpoint" });
        }
        if !color.iter().all(|c| c.is_finite()) {
            return Err(LightError::NonFinite { what: "color" });
        }
        if !intensity.is_finite() {
            return Err(LightError::NonFinite { what: "intensity" });
        }
        if color.iter().any(|&c| c < 0.0) {
            return Err(LightError::Negative { what: "color" });
        }
        if intensity < 0.0 {
            return Err(LightError::Negative { what: "intensity" });
        }
        // The axis must be computable: a length that underflows or is lost against the
        // endpoints' magnitude (below ~1e3 ulps of the coordinates) gives no direction.
        let len = (b - a).length();
        let scale = a.abs().max_element().max(b.abs().max_element());
        let min = scale * 1e3 * f64::EPSILON;
        if a == b || len <= 0.0 || !(1.0 / len).is_finite() {
            return Err(LightError::ZeroLength { a: a.to_array() });
        }
        // Squares of the frame's coordinates must stay finite too (distances, |w|^2).
        if !len.is_finite() || len > MAX_LIGHT_LENGTH {
            return Err(LightError::TooLong {
                a: a.to_array(),
                b: b.to_array(),
                length: len,
                max: MAX_LIGHT_LENGTH,
            });
        }
        if len <= min {
            return Err(LightError::TooShort {
                a: a.to_array(),
                b: b.to_array(),
                length: len,
                distance: scale,
                min,
            });
        }
        Ok(LinearLight {
            a,
            b,
            color,
            intensity,
            emission,
            radius: DEFAULT_LAMP_RADIUS * len,
        })
    }

    /// Length L = |b - a|.
    pub fn length(&self) -> f64 {
        (self.b - self.a).length()
    }

    /// Intensity x length x the brightest colour channel: a bound of the radiance the
    /// light adds to a pixel, up to geometry (the kernel's integral is at most of the
    /// light's length over a squared distance), so the value that must stay finite in f32.
    pub fn power(&self) -> f64 {
        self.intensity * self.length() * self.color.iter().cloned().fold(0.0, f64::max)
    }

    /// `power` when it stays within f32 (at most `f32::MAX`), else the power as the error.
    pub fn check_power(&self) -> Result<f64, f64> {
        let p = self.power();
        if p.is_finite() && p <= f32::MAX as f64 {
            Ok(p)
        } else {
            Err(p)
        }
    }

    /// The diagonal of the box around the geometry's box `[lo, hi]` and this light, over the
    /// geometry's own diagonal: at most [`MAX_REACH_OVER_EXTENT`] for a scene the shadow
    /// methods resolve. `Ok` with the ratio, or [`LightError::Reach`]; a geometry of no
    /// extent (or none) bounds nothing and gives `Ok(0)`.
    pub fn check_reach(&self, lo: DVec3, hi: DVec3) -> Result<f64, LightError> {
        let extent = (hi - lo).length();
        if !(extent > 0.0) || !extent.is_finite() {
            return Ok(0.0);
        }
        let reach = (hi.max(self.a).max(self.b) - lo.min(self.a).min(self.b)).length();
        let ratio = reach / extent;
        if ratio <= MAX_REACH_OVER_EXTENT {
            Ok(ratio)
        } else {
            Err(LightError::Reach {
                length: self.length(),
                ratio,
                extent,
                max: MAX_REACH_OVER_EXTENT,
            })
        }
    }

    /// Unit axis u = (b - a) / L.
    pub fn axis(&self) -> DVec3 {
        (self.b - self.a) / self.length()
    }

    /// Midpoint of the segment.
    pub fn center(&self) -> DVec3 {
        0.5 * (self.a + self.b)
    }

    /// The point at light parameter s in [0, 1].
    pub fn point(&self, s: f64) -> DVec3 {
        self.a + s * (self.b - self.a)
    }
}

/// A receiver point seen from one light: everything the closed forms need, computed once.
///
/// Coordinates along the light are `sigma`, the signed world distance from the foot of the
/// perpendicular dropped from the receiver onto the light's line (docs/light-model.md, "The kernel's coordinates").
/// `g(sigma) = n . (p(sigma) - x) = a_n + sigma * b_n` is the cosine numerator; the horizon
/// clip keeps `g > 0`.
#[derive(Clone, Copy, Debug)]
pub struct Kernel {
    /// Distance from the receiver to the light's line, h >= 0.
    pub h: f64,
    /// n . w_perp (w_perp = foot - x).
    pub a_n: f64,
    /// n . u.
    pub b_n: f64,
    /// -(x - centre) . u: sigma of the light's centre.
    sigma_c: f64,
    /// Light length L.
    len: f64,
    emission: Emission,
}

/// What the kernel needs of a light, computed once per light rather than per receiver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightGeometry {
    /// Unit axis u = (b - a) / L.
    pub axis: DVec3,
    /// Midpoint of the segment.
    pub center: DVec3,
    /// Length L.
    pub len: f64,
    /// Emission profile.
    pub emission: Emission,
}

impl LightGeometry {
    /// The geometry of `light`.
    pub fn of(light: &LinearLight) -> Self {
        LightGeometry {
            axis: light.axis(),
            center: light.center(),
            len: light.length(),
            emission: light.emission,
        }
    }
}

impl Kernel {
    /// The kernel of `light` at receiver `x` with unit normal `n`.
    pub fn new(light: &LinearLight, x: DVec3, n: DVec3) -> Kernel {
        Self::with_geometry(&LightGeometry::of(light), x, n)
    }

    /// `Kernel::new` with the light's geometry computed once (the same values).
    #[inline]
    pub fn with_geometry(light: &LightGeometry, x: DVec3, n: DVec3) -> Kernel {
        let u = light.axis;
        // Relative to the centre, so that a scene far from the origin keeps its digits.
        let xc = x - light.center;
        let along = xc.dot(u);
        let w_perp = along * u - xc;
        // A distance below the smallest normal f64 counts as on the line: there the
        // irradiance (~2/h) would exceed the f64 range. On the segment that is the
        // convention (0); beyond an end it is the end-on limit, continuous in h.
        let h = w_perp.length();
        let h = if h < f64::MIN_POSITIVE { 0.0 } else { h };
        Kernel {
            h,
            a_n: n.dot(w_perp),
            b_n: n.dot(u),
            sigma_c: -along,
            len: light.len,
            emission: light.emission,
        }
    }

    /// The light's emission profile.
    #[inline]
    pub fn emission(&self) -> Emission {
        self.emission
    }

    /// sigma of light parameter `s` in [0, 1].
    #[inline]
    pub fn sigma(&self, s: f64) -> f64 {
        (s - 0.5) * self.len + self.sigma_c
    }

    /// The part of the light parameter interval `[s0, s1]` above the receiver's tangent
    /// plane (g > 0), as a sigma interval with the endpoint values of g; None when empty.
    ///
    /// The cut is placed in sigma, at -a_n / b_n, and g is set to exactly 0 there: in the
    /// light parameter it would carry an absolute error of one ulp of L, which near the
    /// foot of a receiver at h << L is a large relative error.
    pub fn clip_horizon(&self, s0: f64, s1: f64) -> Option<[f64; 4]> {
        if !(s1 > s0) {
            return None;
        }
        let (mut q0, mut q1) = (self.sigma(s0), self.sigma(s1));
        let g = |q: f64| (self.a_n + self.b_n * q).max(0.0);
        let (mut g0, mut g1) = (g(q0), g(q1));
        if self.b_n == 0.0 {
            if !(self.a_n > 0.0) {
                return None;
            }
        } else {
            let cut = -self.a_n / self.b_n;
            if self.b_n > 0.0 && cut > q0 {
                q0 = cut;
                g0 = 0.0;
            } else if self.b_n < 0.0 && cut < q1 {
                q1 = cut;
                g1 = 0.0;
            }
        }
        (q1 > q0).then_some([q0, q1, g0, g1])
    }

    /// The integral of `f(alpha) g / d^3 dt` over the sigma interval `[q0, q1]` on which g
    /// is linear and non-negative with endpoint values `g0`, `g1` (as clip_horizon gives
    /// them): `E = I0 * integral`.
    pub fn integral_sigma(&self, q0: f64, q1: f64, g0: f64, g1: f64) -> f64 {
        if !(q1 > q0) {
            return 0.0;
        }
        // Both integrals are homogeneous of degree -1 in the lengths (h, sigma, g): they are
        // evaluated on lengths scaled by a power of two (exact) that brings the largest to
        // [1, 2), so that no square or cube of a tiny or huge length under- or overflows
        // (the tube form divides by h^3, which underflows for h < 1e-103).
        let m = self.h.max(q0.abs()).max(q1.abs());
        // floor(log2 m) read off the exponent field (subnormals read -1023 and clamp).
        let e = if m > 0.0 && m.is_finite() {
            (((m.to_bits() >> 52) & 0x7ff) as i32 - 1023).clamp(-1021, 1021)
        } else {
            0
        };
        // 2^-e built from its exponent field: 1023 - e lies in [2, 2044], a normal number.
        let k = f64::from_bits(((1023 - e) as u64) << 52);
        let mut h = self.h * k;
        if self.emission == Emission::Tube && h < TUBE_H_MIN {
            // The tube forms hold terms in 1/h^3 (cancelling against h^2 factors): below
            // 2^-300 of the largest length they overflow even after the scaling, so the
            // receiver counts as on the line, where a tube emits nothing (sin alpha = 0).
            h = 0.0;
        }
        let half = |lo: f64, hi: f64, g_lo: f64, g_hi: f64| {
            let (lo, hi, g_lo, g_hi) = (lo * k, hi * k, g_lo * k, g_hi * k);
            k * match self.emission {
                Emission::Isotropic => isotropic_half(h, lo, hi, g_lo, g_hi),
                Emission::Tube => tube_half(h, lo, hi, g_lo, g_hi),
            }
        };
        // Split at the foot so that each piece has limits of one sign: the closed forms are
        // then free of cancellation (see isotropic_half / tube_half). Negative pieces are
        // mirrored, sigma -> -sigma, which leaves r and the endpoint values of g unchanged.
        if q0 >= 0.0 {
            half(q0, q1, g0, g1)
        } else if q1 <= 0.0 {
            half(-q1, -q0, g1, g0)
        } else {
            // g at the foot is a_n by definition (interpolating the endpoint values would
            // cancel when one endpoint is near the foot).
            let g_foot = self.a_n.max(0.0);
            half(0.0, -q0, g_foot, g0) + half(0.0, q1, g_foot, g1)
        }
    }

    /// The integral over the light parameter interval `[s0, s1]`, horizon clip included.
    pub fn integral(&self, s0: f64, s1: f64) -> f64 {
        self.clip_horizon(s0, s1)
            .map_or(0.0, |[q0, q1, g0, g1]| self.integral_sigma(q0, q1, g0, g1))
    }

    /// Irradiance integral over a set of visible intervals of the light parameter, after
    /// the horizon clip; multiply by I0 for E(x).
    pub fn integral_over(&self, visible: &[[f64; 2]]) -> f64 {
        visible.iter().map(|iv| self.integral(iv[0], iv[1])).sum()
    }
}

/// Below this ratio of h to the largest length of an interval (h/L < 2^-300 ~ 5e-91) a
/// receiver counts as on the light's line for the tube profile (see `integral_sigma`).
pub const TUBE_H_MIN: f64 = 4.909093465297727e-91;

/// Isotropic integral of g(s)/r(s)^3 over [lo, hi], 0 <= lo <= hi, g linear with the given
/// endpoint values (both >= 0), r = sqrt(h^2 + s^2).
///
/// Writing g as the linear interpolation of its endpoint values turns the integral into
/// `(hi - lo) / D * (g_lo / r_lo + g_hi / r_hi)` with `D = r_lo r_hi + lo hi + h^2`: every
/// term is non-negative, so nothing cancels, for any h >= 0 (derivation in docs/design.md,
/// "Derivation of the isotropic form"). h = 0 with lo = 0 is a receiver on the light
/// itself, whose integral diverges: by the project's convention it contributes 0.
pub fn isotropic_half(h: f64, lo: f64, hi: f64, g_lo: f64, g_hi: f64) -> f64 {
    let r_lo = h.hypot(lo);
    let r_hi = h.hypot(hi);
    if r_lo == 0.0 {
        return 0.0;
    }
    let d = r_lo * r_hi + lo * hi + h * h;
    (hi - lo) / d * (g_lo / r_lo + g_hi / r_hi)
}

/// (x - atan x) / x^3 for x >= 0: 1/3 at 0, decreasing; a series below 0.5, where the
/// direct form loses digits to cancellation.
fn x_minus_atan_over_x3(x: f64) -> f64 {
    if x < 0.5 {
        // sum_{k>=1} (-1)^(k+1) x^(2k-2) / (2k+1); terms fall by x^2 <= 1/4, so 26 terms
        // bring the remainder below 4^-26 ~ 2e-16 of the first.
        let y = x * x;
        // (-1)^(k+1) / (2k + 1) for k = 1..=26, formed at compile time.
        const COEF: [f64; 26] = {
            let mut c = [0.0; 26];
            let mut k = 1;
            while k <= 26 {
                let sign = if k % 2 == 1 { 1.0 } else { -1.0 };
                c[k - 1] = sign / (2 * k + 1) as f64;
                k += 1;
            }
            c
        };
        let mut sum = COEF[25];
        for &c in COEF[..25].iter().rev() {
            sum = c + y * sum;
        }
        sum
    } else {
        (x - x.atan()) / (x * x * x)
    }
}

/// Tube integral of h g(s)/r(s)^4 over [lo, hi], 0 <= lo <= hi, g linear with the given
/// endpoint values (both >= 0).
///
/// With g = g_lo (hi - s)/D + g_hi (s - lo)/D (D = hi - lo) the integral is
/// `h (g_lo K_lo + g_hi K_hi)` with K the integrals of (hi - s)/(D r^4) and (s - lo)/(D r^4),
/// both positive. Far from the foot (lo > h) the textbook antiderivative
/// `s/(2h^2 r^2) + atan(s/h)/(2h^3)` cancels to 1/h^3 of its size; there K is written
/// through c = h^2 + lo hi, x = h D / c < 1 and T = (x - atan x)/x^3 (a series), giving
///   K_lo = D/2 [1/(c r_lo^2) - hi D T / c^3],  K_hi = D/2 [1/(c r_hi^2) + lo D T / c^3],
/// where the subtraction in K_lo removes at most 2/3 of the first term. Near the foot
/// (lo <= h) the textbook form has no large cancellation and is used as it is.
pub fn tube_half(h: f64, lo: f64, hi: f64, g_lo: f64, g_hi: f64) -> f64 {
    let span = hi - lo;
    if h == 0.0 || !(span > 0.0) {
        // sin(alpha) = 0 on the light's line: a tube emits nothing along its axis.
        return 0.0;
    }
    let r2_lo = h * h + lo * lo;
    let r2_hi = h * h + hi * hi;
    // Reciprocals are formed once and multiplied (an ulp more rounding than dividing each
    // term, far inside the forms' accuracy): the kernel runs once per receiver and interval.
    let (k_lo, k_hi) = if lo > h {
        let c = h * h + lo * hi;
        let inv_c = 1.0 / c;
        let x = h * span * inv_c;
        let t = x_minus_atan_over_x3(x);
        let tc3 = span * t * (inv_c * inv_c * inv_c);
        (
            0.5 * span * (inv_c / r2_lo - hi * tc3),
            0.5 * span * (inv_c / r2_hi + lo * tc3),
        )
    } else {
        // Integrals of 1/r^4 and s/r^4 over [lo, hi]; the atan difference of same-sign
        // limits is taken as one atan.
        let h2 = h * h;
        let inv_rr = 1.0 / (r2_lo * r2_hi);
        let datan = (h * span / (h2 + lo * hi)).atan();
        let p = (datan + h * span * (h2 - lo * hi) * inv_rr) / (2.0 * h2 * h);
        let q = 0.5 * span * (lo + hi) * inv_rr;
        let inv_span = 1.0 / span;
        ((hi * p - q) * inv_span, (q - lo * p) * inv_span)
    };
    h * (g_lo * k_lo.max(0.0) + g_hi * k_hi.max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    use super::reference::gauss_legendre;

    /// Quadrature of f over [lo, hi] (0 <= lo), on panels that grow geometrically away from
    /// the foot at 0 so that the 1/r^k peak of width h is resolved at every h.
    fn quad(f: &dyn Fn(f64) -> f64, lo: f64, hi: f64, h: f64) -> f64 {
        let gl = gauss_legendre(24);
        let mut edges = vec![lo];
        let mut e = lo.max(h * 0.25).max(1e-300).min(hi);
        if e > lo {
            edges.push(e);
        }
        while e < hi {
            e = (e * 1.5).min(hi);
            edges.push(e);
        }
        let mut sum = 0.0;
        for w in edges.windows(2) {
            let (a, b) = (w[0], w[1]);
            let (m, r) = (0.5 * (a + b), 0.5 * (b - a));
            for &(x, wt) in &gl {
                sum += wt * r * f(m + r * x);
            }
        }
        sum
    }

    /// The integrand of docs/light-model.md evaluated from its definition in sigma.
    fn reference(k: &Kernel, q0: f64, q1: f64) -> f64 {
        let f = |q: f64| {
            let r2 = k.h * k.h + q * q;
            let g = (k.a_n + k.b_n * q).max(0.0);
            match k.emission {
                Emission::Isotropic => g / (r2 * r2.sqrt()),
                Emission::Tube => k.h * g / (r2 * r2),
            }
        };
        let mirrored = |q: f64| f(-q);
        if q0 >= 0.0 {
            quad(&f, q0, q1, k.h)
        } else if q1 <= 0.0 {
            quad(&mirrored, -q1, -q0, k.h)
        } else {
            quad(&mirrored, 0.0, -q0, k.h) + quad(&f, 0.0, q1, k.h)
        }
    }

    fn light(emission: Emission) -> LinearLight {
        LinearLight::new(
            DVec3::new(0.0, 0.0, -0.5),
            DVec3::new(0.0, 0.0, 0.5),
            [1.0; 3],
            1.0,
            emission,
        )
        .unwrap()
    }

    #[test]
    fn closed_forms_match_quadrature_over_eighteen_decades() {
        // Receivers at distance h = L * 10^k from a unit light, beside it (z = 0.2), beyond
        // an end (z = 0.9, 3), with normals facing the light, tilted, and half-turned away.
        let normals = [
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::new(-0.6, 0.0, 0.8),
            DVec3::new(-0.6, 0.0, -0.8),
            DVec3::new(-0.28, 0.96, 0.0),
        ];
        let mut worst: f64 = 0.0;
        for emission in [Emission::Isotropic, Emission::Tube] {
            let l = light(emission);
            for e in -12..=6 {
                let h = 10f64.powi(e);
                for z in [0.0, 0.2, 0.49, 0.9, 3.0] {
                    for n in normals {
                        let x = DVec3::new(h, 0.0, z);
                        let k = Kernel::new(&l, x, n);
                        let Some([q0, q1, g0, g1]) = k.clip_horizon(0.0, 1.0) else {
                            continue;
                        };
                        let got = k.integral_sigma(q0, q1, g0, g1);
                        let want = reference(&k, q0, q1);
                        assert!(
                            got.is_finite() && got >= 0.0,
                            "{emission:?} h={h} z={z} n={n}"
                        );
                        // The quadrature resolves its panels to ~1e-15; the closed forms are
                        // cancellation-free, so the two agree to a few hundred ulps. 1e-11
                        // leaves room for the horizon cut's rounding.
                        let rel = (got - want).abs() / want.abs().max(1e-300);
                        worst = worst.max(rel);
                        assert!(
                            rel < 1e-11,
                            "{emission:?} h={h} z={z} n={n}: closed {got:e} quadrature {want:e} rel {rel:e}"
                        );
                    }
                }
            }
        }
        eprintln!("worst relative error {worst:e}");
    }

    #[test]
    fn sub_intervals_add_up() {
        for emission in [Emission::Isotropic, Emission::Tube] {
            let l = light(emission);
            let k = Kernel::new(&l, DVec3::new(1e-3, 0.0, 0.1), DVec3::new(-0.6, 0.0, 0.8));
            let whole = k.integral(0.0, 1.0);
            let parts = k.integral_over(&[[0.0, 0.3], [0.3, 0.6], [0.6, 0.61], [0.61, 1.0]]);
            assert!((whole - parts).abs() <= 1e-12 * whole, "{whole} {parts}");
        }
    }

    #[test]
    fn end_on_and_on_light_are_finite() {
        for emission in [Emission::Isotropic, Emission::Tube] {
            let l = light(emission);
            // h = 0 exactly beyond the end, facing the light.
            let k = Kernel::new(&l, DVec3::new(0.0, 0.0, 1.5), DVec3::new(0.0, 0.0, -1.0));
            let e = k.integral_over(&[[0.0, 1.0]]);
            match emission {
                // integral of 1/s^2 from 1 to 2 = 1/2.
                Emission::Isotropic => assert!((e - 0.5).abs() < 1e-15, "{e}"),
                // a tube emits nothing along its axis.
                Emission::Tube => assert_eq!(e, 0.0),
            }
            // On the light: the documented convention is 0.
            let k = Kernel::new(&l, DVec3::new(0.0, 0.0, 0.25), DVec3::new(1.0, 0.0, 0.0));
            assert!(k.integral_over(&[[0.0, 1.0]]).is_finite());
            // Light lying in the tangent plane: g = 0 everywhere, irradiance 0.
            let k = Kernel::new(&l, DVec3::new(1.0, 0.0, 0.0), DVec3::new(1.0, 0.0, 0.0));
            assert_eq!(k.integral_over(&[[0.0, 1.0]]), 0.0);
        }
    }

    #[test]
    fn zero_length_and_non_finite_lights_are_rejected() {
        let p = DVec3::new(1.0, 2.0, 3.0);
        let e = Emission::Isotropic;
        assert!(matches!(
            LinearLight::new(p, p, [1.0; 3], 1.0, e),
            Err(LightError::ZeroLength { .. })
        ));
        // Distinct endpoints too close for their distance from the origin: not "zero length".
        let far = DVec3::new(1e10, 0.0, 0.0);
        assert!(matches!(
            LinearLight::new(far, far + DVec3::new(1e-4, 0.0, 0.0), [1.0; 3], 1.0, e),
            Err(LightError::TooShort { .. })
        ));
        assert!(matches!(
            LinearLight::new(-far * 1e298, far * 1e298, [1.0; 3], 1.0, e),
            Err(LightError::TooLong { .. })
        ));
        assert!(LinearLight::new(p, DVec3::new(f64::NAN, 0.0, 0.0), [1.0; 3], 1.0, e).is_err());
        assert!(LinearLight::new(p, DVec3::ZERO, [1.0; 3], f64::INFINITY, e).is_err());
        assert!(LinearLight::new(p, DVec3::ZERO, [1.0; 3], -1.0, e).is_err());
    }
}
