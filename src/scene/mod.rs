//! Scenes: the plain description types that loaders produce and the renderer consumes.
//!
//! A scene is loaded once (`load`), and is then immutable. Triangle vertices are stored as
//! `f32`, exactly as Embree holds them: the analytic side converts them to `f64` exactly, so
//! that both shadow methods see the same occluders.

// The face: building and loading a scene, its generators and textures. The loader's
// stages (the serde description, the arity pass, the OBJ/MTL readers and their number
// table, the command-line overrides) stay public for the loader's tests, the fuzz targets
// and the binary, hidden from the documentation.
pub mod builder;
pub mod generators;
pub mod load;
pub mod texture;

#[doc(hidden)]
pub mod arity;
#[doc(hidden)]
pub mod desc;
#[doc(hidden)]
pub mod fields;
#[doc(hidden)]
pub mod mtl;
#[doc(hidden)]
pub mod obj;
#[doc(hidden)]
pub mod overrides;

pub use builder::SceneBuilder;
pub use load::{load, load_str, SceneError};

use std::sync::Arc;

use glam::DVec3;

use crate::light::LinearLight;
pub use texture::Texture;

/// Largest accepted specular exponent (`shininess`, MTL `Ns`): the glossy integral is
/// tested up to it (light.rs), and a lobe narrower than ~1/sqrt(10^4) rad is a mirror.
pub const MAX_SHININESS: f64 = 10_000.0;

/// A triangle mesh as both shadow methods see it.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Name for messages: the OBJ object name, the generator kind or `triangles`.
    pub name: String,
    /// Vertex positions relative to the scene's `origin`.
    pub positions: Vec<[f32; 3]>,
    /// Shading normals (unit length), when the mesh has them: per vertex (aligned with
    /// `positions`) when `normal_indices` is empty, else per face corner through it.
    pub normals: Option<Vec<[f32; 3]>>,
    /// Per-corner indices into `normals`, one triple per triangle; empty: `indices`.
    /// Corners of one position may carry different normals (hard edges stay hard).
    pub normal_indices: Vec<[u32; 3]>,
    /// Texture coordinates (OBJ `vt`), when the mesh has a texture and them.
    pub uvs: Option<Vec<[f32; 2]>>,
    /// Per-corner indices into `uvs`, one triple per triangle; empty: `indices`.
    pub uv_indices: Vec<[u32; 3]>,
    /// Triangles, as indices into `positions`.
    pub indices: Vec<[u32; 3]>,
    /// Diffuse albedo, linear RGB in [0, 1] (where there is no texture).
    pub albedo: [f32; 3],
    /// Diffuse texture (MTL `map_Kd`), replacing `albedo` where the mesh has `uvs`.
    pub texture: Option<Arc<Texture>>,
    /// Specular colour ks, linear RGB in [0, 1] (0: no glossy term).
    pub specular: [f32; 3],
    /// Phong exponent of the glossy lobe, in [0, MAX_SHININESS].
    pub shininess: f32,
    /// True only when the mesh is known to be closed and consistently oriented (outward
    /// normals by the right-hand rule). Back-face culling in the buffer is applied to
    /// closed meshes only: on open geometry it would change the answer.
    pub closed: bool,
}

