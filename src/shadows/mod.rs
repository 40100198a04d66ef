//! Shadow methods: for every receiver point and every light, the irradiance E(x) of
//! light-model.md, computed either exactly (visible light intervals from a light clipper,
//! integrated in closed form) or by Embree point sampling.

pub mod analytic;
pub mod sampled;

use glam::DVec3;

use crate::rob::{BuildStats, QueryCounters, RobOptions};
use crate::scene::Sampling;

/// A receiver point: the surface point already moved off its surface by the receiver
/// offset, its unit normal (the side the horizon clip keeps), and the key that seeds its
/// random numbers (pixel and subsample), so results do not depend on the thread count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Receiver {
    /// World position.
    pub x: DVec3,
    /// Unit normal.
    pub n: DVec3,
    /// Random-number key.
    pub key: u64,
}

/// Which candidate-selection structure the analytic method clips against.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Accel {
    /// The ray-oriented buffer.
    Rob,
    /// Every triangle, no structure.
    Brute,
}

impl std::str::FromStr for Accel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "rob" => Ok(Accel::Rob),
            "brute" => Ok(Accel::Brute),
            _ => Err(format!("unknown method `{s}`: expected rob or brute")),
        }
    }
}

/// A shadow method with its parameters.
#[derive(Clone, Debug, PartialEq)]
pub enum Method {
    /// No occlusion.
    None,
    /// N point samples per light, each an Embree occlusion ray.
    Sampled {
        /// Samples per light.
        samples: u32,
        /// Their placement.
        sampling: Sampling,
    },
    /// Exact visible intervals, integrated in closed form.
    Analytic {
        /// The clipper's candidate selection.
        accel: Accel,
        /// Buffer resolution and culling (for `Accel::Rob`).
        rob: RobOptions,
    },
}

/// The shadow pass's output: receiver-major arrays, `[receiver * lights + light]`.
#[derive(Clone, Debug, Default)]
pub struct ShadowResult {
    /// Number of lights.
    pub lights: usize,
    /// E(x) for each receiver and light (I0 times the integral; no colour, no albedo).
    pub irradiance: Vec<f64>,
    /// Visible part of the light's length (analytic: ignoring the horizon clip; sampled:
    /// the fraction of samples that see the receiver among those above its horizon).
    pub visible_fraction: Vec<f64>,
    /// Visible intervals of the light parameter, when asked for (analytic only).
    pub intervals: Option<Vec<Vec<[f64; 2]>>>,
    /// Work done.
    pub stats: ShadowStats,
}

/// What the shadow pass did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShadowStats {
    /// Per light: the structure's build statistics, or None where no structure was built
    /// (the light has no occluder, or the method needs none).
    pub builds: Vec<Option<BuildStats>>,
    /// Seconds spent building structures.
    pub build_s: f64,
    /// Seconds spent in the per-receiver work (queries and integration, or ray tracing).
    pub query_s: f64,
    /// Query counters summed over receivers and lights.
    pub counters: QueryCounters,
    /// Shadow rays traced (sampled).
    pub rays: u64,
}
