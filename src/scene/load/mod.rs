//! The scene loader: TOML scene files (`docs/scene-format.md`) with inline triangles,
//! OBJ/MTL files and procedural generators.
//!
//! Every error names the scene file, the line and column of the offending value where
//! there is one, the table it belongs to (`light 2`, `mesh 1`, ...) and what was expected:
//!
//! ```text
//! scenes/x.toml:12:5: light 2: light has zero length (a = b = [0.0, 0.0, 3.0]): expected two distinct endpoints
//! ```
//!
//! One phase a file: `error` (locations and error kinds), `values` (checks shared by the
//! tables), `camera`, `light`, `settings` (`[render]`), `mesh` (a mesh's source, materials
//! and placement), `transform`, `weld` (welding, degenerate triangles, normals); this file
//! reads the document and runs them in order.

use super::desc::{
    CameraDesc, LightDesc, MeshDesc, RenderDesc, Scale, SceneDesc, TransformDesc, TriangleDesc,
    Vec3,
};
use super::generators::{self, GeneratorError};
use super::obj;
use super::texture::TextureRef;
use super::{Camera, Mesh, RenderSettings, Scene, Texture, MAX_SHININESS};
use crate::light::{Emission, LightError, LinearLight};
pub use crate::limits::{
    MAX_BUFFER_CELLS, MAX_PIXELS, MAX_SAMPLES, MAX_SECTORS_OR_BANDS, MAX_SIDE, MAX_SPP,
};
use glam::{DMat3, DVec3};
use std::collections::HashMap;
use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use toml::Spanned;

mod camera;
mod error;
mod light;
mod mesh;
mod settings;
mod transform;
mod values;
mod weld;

use camera::*;
pub use error::*;
use light::*;
use mesh::*;
use settings::*;
use transform::*;
use values::*;
pub use weld::*;

/// Largest accepted number of triangles in a scene, over all meshes.
pub const MAX_SCENE_TRIANGLES: u64 = generators::MAX_TRIANGLES;

/// Largest coordinate magnitude of the eye, look_at and every placed vertex: Embree traces
/// in f32 and multiplies coordinates (edge cross products, dot products with the ray), so
/// their squares, summed, must stay below f32's 3.4e38; 1e18 squared is 1e36.
pub const MAX_COORDINATE: f64 = 1e18;

/// Albedo of meshes that have neither a scene material nor an MTL Kd.
pub const DEFAULT_ALBEDO: [f32; 3] = [0.8, 0.8, 0.8];

/// Default crease angle for generated normals: faces meeting at more than this stay a hard
/// edge (a box stays a box), finer tessellation (a scanned dragon) renders smooth. The
/// common choice of modelling tools (Blender's auto smooth).
pub const DEFAULT_SMOOTH_ANGLE_DEG: f64 = 30.0;

/// Phong exponent where neither the scene nor the MTL gives one (used only with a
/// nonzero specular colour).
pub const DEFAULT_SHININESS: f64 = 32.0;

/// What the loader did besides building the scene.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadReport {
    /// Degenerate triangles skipped, over all meshes.
    pub skipped_degenerate: usize,
    /// For each mesh of the scene, in order: its name and how many degenerate triangles
    /// were skipped in it.
    pub per_mesh: Vec<(String, usize)>,
    /// Every warning, as also sent to `log::warn!`.
    pub warnings: Vec<String>,
}

/// Loads the scene file at `path` (warnings go to `log::warn!`).
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    load_with_report(path).map(|(scene, _)| scene)
}

/// Loads the scene file at `path` and reports skipped triangles and warnings.
pub fn load_with_report(path: &Path) -> Result<(Scene, LoadReport), SceneError> {
    let io_err = |kind| SceneError {
        file: path.to_path_buf(),
        location: None,
        context: None,
        kind: Box::new(kind),
    };
    if path.is_dir() {
        return Err(io_err(ErrorKind::NotAFile));
    }
    let text = crate::files::read_text(path, crate::files::MAX_SCENE_BYTES)
        .map_err(|e| io_err(ErrorKind::Io(e)))?;
    let base = path.parent().unwrap_or(Path::new(""));
    load_str_with_report(&text, base, path)
}

