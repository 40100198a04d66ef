//! The light model (light-model.md): linear lights, their emission profiles, the horizon
//! clip and the closed-form irradiance over a visible interval of the light.
//!
//! Units: positions in world units; `intensity` I0 is radiant intensity per unit length, so
//! the irradiance `E(x) = I0 * integral` comes out in the scene's units.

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
    /// `a == b`, or the segment is too short to define an axis.
    #[error("light has zero length (a = b = {a:?}): expected two distinct endpoints")]
    ZeroLength {
        /// The endpoint.
        a: [f64; 3],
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
}

impl LinearLight {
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
        if !(len > 0.0) || len <= scale * 1e3 * f64::EPSILON || !(1.0 / len).is_finite() {
            return Err(LightError::ZeroLength { a: a.to_array() });
        }
        Ok(LinearLight {
            a,
            b,
            color,
            intensity,
            emission,
        })
    }

    /// Length L = |b - a|.
    pub fn length(&self) -> f64 {
        (self.b - self.a).length()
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
