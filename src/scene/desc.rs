//! The serde description of a scene file, exactly as written (see `docs/scene-format.md`).
//!
//! Every table denies unknown keys, so that a misspelled key is an error rather than a
//! silently ignored setting. Values that are validated after parsing are wrapped in
//! `toml::Spanned`, so that the error can name their line.

use serde::Deserialize;
use toml::Spanned;

use crate::light::Emission;
use crate::scene::{Sampling, ShadowMode};

/// The whole scene file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDesc {
    /// `[camera]`.
    pub camera: Spanned<CameraDesc>,
    /// `[[light]]` entries.
    #[serde(default)]
    pub light: Vec<Spanned<LightDesc>>,
    /// `[[mesh]]` entries.
    #[serde(default)]
    pub mesh: Vec<Spanned<MeshDesc>>,
    /// `[render]`.
    #[serde(default)]
    pub render: Option<RenderDesc>,
}

/// `[camera]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    /// Eye position.
    pub eye: Spanned<[f64; 3]>,
    /// Point looked at.
    pub look_at: Spanned<[f64; 3]>,
    /// Up direction, default `[0, 0, 1]`.
    pub up: Option<Spanned<[f64; 3]>>,
    /// Vertical field of view in degrees, default 40.
    pub fov_deg: Option<Spanned<f64>>,
    /// Image width in pixels.
    pub width: Spanned<u32>,
    /// Image height in pixels.
    pub height: Spanned<u32>,
}

/// One `[[light]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightDesc {
    /// First endpoint.
    pub a: Spanned<[f64; 3]>,
    /// Second endpoint.
    pub b: Spanned<[f64; 3]>,
    /// Linear RGB colour, default white.
    pub color: Option<Spanned<[f64; 3]>>,
    /// I0, per unit length, default 1.
    pub intensity: Option<Spanned<f64>>,
    /// Emission profile, default isotropic.
    pub emission: Option<Emission>,
    /// Display radius of the lamp, >= 0 (0: not drawn), default 1% of the length.
    pub radius: Option<Spanned<f64>>,
}

/// One `[[mesh]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshDesc {
    /// Path of an OBJ file, relative to the scene file's directory.
    pub obj: Option<Spanned<String>>,
    /// Inline triangles.
    pub triangles: Option<Spanned<Vec<[[f64; 3]; 3]>>>,
    /// Generator kind.
    pub generator: Option<Spanned<String>>,
    /// Generator parameters.
    pub params: Option<Spanned<toml::Table>>,
    /// Placement.
    pub transform: Option<TransformDesc>,
    /// Material override.
    pub material: Option<MaterialDesc>,
    /// Crease angle in degrees for generated normals (meshes without normals), in
    /// [0, 180]; 0 keeps the mesh flat. Default `load::DEFAULT_SMOOTH_ANGLE_DEG`.
    pub smooth_angle_deg: Option<Spanned<f64>>,
}

/// `transform = { ... }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransformDesc {
    /// Uniform or per-axis scale, applied first.
    pub scale: Option<Spanned<Scale>>,
    /// Rotations in degrees about x, then y, then z, applied second.
    pub rotate_deg: Option<Spanned<[f64; 3]>>,
    /// Translation, applied last.
    pub translate: Option<Spanned<[f64; 3]>>,
}

/// `scale = s` or `scale = [sx, sy, sz]`.
#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(untagged, expecting = "a number or an array of 3 numbers")]
pub enum Scale {
    /// The same factor on every axis.
    Uniform(f64),
    /// One factor per axis.
    PerAxis([f64; 3]),
}

/// `material = { ... }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialDesc {
    /// Diffuse albedo, linear RGB in [0, 1].
    pub albedo: Option<Spanned<[f64; 3]>>,
    /// Specular colour ks, linear RGB in [0, 1].
    pub specular: Option<Spanned<[f64; 3]>>,
    /// Phong exponent, in [0, 10000].
    pub shininess: Option<Spanned<f64>>,
}

/// `[render]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderDesc {
    /// Shadow method.
    pub shadows: Option<ShadowMode>,
    /// Samples per light.
    pub samples: Option<Spanned<u32>>,
    /// Sample placement.
    pub sampling: Option<Sampling>,
    /// Buffer sectors.
    pub sectors: Option<Spanned<u32>>,
    /// Buffer bands.
    pub bands: Option<Spanned<u32>>,
    /// Primary samples per pixel.
    pub spp: Option<Spanned<u32>>,
    /// Ambient term.
    pub ambient: Option<Spanned<[f64; 3]>>,
    /// Background radiance.
    pub background: Option<Spanned<[f64; 3]>>,
}