/// Loads a scene from `text`; relative paths are resolved against `base_dir`, and
/// `file_name` is used in messages.
pub fn load_str(text: &str, base_dir: &Path, file_name: &Path) -> Result<Scene, SceneError> {
    load_str_with_report(text, base_dir, file_name).map(|(scene, _)| scene)
}

/// `load_str`, with the report.
pub fn load_str_with_report(
    text: &str,
    base_dir: &Path,
    file_name: &Path,
) -> Result<(Scene, LoadReport), SceneError> {
    load_with_arrays(text, base_dir, file_name, &[])
}

/// The arrays of an indexed mesh handed to the loader beside the scene text (by
/// [`super::SceneBuilder::build`]), so that large meshes are not written out and parsed
/// back: mesh `mesh` (0-based) of the text has no geometry key and these as its
/// `vertices`, `indices`, `normals` and `uvs`, checked exactly as those keys are.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshArrays {
    /// The `[[mesh]]` entry they belong to, 0-based.
    pub mesh: usize,
    /// `vertices`.
    pub vertices: Vec<[f64; 3]>,
    /// `indices`.
    pub indices: Vec<[u32; 3]>,
    /// `normals`.
    pub normals: Option<Vec<[f64; 3]>>,
    /// `uvs`.
    pub uvs: Option<Vec<[f64; 2]>>,
}

