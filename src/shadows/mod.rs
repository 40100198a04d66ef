//! Shadow methods: for every receiver point and every light, the irradiance E(x) of
//! docs/light-model.md, computed either exactly (visible light intervals from a light clipper,
//! integrated in closed form) or by Embree point sampling.

pub mod analytic;
pub mod groups;
pub mod mounted;
pub mod sampled;

use glam::DVec3;

use crate::rob::RobOptions;
use crate::scene::{RenderSettings, Sampling, Scene, ShadowMode};
use crate::specular::Gloss;
use crate::visibility::{BuildStats, QueryCounters};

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
    /// The glossy lobe (mirror direction of the view, exponent), `Gloss::NONE` for a
    /// purely diffuse receiver: both methods integrate it over the same visible light.
    pub gloss: Gloss,
    /// Embree geometry ID of the triangle the receiver lies on, or
    /// [`crate::embree::NO_EXCLUSION`] for a point on no triangle (probe points): its sampled
    /// shadow rays never hit that triangle (`prim` of geometry `geom`).
    pub geom: u32,
    /// Primitive ID of that triangle within its geometry.
    pub prim: u32,
}

impl Receiver {
    /// A receiver on no particular triangle.
    pub fn free(x: DVec3, n: DVec3, key: u64) -> Receiver {
        Receiver {
            x,
            n,
            key,
            gloss: Gloss::NONE,
            geom: crate::embree::NO_EXCLUSION,
            prim: crate::embree::NO_EXCLUSION,
        }
    }
}

/// Which candidate-selection structure the analytic method clips against.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Selection {
    /// The ray-oriented buffer (sectors x bands).
    Rob,
    /// The light buffer: sectors only (Poulin and Amanatides 1990).
    LightBuffer,
    /// A uniform 3D grid with the light triangle scan-converted through it.
    Grid,
    /// The triangles common to the light buffer's and the grid's candidates.
    Combined,
    /// Every triangle, no structure.
    Brute,
    /// Silhouette events on a ray-oriented buffer over the mesh edges, one occlusion ray
    /// deciding the visible level (`rob::events`).
    Events,
}

impl Selection {
    /// Every method, in report order.
    pub const ALL: [Selection; 6] = [
        Selection::Events,
        Selection::Rob,
        Selection::LightBuffer,
        Selection::Grid,
        Selection::Combined,
        Selection::Brute,
    ];

    /// The selection of every analytic command but `stats` (the paper's comparison of
    /// candidate selections) unless one is named: the one that measures fastest on the real
    /// scenes (docs/results.md, "Performance on real scenes").
    pub const DEFAULT: Selection = Selection::Events;

    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Selection::Rob => "rob",
            Selection::LightBuffer => "lightbuffer",
            Selection::Grid => "grid",
            Selection::Combined => "combined",
            Selection::Brute => "brute",
            Selection::Events => "events",
        }
    }
}

crate::scene::value_enum_by_name!(Selection);

impl std::str::FromStr for Selection {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Selection::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                format!("unknown method `{s}`: expected events, rob, lightbuffer, grid, combined or brute")
            })
    }
}

/// Resolution of the candidate-selection structures.
#[derive(Clone, Debug, PartialEq)]
pub struct SelectionOptions {
    /// The buffer's sectors, bands and culling; the light buffer uses `sectors` too.
    pub rob: RobOptions,
    /// Voxels per axis of the 3D grid (grid and combined).
    pub grid: u32,
    /// Rows of collinear lights share one clipper, built and queried once for the row
    /// (`groups`); off, every light has its own (the paper's comparison, `penumbra stats`).
    /// The visible intervals are the same either way, to rounding.
    pub light_rows: bool,
}

impl Default for SelectionOptions {
    fn default() -> Self {
        SelectionOptions {
            rob: RobOptions::default(),
            grid: crate::limits::DEFAULT_GRID,
            light_rows: true,
        }
    }
}

impl SelectionOptions {
    /// The options of a pass over receivers seen from the scene's camera (render, compare,
    /// stats): the scene's sectors and bands, `grid` voxels a side, and back-face culling
    /// when `cull`, applied only where valid, which needs the eye outside the culled solid
    /// (`Occluders::cullable`), so the eye is the one point named there.
    pub fn for_camera(scene: &Scene, cull: bool, grid: u32) -> SelectionOptions {
        SelectionOptions {
            rob: RobOptions {
                sectors: scene.render.sectors,
                bands: scene.render.bands,
                cull,
                outside: vec![scene.camera.eye],
            },
            grid,
            light_rows: true,
        }
    }