impl Mesh {
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len()
    }

    /// True when every edge is shared by exactly two triangles that traverse it in
    /// opposite directions: a closed, consistently oriented (2-manifold) surface. Outward
    /// or inward orientation is told apart by the sign of `signed_volume`.
    pub fn is_closed_manifold(&self) -> bool {
        if self.indices.is_empty() {
            return false;
        }
        // Directed edges as sorted u64 keys (from << 32 | to): a closed oriented surface has
        // each directed edge exactly once and its reverse exactly once. Sorting beats a hash
        // map at 10^6 triangles (docs/performance-log.md, "Closed-mesh check").
        let mut edges: Vec<u64> = Vec::with_capacity(self.indices.len() * 3);
        for t in &self.indices {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if a == b {
                    return false;
                }
                edges.push((a as u64) << 32 | b as u64);
            }
        }
        edges.sort_unstable();
        if edges.windows(2).any(|w| w[0] == w[1]) {
            return false;
        }
        edges
            .iter()
            .all(|&e| edges.binary_search(&e.rotate_right(32)).is_ok())
    }

    /// Signed volume enclosed by the triangles (positive for outward orientation of a
    /// closed mesh), in f64.
    pub fn signed_volume(&self) -> f64 {
        let mut v = 0.0;
        for i in 0..self.indices.len() {
            let [a, b, c] = self
                .triangle(i)
                .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64));
            v += a.dot(b.cross(c));
        }
        v / 6.0
    }

    /// The shading normals of triangle `i`'s corners, when the mesh has normals.
    #[inline]
    pub fn corner_normals(&self, i: usize) -> Option<[[f32; 3]; 3]> {
        let ns = self.normals.as_ref()?;
        let idx = self.normal_indices.get(i).unwrap_or(&self.indices[i]);
        Some(idx.map(|k| ns[k as usize]))
    }

    /// The texture coordinates of triangle `i`'s corners, when the mesh has them.
    #[inline]
    pub fn corner_uvs(&self, i: usize) -> Option<[[f32; 2]; 3]> {
        let uvs = self.uvs.as_ref()?;
        let idx = self.uv_indices.get(i).unwrap_or(&self.indices[i]);
        Some(idx.map(|k| uvs[k as usize]))
    }

    /// The diffuse albedo at barycentrics (u, v) of triangle `i` (Embree's: the point is
    /// (1 - u - v) v0 + u v1 + v v2): the texture where there is one, else `albedo`.
    #[inline]
    pub fn albedo_at(&self, i: usize, u: f64, v: f64) -> [f32; 3] {
        match (&self.texture, self.corner_uvs(i)) {
            (Some(t), Some([a, b, c])) => {
                let w = 1.0 - u - v;
                let s = w * a[0] as f64 + u * b[0] as f64 + v * c[0] as f64;
                let r = w * a[1] as f64 + u * b[1] as f64 + v * c[1] as f64;
                // An image that could not be decoded was warned about: its colour instead.
                t.sample(s, r).unwrap_or(self.albedo)
            }
            _ => self.albedo,
        }
    }

    /// The three vertices of triangle `i`.
    pub fn triangle(&self, i: usize) -> [[f32; 3]; 3] {
        let [a, b, c] = self.indices[i];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }
}

/// A pinhole camera.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub eye: DVec3,
    /// Point the camera looks at.
    pub look_at: DVec3,
    /// Up direction (need not be orthogonal to the view direction).
    pub up: DVec3,
    /// Vertical field of view in degrees, in (0, 180).
    pub fov_deg: f64,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

/// How shadows are computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ShadowMode {
    /// No occlusion: every light is fully visible (horizon clip still applies).
    None,
    /// N point samples per light, each an Embree occlusion ray.
    Sampled,
    /// Exact visible light segments, integrated in closed form.
    Analytic,
}

/// Placement of the N sample points on a light (docs/light-model.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Sampling {
    /// One jittered point in each of N equal strata.
    Stratified,
    /// The midpoint of each stratum (deterministic).
    Regular,
    /// N independent uniform points.
    Random,
}

impl ShadowMode {
    /// Every mode, in the order the CLI lists them.
    pub const ALL: [ShadowMode; 3] = [ShadowMode::None, ShadowMode::Sampled, ShadowMode::Analytic];

    /// The name used in scene files, on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            ShadowMode::None => "none",
            ShadowMode::Sampled => "sampled",
            ShadowMode::Analytic => "analytic",
        }
    }
}

impl Sampling {
    /// Every placement, in the order the CLI lists them.
    pub const ALL: [Sampling; 3] = [Sampling::Stratified, Sampling::Regular, Sampling::Random];

    /// The name used in scene files, on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Sampling::Stratified => "stratified",
            Sampling::Regular => "regular",
            Sampling::Random => "random",
        }
    }
}