/// [`load_str_with_report`] with the arrays of some indexed meshes given beside the text.
pub fn load_with_arrays(
    text: &str,
    base_dir: &Path,
    file_name: &Path,
    arrays: &[MeshArrays],
) -> Result<(Scene, LoadReport), SceneError> {
    let cx = Cx {
        text,
        file: file_name,
    };
    if let Err(e) = text.parse::<toml::Table>() {
        return Err(cx.toml_error(&e, true));
    }
    let desc: SceneDesc = toml::from_str(text).map_err(|e| cx.toml_error(&e, false))?;
    if let Err((span, message)) = super::arity::check(&desc) {
        let context = cx.context_at(span.start);
        return Err(cx.err(Some(span), context, ErrorKind::Invalid(message)));
    }
    let mut report = LoadReport::default();

    let camera = camera(&cx, &desc.camera)?;
    if desc.light.is_empty() {
        return Err(cx.err(
            None,
            None,
            ErrorKind::Invalid(
                "no light: expected at least one [[light]] table with endpoints a and b".into(),
            ),
        ));
    }
    let mut lights = Vec::with_capacity(desc.light.len());
    for (i, l) in desc.light.iter().enumerate() {
        lights.push(light(&cx, i, l)?);
    }
    if desc.mesh.is_empty() {
        return Err(cx.err(
            None,
            None,
            ErrorKind::Invalid(
                "no mesh: expected at least one [[mesh]] table (obj, triangles or generator)"
                    .into(),
            ),
        ));
    }
    let mut pending = Vec::with_capacity(desc.mesh.len());
    let mut total = 0u64;
    for (i, m) in desc.mesh.iter().enumerate() {
        let given = arrays.iter().find(|a| a.mesh == i);
        let p = mesh(&cx, base_dir, i, m, given, &mut report)?;
        // A scene-wide bound, checked after each mesh (each is bounded by the generators'
        // and the OBJ reader's own limits), so that many large meshes cannot exhaust memory.
        total += p.raws.iter().map(|r| r.indices.len() as u64).sum::<u64>();
        if total > MAX_SCENE_TRIANGLES {
            return Err(cx.err(
                Some(p.span.clone()),
                Some(p.ctx.clone()),
                ErrorKind::Invalid(format!(
                    "the scene would hold {total} triangles: expected at most {MAX_SCENE_TRIANGLES} in all"
                )),
            ));
        }
        pending.push(p);
    }
    // Every mesh is checked before any is placed: the scene's centre depends on all of them,
    // and one far away would otherwise be blamed on another whose vertices it collapses.
    for p in &pending {
        let (reach, overflow) = p.reach();
        if overflow || reach > MAX_COORDINATE {
            let why = if overflow {
                "some vertices overflow to infinity after the transform".to_string()
            } else {
                format!("its vertices reach {reach:e} after the transform")
            };
            return Err(cx.invalid(
                p.span.clone(),
                &p.ctx,
                format!(
                    "{why}: expected coordinates within +-{MAX_COORDINATE:e} (Embree traces in f32)"
                ),
            ));
        }
    }
    // Vertices are stored in f32 relative to the centre of the placed geometry, so that a
    // scene far from the world origin keeps the precision of one near it.
    let (lo, hi) = pending.iter().map(PendingMesh::bounds).fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(a, b), (c, d)| (a.min(c), b.max(d)),
    );
    // Caught here with the line, as the renderer would refuse the scene without one.
    for (i, (light, d)) in lights.iter().zip(&desc.light).enumerate() {
        if let Err(e) = light.check_reach(lo, hi) {
            let ctx = format!("light {}", i + 1);
            return Err(cx.err(Some(d.get_ref().b.span()), Some(ctx), ErrorKind::Light(e)));
        }
    }
    let origin = if lo.is_finite() && hi.is_finite() {
        0.5 * (lo + hi)
    } else {
        DVec3::ZERO
    };
    let mut meshes = Vec::new();
    let mut textures = TextureCache::new();
    for p in pending {
        place(&cx, p, origin, &mut meshes, &mut report, &mut textures)?;
    }
    let render = render(&cx, desc.render.as_ref())?;
    for w in &report.warnings {
        log::warn!("{w}");
    }
    Ok((
        Scene {
            camera,
            lights,
            meshes,
            render,
            origin,
        },
        report,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sin_cos_exact_at_right_angles() {
        assert_eq!(sin_cos_deg(90.0), (1.0, 0.0));
        assert_eq!(sin_cos_deg(-90.0), (-1.0, 0.0));
        assert_eq!(sin_cos_deg(540.0), (0.0, -1.0));
    }

    #[test]
    fn location_counts_lines_and_chars() {
        let cx = Cx {
            text: "a\nbé c\n",
            file: Path::new("x"),
        };
        assert_eq!(cx.location(0), Location { line: 1, column: 1 });
        assert_eq!(cx.location(6), Location { line: 2, column: 4 });
    }

    #[test]
    fn context_counts_array_tables() {
        let text =
            "[camera]\nx=1\n[[light]]\na=1\n[[light]]\nb=2\n[[mesh]]\n[mesh.transform]\nq=1\n\
                    [[mesh]] # two\nt = [\n  [[0, 0, 0], [1, 0, 0], [0, 1, 0]],\n]\nz=1\n";
        let cx = Cx {
            text,
            file: Path::new("x"),
        };
        assert_eq!(
            cx.context_at(text.find("b=2").unwrap()).as_deref(),
            Some("light 2")
        );
        assert_eq!(
            cx.context_at(text.find("q=1").unwrap()).as_deref(),
            Some("mesh 1: transform")
        );
        assert_eq!(
            cx.context_at(text.find("z=1").unwrap()).as_deref(),
            Some("mesh 2")
        );
        assert_eq!(
            cx.context_at(text.find("x=1").unwrap()).as_deref(),
            Some("camera")
        );
    }

    #[test]
    fn collinear_and_zero_area_are_degenerate() {
        assert!(degenerate([[0.0; 3], [1.0, 2.0, 3.0], [2.0, 4.0, 6.0]]));
        assert!(degenerate([[0.0; 3], [0.0; 3], [1.0, 0.0, 0.0]]));
        assert!(degenerate([
            [f32::NAN, 0.0, 0.0],
            [0.0; 3],
            [1.0, 0.0, 0.0]
        ]));
        assert!(!degenerate([[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]));
    }
}