    /// The options of a pass over receivers not seen from the camera (the probe's
    /// points): as `for_camera`, but with no point known to lie outside a culled solid,
    /// so culling, where asked for, trusts that the receivers are outside closed meshes.
    pub fn for_points(scene: &Scene, cull: bool, grid: u32) -> SelectionOptions {
        let mut o = SelectionOptions::for_camera(scene, cull, grid);
        o.rob.outside.clear();
        o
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
        selection: Selection,
        /// Its resolution.
        opts: SelectionOptions,
    },
}

impl Method {
    /// The method a scene's `[render]` settings describe, with the buffer at the scene's
    /// sectors and bands and culling on where valid (the command line's defaults).
    pub fn of_scene(scene: &Scene) -> Method {
        let opts = SelectionOptions::for_camera(
            scene,
            crate::limits::DEFAULT_CULL,
            crate::limits::DEFAULT_GRID,
        );
        Method::of_settings(&scene.render, Selection::DEFAULT, opts)
    }

    /// The method that render settings describe, the analytic one with `selection` at `opts`.
    pub fn of_settings(
        settings: &RenderSettings,
        selection: Selection,
        opts: SelectionOptions,
    ) -> Method {
        match settings.shadows {
            ShadowMode::None => Method::None,
            ShadowMode::Sampled => Method::Sampled {
                samples: settings.samples,
                sampling: settings.sampling,
            },
            ShadowMode::Analytic => Method::Analytic { selection, opts },
        }
    }

    /// The method in words, for summaries: "analytic shadows (ray-oriented buffer, 360 x
    /// 25 cells, back-face culling on)", "sampled shadows (64 stratified points per
    /// light)", "no shadows".
    pub fn describe(&self) -> String {
        match self {
            Method::None => "no shadows (every light unoccluded)".to_string(),
            Method::Sampled { samples, sampling } => format!(
                "sampled shadows ({samples} {} point{} per light, Embree shadow rays)",
                sampling.name(),
                if *samples == 1 { "" } else { "s" }
            ),
            Method::Analytic { selection, opts } => {
                let structure = match selection {
                    Selection::Rob => format!(
                        "ray-oriented buffer, {} x {} cells, back-face culling {}",
                        opts.rob.sectors,
                        opts.rob.bands,
                        if opts.rob.cull { "on" } else { "off" }
                    ),
                    Selection::LightBuffer => format!("light buffer, {} sectors", opts.rob.sectors),
                    Selection::Grid => format!("3D grid, {} voxels a side", opts.grid),
                    Selection::Combined => format!(
                        "light buffer ({} sectors) and 3D grid ({} a side) combined",
                        opts.rob.sectors, opts.grid
                    ),
                    Selection::Brute => "every triangle, no structure".to_string(),
                    Selection::Events => format!(
                        "silhouette events on an edge buffer (the triangle buffer for a light with under {} occluders), {} x {} cells, back-face culling {}",
                        analytic::EVENTS_MIN_TRIANGLES,
                        opts.rob.sectors,
                        opts.rob.bands,
                        if opts.rob.cull { "on" } else { "off" }
                    ),
                };
                format!("analytic shadows (exact visible intervals; {structure})")
            }
        }
    }
}

/// The shadow pass's output: receiver-major arrays, `[receiver * lights + light]`.
#[derive(Clone, Debug, Default)]
pub struct ShadowResult {
    /// Number of lights.
    pub lights: usize,
    /// E(x) for each receiver and light (I0 times the integral; no colour, no albedo).
    pub irradiance: Vec<f64>,
    /// S(x), the glossy term of each receiver and light (I0 times the integral of the
    /// irradiance integrand times the receiver's normalised lobe, `specular`); 0 for a
    /// diffuse receiver. Radiance adds ks * colour * S.
    pub specular: Vec<f64>,
    /// Visible part of the light's length (analytic: ignoring the horizon clip; sampled:
    /// the fraction of samples that see the receiver among those above its horizon).
    pub visible_fraction: Vec<f64>,
    /// Visible intervals of the light parameter, when asked for (analytic only).
    pub intervals: Option<Vec<Vec<[f64; 2]>>>,
    /// Work done.
    pub stats: ShadowStats,
}