/// Command-line values by the types' own names (`name`), so that each name is spelt once
/// (with the `cli` feature; nothing without it).
macro_rules! value_enum_by_name {
    ($($t:ty),*) => {$(
        #[cfg(feature = "cli")]
        impl clap::ValueEnum for $t {
            fn value_variants<'a>() -> &'a [Self] {
                &<$t>::ALL
            }
            fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
                Some(clap::builder::PossibleValue::new(self.name()))
            }
        }
    )*};
}
pub(crate) use value_enum_by_name;
value_enum_by_name!(ShadowMode, Sampling);

/// Render settings, from the scene's `[render]` table, overridable on the command line.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    /// Shadow method.
    pub shadows: ShadowMode,
    /// Samples per light for `sampled`.
    pub samples: u32,
    /// Sample placement for `sampled`.
    pub sampling: Sampling,
    /// Buffer sectors (theta resolution) for `analytic`.
    pub sectors: u32,
    /// Buffer bands (phi/psi resolution) for `analytic`.
    pub bands: u32,
    /// Primary samples per pixel (a perfect square gives a regular grid of subpixels).
    pub spp: u32,
    /// Constant ambient term added to the diffuse shading, linear RGB.
    pub ambient: [f32; 3],
    /// Background radiance for rays that miss, linear RGB.
    pub background: [f32; 3],
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            // The exact shadows are the product's main job: analytic unless asked otherwise.
            shadows: ShadowMode::Analytic,
            samples: crate::limits::DEFAULT_SAMPLES,
            sampling: Sampling::Stratified,
            sectors: crate::limits::DEFAULT_SECTORS,
            bands: crate::limits::DEFAULT_BANDS,
            spp: 1,
            ambient: [0.0; 3],
            background: [0.0; 3],
        }
    }
}

/// A loaded scene.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The camera.
    pub camera: Camera,
    /// The linear lights.
    pub lights: Vec<LinearLight>,
    /// The meshes, each with its material.
    pub meshes: Vec<Mesh>,
    /// Render settings from the file.
    pub render: RenderSettings,
    /// World position of the meshes' frame: mesh vertices are stored in f32 relative to it
    /// (the loader puts it at the centre of the geometry), so that a scene far from the world
    /// origin keeps its precision. Lights, camera and receivers are in world f64.
    pub origin: DVec3,
}

impl Scene {
    /// The world position of a stored (origin-relative) vertex.
    pub fn world(&self, p: [f32; 3]) -> DVec3 {
        self.origin + DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
    }

    /// The distinct textures of the meshes (one per file: meshes share them), in mesh order.
    pub fn textures(&self) -> Vec<&Arc<Texture>> {
        let mut out: Vec<&Arc<Texture>> = Vec::new();
        for t in self.meshes.iter().filter_map(|m| m.texture.as_ref()) {
            if !out.iter().any(|u| Arc::ptr_eq(u, t)) {
                out.push(t);
            }
        }
        out
    }

    /// Decodes every texture not yet decoded (after the memory estimate that counts them
    /// has been checked): one warning for each that cannot be, whose meshes then use their
    /// Kd colour. A failure is sent to `log::warn!` once, when it happens.
    pub fn decode_textures(&self) -> Vec<String> {
        self.textures()
            .into_iter()
            .filter_map(|t| t.decode().err().map(|why| t.warning(why)))
            .collect()
    }

    /// Total number of triangles over all meshes.
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(Mesh::triangle_count).sum()
    }

    /// Axis-aligned bounds of the meshes' vertices (world space), as (min, max); inverted
    /// (infinite) when there is no vertex.
    pub fn mesh_bounds(&self) -> (DVec3, DVec3) {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for m in &self.meshes {
            for p in &m.positions {
                let p = self.origin + DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        (lo, hi)
    }

    /// Axis-aligned bounds of all vertices and light endpoints, as (min, max).
    pub fn bounds(&self) -> (DVec3, DVec3) {
        let (mut lo, mut hi) = self.mesh_bounds();
        for l in &self.lights {
            lo = lo.min(l.a).min(l.b);
            hi = hi.max(l.a).max(l.b);
        }
        (lo, hi)
    }
}
