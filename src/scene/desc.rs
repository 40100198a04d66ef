//! The serde description of a scene file, exactly as written (see `docs/scene-format.md`).
//!
//! Every table denies unknown keys, so that a misspelled key is an error rather than a
//! silently ignored setting. Values that are validated after parsing are wrapped in
//! `toml::Spanned`, so that the error can name their line. Every fixed-length array is a
//! [`Fixed`], which keeps how many elements the file wrote: this description is the one
//! schema, and `arity::check` walks it to refuse a longer array at its line.

use std::fmt;
use std::marker::PhantomData;

use serde::de::{self, IgnoredAny, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer};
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
    pub eye: Spanned<Vec3>,
    /// Point looked at.
    pub look_at: Spanned<Vec3>,
    /// Up direction, default `[0, 0, 1]`.
    pub up: Option<Spanned<Vec3>>,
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
    pub a: Spanned<Vec3>,
    /// Second endpoint.
    pub b: Spanned<Vec3>,
    /// Linear RGB colour, default white.
    pub color: Option<Spanned<Vec3>>,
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
    pub triangles: Option<Spanned<Vec<Spanned<TriangleDesc>>>>,
    /// Generator kind.
    pub generator: Option<Spanned<String>>,
    /// Generator parameters.
    pub params: Option<Spanned<toml::Table>>,
    /// Vertex positions of an indexed mesh (with `indices`).
    pub vertices: Option<Spanned<Vec<Spanned<Vec3>>>>,
    /// Triangles of an indexed mesh, as 0-based indices into `vertices`.
    pub indices: Option<Spanned<Vec<Spanned<Fixed<u32, 3>>>>>,
    /// Per-vertex shading normals of an indexed mesh (one per vertex).
    pub normals: Option<Spanned<Vec<Spanned<Vec3>>>>,
    /// Per-vertex texture coordinates of an indexed mesh (one per vertex, OBJ convention:
    /// v = 0 at the image's bottom).
    pub uvs: Option<Spanned<Vec<Spanned<Fixed<f64, 2>>>>>,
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
    pub rotate_deg: Option<Spanned<Vec3>>,
    /// Translation, applied last.
    pub translate: Option<Spanned<Vec3>>,
}

/// `scale = s` or `scale = [sx, sy, sz]`.
#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(untagged, expecting = "a number or an array of 3 numbers")]
pub enum Scale {
    /// The same factor on every axis.
    Uniform(f64),
    /// One factor per axis. A plain array, not a [`Fixed`]: inside an untagged enum serde
    /// buffers the value and refuses a longer array itself ("a number or an array of 3
    /// numbers").
    PerAxis([f64; 3]),
}

/// `material = { ... }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialDesc {
    /// Diffuse albedo, linear RGB in [0, 1].
    pub albedo: Option<Spanned<Vec3>>,
    /// Specular colour ks, linear RGB in [0, 1].
    pub specular: Option<Spanned<Vec3>>,
    /// Phong exponent, in [0, 10000].
    pub shininess: Option<Spanned<f64>>,
    /// Diffuse texture (PNG or JPEG, sRGB), relative to the scene file's folder, read
    /// with the mesh's `uvs`; it replaces `albedo`, which stays the colour used should the
    /// image not decode.
    pub texture: Option<Spanned<String>>,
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
    pub ambient: Option<Spanned<Vec3>>,
    /// Background radiance.
    pub background: Option<Spanned<Vec3>>,
}

/// A fixed-length array of the scene file (`[x, y, z]`, a triangle's three vertices): its
/// first `N` elements, and how many the file wrote. serde's own `[T; N]` reads the first
/// `N` elements of a longer array and drops the rest, so `eye = [0, -5, 2, "x"]` would be
/// read as its first three; this type counts the rest (whatever their type) so that
/// `arity::check` refuses it. Fewer than `N` elements is serde's error, as for `[T; N]`.
/// Dereferences to the array; prints as the array.
#[derive(Clone, Copy, PartialEq)]
pub struct Fixed<T, const N: usize> {
    /// The first `N` elements.
    pub items: [T; N],
    /// How many elements the file wrote, at least `N`.
    pub len: usize,
}

/// `[x, y, z]`.
pub type Vec3 = Fixed<f64, 3>;

/// One inline triangle, three `[x, y, z]` vertices with their spans.
pub type TriangleDesc = Fixed<Spanned<Vec3>, 3>;

impl<T, const N: usize> std::ops::Deref for Fixed<T, N> {
    type Target = [T; N];
    fn deref(&self) -> &[T; N] {
        &self.items
    }
}

impl<T: fmt::Debug, const N: usize> fmt::Debug for Fixed<T, N> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.items.fmt(f)
    }
}

impl<'de, T: Deserialize<'de>, const N: usize> Deserialize<'de> for Fixed<T, N> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct FixedVisitor<T, const N: usize>(PhantomData<T>);

        impl<'de, T: Deserialize<'de>, const N: usize> Visitor<'de> for FixedVisitor<T, N> {
            type Value = Fixed<T, N>;

            // serde's words for `[T; N]`, so that a short array reads as it did.
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "an array of length {N}")
            }

            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut items = Vec::with_capacity(N);
                for i in 0..N {
                    match seq.next_element()? {
                        Some(x) => items.push(x),
                        None => return Err(de::Error::invalid_length(i, &self)),
                    }
                }
                let mut len = N;
                while seq.next_element::<IgnoredAny>()?.is_some() {
                    len += 1;
                }
                let Ok(items) = items.try_into() else {
                    unreachable!("exactly N elements were read")
                };
                Ok(Fixed { items, len })
            }
        }

        d.deserialize_tuple(N, FixedVisitor(PhantomData))
    }
}