impl ShadowResult {
    /// Appends the result of the next receivers (the same lights) to this one: the arrays
    /// are concatenated, the work summed; the build statistics are kept from the first.
    pub fn append(&mut self, next: ShadowResult) {
        if self.irradiance.is_empty() && self.stats.builds.is_empty() {
            *self = next;
            return;
        }
        self.irradiance.extend(next.irradiance);
        self.specular.extend(next.specular);
        self.visible_fraction.extend(next.visible_fraction);
        match (&mut self.intervals, next.intervals) {
            (Some(a), Some(b)) => a.extend(b),
            (a, _) => *a = None,
        }
        self.stats.query_s += next.stats.query_s;
        self.stats.counters += next.stats.counters;
        self.stats.rays += next.stats.rays;
        let add = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (None, None) => None,
            (a, b) => Some(a.unwrap_or(0.0) + b.unwrap_or(0.0)),
        };
        self.stats.select_s = add(self.stats.select_s, next.stats.select_s);
        self.stats.visible_s = add(self.stats.visible_s, next.stats.visible_s);
    }
}

/// How a shadow pass runs, beyond the method itself: what it keeps, where the irradiance
/// kernel is evaluated, what it times and whom it tells of its progress. The default is
/// the renderer's pass.
#[derive(Clone, Copy)]
pub struct PassOptions<'a> {
    /// Keep each receiver's visible intervals (analytic only; `ShadowResult::intervals`).
    pub keep_intervals: bool,
    /// Where to evaluate the irradiance kernel of receiver i, when not at its position
    /// `x` (the probe tests visibility from the offset point and integrates at the point
    /// as given); `x` is always where visibility is tested from.
    pub kernel_at: Option<&'a [DVec3]>,
    /// Also time a selection-only and a visibility-only pass over every receiver and
    /// light, after the full pass (analytic only; `ShadowStats::select_s`, `visible_s`).
    /// The results are those of the full pass, unchanged.
    pub split_timing: bool,
    /// The most bytes of buffer cells laid out at once (analytic with the buffer; see
    /// `analytic::CELL_BUDGET_BYTES`).
    pub cell_budget_bytes: usize,
    /// Called with (receiver-light pairs done, pairs in all) as the pass advances.
    pub progress: &'a (dyn Fn(u64, u64) + Sync),
    /// Polled between batches of receivers (and, analytic, between lights): once it returns
    /// true the pass stops where it is and its result is incomplete, for the caller that
    /// asked to discard (`render::shadow_pass_cancellable` returns `RenderError::Cancelled`).
    pub cancel: &'a (dyn Fn() -> bool + Sync),
    /// The occlusion ray of the events method (`Selection::Events`): Embree's in a render
    /// (`sampled::EmbreeOcclusion`); None, the exact segment test against the light's
    /// occluders (for probes and tests: a cost linear in the triangles).
    pub occlusion: Option<&'a dyn crate::visibility::Occlusion>,
}

impl Default for PassOptions<'_> {
    fn default() -> Self {
        PassOptions {
            keep_intervals: false,
            kernel_at: None,
            split_timing: false,
            cell_budget_bytes: analytic::CELL_BUDGET_BYTES,
            progress: &|_, _| {},
            cancel: &|| false,
            occlusion: None,
        }
    }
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
    /// Seconds of the selection-only pass (`PassOptions::split_timing`): every receiver
    /// and light's candidate selection, without clipping or integration.
    pub select_s: Option<f64>,
    /// Seconds of the visibility-only pass (`PassOptions::split_timing`): selection and
    /// clipping, without integration.
    pub visible_s: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn methods_are_described_in_words() {
        let a = Method::Analytic {
            selection: Selection::Rob,
            opts: SelectionOptions::default(),
        };
        assert_eq!(
            a.describe(),
            "analytic shadows (exact visible intervals; ray-oriented buffer, 360 x 25 cells, back-face culling off)"
        );
        let s = Method::Sampled {
            samples: 64,
            sampling: Sampling::Stratified,
        };
        assert_eq!(
            s.describe(),
            "sampled shadows (64 stratified points per light, Embree shadow rays)"
        );
        assert!(!Method::None.describe().contains('{'));
    }
}
