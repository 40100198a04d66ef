//! The scene loader: TOML scene files (`README.md`) with inline triangles,
//! OBJ/MTL files and procedural generators.
//!
//! Every error names the scene file, the line and column of the offending value where
//! there is one, the table it belongs to (`light 2`, `mesh 1`, ...) and what was expected:
//!
//! ```text
//! scenes/x.toml:12:5: light 2: light has zero length (a = b = [0.0, 0.0, 3.0]): expected two distinct endpoints
//! ```

use std::collections::HashMap;
use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{DMat3, DVec3};
use toml::Spanned;

use super::desc::{CameraDesc, LightDesc, MeshDesc, RenderDesc, Scale, SceneDesc, TransformDesc};
use super::generators::{self, GeneratorError};
use super::obj;
use super::{Camera, Mesh, RenderSettings, Scene, Texture, MAX_SHININESS};
use crate::light::{Emission, LightError, LinearLight};

pub use crate::limits::{
    MAX_BUFFER_CELLS, MAX_PIXELS, MAX_SAMPLES, MAX_SECTORS_OR_BANDS, MAX_SIDE, MAX_SPP,
};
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

/// A line and column in the scene file, both 1-based (the column counts characters).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Location {
    /// Line, from 1.
    pub line: usize,
    /// Column, from 1.
    pub column: usize,
}

/// What went wrong; `SceneError` adds where.
#[derive(Debug, thiserror::Error)]
pub enum ErrorKind {
    /// The scene file could not be read.
    #[error("cannot read the scene file ({0}): expected a readable TOML file")]
    Io(std::io::Error),
    /// The path names a directory or another non-file.
    #[error("not a regular file (a directory?): expected a TOML scene file")]
    NotAFile,
    /// The text is not valid TOML.
    #[error("TOML syntax error: {0} (expected a valid TOML scene file)")]
    Syntax(String),
    /// Valid TOML, but an unknown key, a wrong type or a missing key.
    #[error("{0}")]
    Schema(String),
    /// A value of the right type but out of range or inconsistent.
    #[error("{0}")]
    Invalid(String),
    /// A light was refused.
    #[error(transparent)]
    Light(LightError),
    /// A generator refused its parameters.
    #[error(transparent)]
    Generator(GeneratorError),
    /// An OBJ file referenced by a mesh was refused.
    #[error("OBJ file {}{}: {message}", .path.display(), .line.map(|l| format!(":{l}")).unwrap_or_default())]
    Obj {
        /// The OBJ path (the scene's directory joined with the path as written).
        path: PathBuf,
        /// The line in the OBJ file, where there is one.
        line: Option<usize>,
        /// What was wrong and what was expected.
        message: String,
    },
}

/// A scene file was refused. Display: `file:line:column: context: message`, where the
/// line, column and context are present when known.
#[derive(Debug)]
pub struct SceneError {
    /// The scene file, as given.
    pub file: PathBuf,
    /// Where in the scene file, when known.
    pub location: Option<Location>,
    /// The table concerned, e.g. `light 2` (1-based), `mesh 1`, `camera`, `render`.
    pub context: Option<String>,
    /// What went wrong.
    pub kind: Box<ErrorKind>,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(l) = self.location {
            write!(f, ":{}:{}", l.line, l.column)?;
        }
        write!(f, ": ")?;
        if let Some(c) = &self.context {
            write!(f, "{c}: ")?;
        }
        write!(f, "{}", self.kind)
    }
}

impl std::error::Error for SceneError {}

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
    let cx = Cx {
        text,
        file: file_name,
    };
    if let Err(e) = text.parse::<toml::Table>() {
        return Err(cx.toml_error(&e, true));
    }
    let desc: SceneDesc = toml::from_str(text).map_err(|e| cx.toml_error(&e, false))?;
    if let Err((span, message)) = super::arity::check(text) {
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
        let p = mesh(&cx, base_dir, i, m, &mut report)?;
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
        if let Err(ratio) = light.check_reach(lo, hi) {
            return Err(cx.invalid(
                d.get_ref().b.span(),
                &format!("light {}", i + 1),
                format!(
                    "the light (length {:e}) reaches {ratio:.3e} times the meshes' extent \
                     ({:.3e} across): expected lights within {:e} times it, where the receiver \
                     offset (1.1e-13 of the scene's size) stays below 1.1e-6 of the geometry; \
                     shorten the light or bring it nearer",
                    light.length(),
                    (hi - lo).length(),
                    crate::light::MAX_REACH_OVER_EXTENT
                ),
            ));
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

/// The text being loaded, for locating errors.
struct Cx<'a> {
    text: &'a str,
    file: &'a Path,
}

impl Cx<'_> {
    fn err(
        &self,
        span: Option<Range<usize>>,
        context: Option<String>,
        kind: ErrorKind,
    ) -> SceneError {
        SceneError {
            file: self.file.to_path_buf(),
            location: span.map(|s| self.location(s.start)),
            context,
            kind: Box::new(kind),
        }
    }

    fn invalid(&self, span: Range<usize>, context: &str, message: String) -> SceneError {
        self.err(
            Some(span),
            Some(context.to_string()),
            ErrorKind::Invalid(message),
        )
    }

    fn toml_error(&self, e: &toml::de::Error, syntax: bool) -> SceneError {
        let message = e
            .message()
            .trim()
            .lines()
            .map(str::trim)
            .collect::<Vec<_>>()
            .join(": ");
        let message = if message.starts_with("missing field") && !message.contains("expected") {
            format!("{message}: expected this key to be present (see README.md)")
        } else {
            message
        };
        let context = e.span().and_then(|s| self.context_at(s.start));
        let kind = if syntax {
            ErrorKind::Syntax(message)
        } else {
            ErrorKind::Schema(message)
        };
        self.err(e.span(), context, kind)
    }

    fn location(&self, offset: usize) -> Location {
        let offset = offset.min(self.text.len());
        let before = self.text.get(..offset).unwrap_or(self.text);
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let column = before[line_start..].chars().count() + 1;
        Location { line, column }
    }

    /// The table that the text at `offset` belongs to, from the headers above it
    /// (`[[light]]` headers are counted, so the second one is `light 2`).
    fn context_at(&self, offset: usize) -> Option<String> {
        let end = self.text[offset.min(self.text.len())..]
            .find('\n')
            .map_or(self.text.len(), |i| offset + i);
        let mut counts: HashMap<String, usize> = HashMap::new();
        let mut current = None;
        for line in self.text.get(..end)?.lines() {
            match header(line) {
                Some((true, name)) => {
                    let n = counts.entry(name.to_string()).or_insert(0);
                    *n += 1;
                    current = Some(format!("{name} {n}"));
                }
                Some((false, name)) => {
                    current = Some(match name.split_once('.') {
                        Some((head, tail)) => match counts.get(head.trim()) {
                            Some(n) => format!("{} {n}: {}", head.trim(), tail.trim()),
                            None => name.to_string(),
                        },
                        None => name.to_string(),
                    });
                }
                None => {}
            }
        }
        current
    }
}

/// A table header line: `[name]` gives `(false, name)`, `[[name]]` gives `(true, name)`.
/// Lines of multi-line arrays (`[[0, 0, 0], ...`) are not headers: a header's name is
/// a dotted key of letters, digits, `_` and `-`, followed only by a comment.
fn header(line: &str) -> Option<(bool, &str)> {
    let t = line.trim();
    let (array, rest) = match t.strip_prefix("[[") {
        Some(rest) => (true, rest),
        None => (false, t.strip_prefix('[')?),
    };
    let close = if array { "]]" } else { "]" };
    let (name, after) = rest.split_once(close)?;
    let after = after.trim_start();
    let name = name.trim();
    let key_like = !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | ' '));
    (key_like && (after.is_empty() || after.starts_with('#'))).then_some((array, name))
}

/// `x > limit`, false for NaN.
fn above(x: f64, limit: f64) -> bool {
    x > limit
}

fn vec3(v: [f64; 3]) -> DVec3 {
    DVec3::from_array(v)
}

fn finite3(cx: &Cx, v: &Spanned<[f64; 3]>, context: &str, key: &str) -> Result<DVec3, SceneError> {
    let x = vec3(*v.get_ref());
    if x.is_finite() {
        Ok(x)
    } else {
        Err(cx.invalid(
            v.span(),
            context,
            format!(
                "{key} = {:?} is not finite: expected 3 finite numbers",
                v.get_ref()
            ),
        ))
    }
}

/// A colour: finite and >= 0 (and <= 1 when `at_most_one`).
fn colour(
    cx: &Cx,
    v: &Spanned<[f64; 3]>,
    context: &str,
    key: &str,
    at_most_one: bool,
) -> Result<[f64; 3], SceneError> {
    let c = *v.get_ref();
    let ok = c
        .iter()
        .all(|x| x.is_finite() && *x >= 0.0 && (!at_most_one || *x <= 1.0));
    if ok {
        Ok(c)
    } else {
        let range = if at_most_one { "in [0, 1]" } else { ">= 0" };
        Err(cx.invalid(
            v.span(),
            context,
            format!("{key} = {c:?}: expected 3 finite numbers {range}"),
        ))
    }
}

fn camera(cx: &Cx, desc: &Spanned<CameraDesc>) -> Result<Camera, SceneError> {
    let c = desc.get_ref();
    let ctx = "camera";
    let eye = finite3(cx, &c.eye, ctx, "eye")?;
    let look_at = finite3(cx, &c.look_at, ctx, "look_at")?;
    for (key, v, span) in [
        ("eye", eye, c.eye.span()),
        ("look_at", look_at, c.look_at.span()),
    ] {
        if v.abs().max_element() > MAX_COORDINATE {
            return Err(cx.invalid(
                span,
                ctx,
                format!(
                    "{key} = {:?} is too far from the origin to be traced: expected coordinates within +-{MAX_COORDINATE:e} (Embree traces in f32)",
                    v.to_array()
                ),
            ));
        }
    }
    let dir = look_at - eye;
    if !above(dir.length(), 0.0) {
        return Err(cx.invalid(
            c.look_at.span(),
            ctx,
            "look_at equals eye: expected a point different from the eye".into(),
        ));
    }
    let up = match &c.up {
        Some(u) => {
            let up = finite3(cx, u, ctx, "up")?;
            let parallel = dir.normalize().cross(up.normalize()).length();
            if !above(up.length(), 0.0) || !above(parallel, 1e-9) {
                return Err(cx.invalid(
                    u.span(),
                    ctx,
                    format!(
                        "up = {:?}: expected a nonzero vector not parallel to look_at - eye",
                        u.get_ref()
                    ),
                ));
            }
            up
        }
        None => {
            let up = DVec3::Z;
            if !above(dir.normalize().cross(up).length(), 1e-9) {
                return Err(cx.invalid(
                    desc.span(),
                    ctx,
                    "the default up [0, 0, 1] is parallel to the view direction: expected an explicit `up`".into(),
                ));
            }
            up
        }
    };
    let fov_deg = match &c.fov_deg {
        Some(f) => {
            let v = *f.get_ref();
            if !(v > 0.0 && v < 180.0) {
                return Err(cx.invalid(
                    f.span(),
                    ctx,
                    format!("fov_deg = {v}: expected a vertical field of view in (0, 180) degrees"),
                ));
            }
            v
        }
        None => 40.0,
    };
    let (width, height) = (*c.width.get_ref(), *c.height.get_ref());
    for (key, v) in [("width", &c.width), ("height", &c.height)] {
        let n = *v.get_ref();
        if n == 0 {
            return Err(cx.invalid(
                v.span(),
                ctx,
                format!("{key} = 0: expected at least 1 pixel"),
            ));
        }
        if n > MAX_SIDE {
            return Err(cx.invalid(
                v.span(),
                ctx,
                format!("{key} = {n}: expected at most {MAX_SIDE} pixels"),
            ));
        }
    }
    let pixels = width as u64 * height as u64;
    if pixels > MAX_PIXELS {
        return Err(cx.invalid(
            c.width.span(),
            ctx,
            format!(
                "{width} x {height} = {pixels} pixels: expected at most 2^28 = {MAX_PIXELS} pixels"
            ),
        ));
    }
    Ok(Camera {
        eye,
        look_at,
        up,
        fov_deg,
        width,
        height,
    })
}

fn light(cx: &Cx, i: usize, desc: &Spanned<LightDesc>) -> Result<LinearLight, SceneError> {
    let l = desc.get_ref();
    let ctx = format!("light {}", i + 1);
    let a = vec3(*l.a.get_ref());
    let b = vec3(*l.b.get_ref());
    let color = l.color.as_ref().map_or([1.0; 3], |c| *c.get_ref());
    let intensity = l.intensity.as_ref().map_or(1.0, |v| *v.get_ref());
    let emission = l.emission.unwrap_or(Emission::Isotropic);
    let mut light = LinearLight::new(a, b, color, intensity, emission).map_err(|e| {
        let span = match &e {
            LightError::NonFinite { what: "endpoint" } if !a.is_finite() => l.a.span(),
            LightError::NonFinite { what: "endpoint" } => l.b.span(),
            LightError::NonFinite { what: "color" } | LightError::Negative { what: "color" } => {
                l.color.as_ref().map_or(desc.span(), Spanned::span)
            }
            LightError::NonFinite { .. } | LightError::Negative { .. } => {
                l.intensity.as_ref().map_or(desc.span(), Spanned::span)
            }
            LightError::ZeroLength { .. }
            | LightError::TooShort { .. }
            | LightError::TooLong { .. } => l.b.span(),
        };
        cx.err(Some(span), Some(ctx.clone()), ErrorKind::Light(e))
    })?;
    if let Some(r) = &l.radius {
        let v = *r.get_ref();
        if !(v.is_finite() && v >= 0.0) {
            return Err(cx.invalid(
                r.span(),
                &ctx,
                format!("radius = {v}: expected a finite display radius >= 0 (0: lamp not drawn)"),
            ));
        }
        light.radius = v;
    }
    // Caught here with the line, as the renderer would refuse the scene without one.
    if let Err(p) = light.check_power() {
        let span = l.intensity.as_ref().map_or(desc.span(), Spanned::span);
        return Err(cx.invalid(
            span,
            &ctx,
            format!(
                "intensity {} x length {} x colour {} = {p:e}: expected values whose products stay finite in f32 (at most 3.4e38)",
                light.intensity,
                light.length(),
                light.color.iter().cloned().fold(0.0, f64::max)
            ),
        ));
    }
    Ok(light)
}

/// Geometry before placement.
#[derive(Default)]
struct RawMesh {
    name: String,
    positions: Vec<[f64; 3]>,
    /// Aligned with `positions`.
    normals: Option<Vec<[f64; 3]>>,
    /// Aligned with `positions`.
    texcoords: Option<Vec<[f64; 2]>>,
    indices: Vec<[u32; 3]>,
    kd: Option<[f64; 3]>,
    diffuse_map: Option<super::texture::TextureRef>,
    ks: Option<[f64; 3]>,
    ns: Option<f64>,
}

/// The scene's own material keys of a mesh entry (each overrides the MTL's).
#[derive(Clone, Copy, Default)]
struct MaterialOverride {
    albedo: Option<[f64; 3]>,
    specular: Option<[f64; 3]>,
    shininess: Option<f64>,
}

/// A mesh entry read and parsed, not yet placed relative to the scene origin.
struct PendingMesh {
    raws: Vec<RawMesh>,
    linear: DMat3,
    translate: DVec3,
    material: MaterialOverride,
    smooth_deg: f64,
    span: Range<usize>,
    ctx: String,
}

impl PendingMesh {
    /// Bounds of the placed (transformed) finite vertices, f64.
    fn bounds(&self) -> (DVec3, DVec3) {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for r in &self.raws {
            for p in &r.positions {
                let q = self.linear * vec3(*p) + self.translate;
                if q.is_finite() {
                    lo = lo.min(q);
                    hi = hi.max(q);
                }
            }
        }
        (lo, hi)
    }

    /// The largest coordinate magnitude of the placed finite vertices, and whether a finite
    /// vertex became infinite or NaN under the transform.
    fn reach(&self) -> (f64, bool) {
        let mut reach = 0f64;
        let mut overflow = false;
        for r in &self.raws {
            for p in &r.positions {
                let v = vec3(*p);
                let q = self.linear * v + self.translate;
                if q.is_finite() {
                    reach = reach.max(q.abs().max_element());
                } else if v.is_finite() {
                    overflow = true;
                }
            }
        }
        (reach, overflow)
    }
}

fn mesh(
    cx: &Cx,
    base_dir: &Path,
    i: usize,
    desc: &Spanned<MeshDesc>,
    report: &mut LoadReport,
) -> Result<PendingMesh, SceneError> {
    let m = desc.get_ref();
    let ctx = format!("mesh {}", i + 1);
    let sources: Vec<(&str, Range<usize>)> = [
        m.obj.as_ref().map(|v| ("obj", v.span())),
        m.triangles.as_ref().map(|v| ("triangles", v.span())),
        m.generator.as_ref().map(|v| ("generator", v.span())),
    ]
    .into_iter()
    .flatten()
    .collect();
    const EXACTLY_ONE: &str = "expected exactly one of `obj`, `triangles` or `generator`";
    match sources.as_slice() {
        [] => return Err(cx.invalid(desc.span(), &ctx, format!("no geometry: {EXACTLY_ONE}"))),
        [_] => {}
        [(first, _), (second, span), ..] => {
            return Err(cx.invalid(
                span.clone(),
                &ctx,
                format!("both `{first}` and `{second}` given: {EXACTLY_ONE}"),
            ))
        }
    }
    if let (Some(p), None) = (&m.params, &m.generator) {
        return Err(cx.invalid(
            p.span(),
            &ctx,
            "`params` without `generator`: expected `params` only with a `generator`".into(),
        ));
    }
    let (linear, translate) = transform(cx, &ctx, m.transform.as_ref())?;
    let albedo = match m.material.as_ref().and_then(|mat| mat.albedo.as_ref()) {
        Some(a) => Some(colour(cx, a, &ctx, "albedo", true)?),
        None => None,
    };
    let specular = match m.material.as_ref().and_then(|mat| mat.specular.as_ref()) {
        Some(a) => Some(colour(cx, a, &ctx, "specular", true)?),
        None => None,
    };
    let shininess = match m.material.as_ref().and_then(|mat| mat.shininess.as_ref()) {
        Some(v) => {
            let n = *v.get_ref();
            if !(0.0..=MAX_SHININESS).contains(&n) {
                return Err(cx.invalid(
                    v.span(),
                    &ctx,
                    format!("shininess = {n}: expected a Phong exponent in [0, {MAX_SHININESS}]"),
                ));
            }
            Some(n)
        }
        None => None,
    };
    let smooth_deg = match &m.smooth_angle_deg {
        Some(v) => {
            let d = *v.get_ref();
            if !(0.0..=180.0).contains(&d) {
                return Err(cx.invalid(
                    v.span(),
                    &ctx,
                    format!("smooth_angle_deg = {d}: expected a crease angle in [0, 180] degrees"),
                ));
            }
            d
        }
        None => DEFAULT_SMOOTH_ANGLE_DEG,
    };
    let material = MaterialOverride {
        albedo,
        specular,
        shininess,
    };

    let (raws, span) = if let Some(tris) = &m.triangles {
        let t = tris.get_ref();
        if t.is_empty() {
            return Err(cx.invalid(
                tris.span(),
                &ctx,
                "triangles = []: expected at least one triangle [[x,y,z],[x,y,z],[x,y,z]]".into(),
            ));
        }
        let positions: Vec<[f64; 3]> = t.iter().flatten().copied().collect();
        let indices = (0..t.len() as u32)
            .map(|k| [3 * k, 3 * k + 1, 3 * k + 2])
            .collect();
        let raw = RawMesh {
            name: "triangles".into(),
            positions,
            indices,
            ..Default::default()
        };
        (vec![raw], tris.span())
    } else if let Some(kind) = &m.generator {
        let empty = toml::Table::new();
        let params = m.params.as_ref().map_or(&empty, |p| p.get_ref());
        let span = m.params.as_ref().map_or(kind.span(), Spanned::span);
        let g = generators::generate(kind.get_ref(), params).map_err(|e| {
            cx.err(
                Some(span.clone()),
                Some(ctx.clone()),
                ErrorKind::Generator(e),
            )
        })?;
        let nv = g.positions.len();
        if g.indices.iter().flatten().any(|&k| k as usize >= nv)
            || g.normals.as_ref().is_some_and(|n| n.len() != nv)
        {
            return Err(cx.invalid(
                span,
                &ctx,
                format!(
                    "generator `{}` produced inconsistent indices or normals: expected a valid mesh (a generator bug)",
                    kind.get_ref()
                ),
            ));
        }
        let to64 = |v: &[f32; 3]| v.map(f64::from);
        let raw = RawMesh {
            name: if g.name.is_empty() {
                kind.get_ref().clone()
            } else {
                g.name.clone()
            },
            positions: g.positions.iter().map(to64).collect(),
            normals: g.normals.as_ref().map(|n| n.iter().map(to64).collect()),
            indices: g.indices.clone(),
            ..Default::default()
        };
        (vec![raw], kind.span())
    } else if let Some(rel) = &m.obj {
        let path = base_dir.join(rel.get_ref());
        let models = obj::load_obj(&path, &mut report.warnings).map_err(|e| {
            cx.err(
                Some(rel.span()),
                Some(ctx.clone()),
                ErrorKind::Obj {
                    path: path.clone(),
                    line: e.line,
                    message: e.message,
                },
            )
        })?;
        let raws = models
            .into_iter()
            .map(|r| RawMesh {
                name: r.name,
                positions: r.positions,
                normals: r.normals,
                texcoords: r.texcoords,
                indices: r.indices,
                kd: r.kd,
                diffuse_map: r.diffuse_map,
                ks: r.ks,
                ns: r.ns,
            })
            .collect();
        (raws, rel.span())
    } else {
        unreachable!("exactly one source was checked above")
    };

    Ok(PendingMesh {
        raws,
        linear,
        translate,
        material,
        smooth_deg,
        span,
        ctx,
    })
}

/// Places a parsed mesh entry relative to the scene origin, cleans it and appends its
/// meshes to `out`.
/// Textures by path, loaded once per scene (None: could not be loaded, warned once).
type TextureCache = HashMap<PathBuf, Option<Arc<Texture>>>;

fn place(
    cx: &Cx,
    pending: PendingMesh,
    origin: DVec3,
    out: &mut Vec<Mesh>,
    report: &mut LoadReport,
    textures: &mut TextureCache,
) -> Result<(), SceneError> {
    let (lo, hi) = pending.bounds();
    let PendingMesh {
        raws,
        linear,
        translate,
        material,
        smooth_deg,
        span,
        ctx,
    } = pending;
    let total: usize = raws.iter().map(|r| r.indices.len()).sum();
    let first = out.len();
    let where_ = format!("{}:{}", cx.file.display(), cx.location(span.start).line);
    // Warnings about normals, once per mesh entry (an OBJ of 42 groups gives one line).
    let mut normal_warnings: Vec<(String, String)> = Vec::new();
    for mut raw in raws {
        let albedo = material
            .albedo
            .or(raw.kd)
            .map_or(DEFAULT_ALBEDO, |c| c.map(|x| x as f32));
        // The scene's albedo overrides the texture as it does Kd.
        let texture = match raw.diffuse_map.take().filter(|_| material.albedo.is_none()) {
            // Opened (read through the regular-file gate, header parsed), not decoded:
            // the render decodes it once its memory estimate, which counts it, is checked.
            Some(src) => textures
                .entry(src.path.clone())
                .or_insert_with(|| match Texture::open(&src) {
                    Ok(t) => Some(Arc::new(t)),
                    Err(why) => {
                        report.warnings.push(format!(
                            "{where_}: {ctx}: texture {src}: {why}; using the Kd colour"
                        ));
                        None
                    }
                })
                .clone(),
            None => None,
        };
        if texture.is_none() {
            raw.texcoords = None;
        }
        let specular = material
            .specular
            .or(raw.ks)
            .map_or([0.0; 3], |c| c.map(|x| x as f32));
        let shininess = material.shininess.or(raw.ns).unwrap_or(DEFAULT_SHININESS) as f32;
        let (mut mesh, skipped, warning) =
            finish(raw, linear, translate - origin, albedo, smooth_deg);
        mesh.texture = texture.filter(|_| mesh.uvs.is_some());
        mesh.specular = specular;
        mesh.shininess = shininess;
        if let Some(w) = warning {
            normal_warnings.push((w, mesh.name.clone()));
        }
        if skipped > 0 {
            report.warnings.push(format!(
                "{where_}: {ctx} (`{}`): skipped {skipped} degenerate triangle(s) (zero area, collinear, repeated or non-finite vertices)",
                mesh.name
            ));
        }
        report.skipped_degenerate += skipped;
        if mesh.indices.is_empty() {
            continue;
        }
        report.per_mesh.push((mesh.name.clone(), skipped));
        out.push(mesh);
    }
    let mut seen: Vec<&str> = Vec::new();
    for (w, _) in &normal_warnings {
        if seen.contains(&w.as_str()) {
            continue;
        }
        seen.push(w);
        let names: Vec<&str> = normal_warnings
            .iter()
            .filter(|(x, _)| x == w)
            .map(|(_, n)| n.as_str())
            .collect();
        let shown = names
            .iter()
            .take(3)
            .map(|n| format!("`{n}`"))
            .collect::<Vec<_>>();
        let more = if names.len() > 3 {
            format!(" and {} more", names.len() - 3)
        } else {
            String::new()
        };
        report
            .warnings
            .push(format!("{where_}: {ctx} ({}{more}): {w}", shown.join(", ")));
    }
    if out.len() == first {
        // A mesh small against its distance from the scene's centre (which the other meshes
        // set) collapses when stored in f32 relative to it: f32 keeps 24 bits, so a mesh
        // below ~1e-4 of that distance loses its shape, though it has area in f64.
        let extent = (hi - lo).max_element();
        let dist = (lo - origin).abs().max((hi - origin).abs()).max_element();
        if extent.is_finite() && extent > 0.0 && extent < dist * 1e-4 {
            return Err(cx.invalid(
                span,
                &ctx,
                format!(
                    "all {total} triangles collapse when stored in f32 relative to the scene's centre {:?} (the middle of all meshes): the mesh is {extent:e} across at {dist:e} from it, below f32's precision there; expected the meshes nearer each other (or fewer far-away ones)",
                    origin.to_array()
                ),
            ));
        }
        return Err(cx.invalid(
            span,
            &ctx,
            format!("all {total} triangles are degenerate: expected at least one triangle with nonzero area and finite vertices"),
        ));
    }
    Ok(())
}

/// Sine and cosine of an angle in degrees, exact at multiples of 90.
fn sin_cos_deg(deg: f64) -> (f64, f64) {
    let r = deg.rem_euclid(360.0);
    if r == 0.0 {
        (0.0, 1.0)
    } else if r == 90.0 {
        (1.0, 0.0)
    } else if r == 180.0 {
        (0.0, -1.0)
    } else if r == 270.0 {
        (-1.0, 0.0)
    } else {
        deg.to_radians().sin_cos()
    }
}

fn transform(
    cx: &Cx,
    ctx: &str,
    desc: Option<&TransformDesc>,
) -> Result<(DMat3, DVec3), SceneError> {
    let Some(t) = desc else {
        return Ok((DMat3::IDENTITY, DVec3::ZERO));
    };
    let scale = match &t.scale {
        Some(s) => {
            let v = match *s.get_ref() {
                Scale::Uniform(k) => DVec3::splat(k),
                Scale::PerAxis(v) => vec3(v),
            };
            if !v.is_finite() || v.cmpeq(DVec3::ZERO).any() {
                return Err(cx.invalid(
                    s.span(),
                    ctx,
                    format!(
                        "scale = {:?}: expected finite, nonzero factors",
                        v.to_array()
                    ),
                ));
            }
            v
        }
        None => DVec3::ONE,
    };
    let rotate = match &t.rotate_deg {
        Some(r) => finite3(cx, r, ctx, "rotate_deg")?,
        None => DVec3::ZERO,
    };
    let translate = match &t.translate {
        Some(v) => finite3(cx, v, ctx, "translate")?,
        None => DVec3::ZERO,
    };
    let rot = |(s, c): (f64, f64), axis: usize| {
        let cols = match axis {
            0 => [[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]],
            1 => [[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]],
            _ => [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]],
        };
        DMat3::from_cols_array_2d(&cols)
    };
    let r = rot(sin_cos_deg(rotate.z), 2)
        * rot(sin_cos_deg(rotate.y), 1)
        * rot(sin_cos_deg(rotate.x), 0);
    Ok((r * DMat3::from_diagonal(scale), translate))
}

/// The bits of an f32 position, with -0 folded onto +0, for welding.
fn weld_key(p: [f32; 3]) -> [u32; 3] {
    p.map(|x| (x + 0.0).to_bits())
}

/// True for a triangle with a non-finite vertex, zero area (in f64) or collinear vertices.
fn degenerate(t: [[f32; 3]; 3]) -> bool {
    if t.iter().flatten().any(|x| !x.is_finite()) {
        return true;
    }
    let [a, b, c] = t.map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64));
    let area2 = (b - a).cross(c - a).length();
    let longest = (b - a)
        .length_squared()
        .max((c - a).length_squared())
        .max((c - b).length_squared());
    !above(area2, 0.0) || area2 <= 1e-12 * longest
}

/// Places, welds, cleans and classifies one mesh. Returns the mesh, the number of
/// degenerate triangles skipped and a warning about its normals.
///
/// Positions are welded (equal f32 positions become one vertex) for the topology, so that
/// closedness does not depend on how the file split vertices for normals or texture
/// coordinates; normals and texture coordinates stay per face corner, so that a hard
/// edge of the file stays hard. A mesh without normals gets generated ones
/// (`generate_normals`, crease angle `smooth_deg`; 0 keeps it flat).
fn finish(
    raw: RawMesh,
    linear: DMat3,
    translate: DVec3,
    albedo: [f32; 3],
    smooth_deg: f64,
) -> (Mesh, usize, Option<String>) {
    let mut warning = None;
    let positions: Vec<[f32; 3]> = raw
        .positions
        .iter()
        .map(|p| (linear * vec3(*p) + translate).as_vec3().to_array())
        .collect();
    let normal_matrix = linear.inverse().transpose();
    let mut normals: Option<Vec<[f32; 3]>> = raw.normals.map(|ns| {
        ns.iter()
            .map(|n| (normal_matrix * vec3(*n)).normalize().as_vec3().to_array())
            .collect()
    });
    if normals
        .as_ref()
        .is_some_and(|ns| ns.iter().flatten().any(|x| !x.is_finite()))
    {
        normals = None;
        warning =
            Some("zero or non-finite normals in the file; normals generated instead".to_string());
    }
    let uvs: Option<Vec<[f32; 2]>> = raw
        .texcoords
        .map(|t| t.iter().map(|c| c.map(|x| x as f32)).collect());
    let flip = linear.determinant() < 0.0;

    let mut map: HashMap<[u32; 3], u32> = HashMap::new();
    let mut remap = Vec::with_capacity(positions.len());
    let mut welded: Vec<[f32; 3]> = Vec::new();
    for p in &positions {
        let fresh = welded.len() as u32;
        let idx = if p.iter().all(|x| x.is_finite()) {
            *map.entry(weld_key(*p)).or_insert(fresh)
        } else {
            fresh
        };
        if idx == fresh {
            welded.push(*p);
        }
        remap.push(idx);
    }

    // Each attribute compacted to the entries that kept triangles use, in first-use order.
    let compact = |slot: &mut Vec<u32>, k: u32, count: &mut u32| -> u32 {
        let s = &mut slot[k as usize];
        if *s == u32::MAX {
            *s = *count;
            *count += 1;
        }
        *s
    };
    let mut skipped = 0;
    let mut used = vec![u32::MAX; welded.len()];
    let mut used_raw = vec![u32::MAX; positions.len()];
    let (mut n_pos, mut n_raw) = (0u32, 0u32);
    let mut indices = Vec::with_capacity(raw.indices.len());
    let mut corner_indices = Vec::new();
    let keep_corners = normals.is_some() || uvs.is_some();
    for t in &raw.indices {
        let mut r = *t;
        if flip {
            r.swap(1, 2);
        }
        let w = r.map(|k| remap[k as usize]);
        if w[0] == w[1] || w[1] == w[2] || w[0] == w[2] || degenerate(w.map(|k| welded[k as usize]))
        {
            skipped += 1;
            continue;
        }
        indices.push(w.map(|k| compact(&mut used, k, &mut n_pos)));
        if keep_corners {
            corner_indices.push(r.map(|k| compact(&mut used_raw, k, &mut n_raw)));
        }
    }
    // The inverse of each compaction: the source entry of each new one.
    let gather = |src: &[u32], n: u32| {
        let mut order = vec![0u32; n as usize];
        for (k, &s) in src.iter().enumerate() {
            if s != u32::MAX {
                order[s as usize] = k as u32;
            }
        }
        order
    };
    let pos_order = gather(&used, n_pos);
    let raw_order = gather(&used_raw, n_raw);
    let out_positions: Vec<[f32; 3]> = pos_order.iter().map(|&k| welded[k as usize]).collect();
    let pick = |v: &Vec<[f32; 3]>| raw_order.iter().map(|&k| v[k as usize]).collect::<Vec<_>>();
    let out_normals = normals.as_ref().map(pick);
    let out_uvs = uvs.map(|v| raw_order.iter().map(|&k| v[k as usize]).collect::<Vec<_>>());

    let (normals, normal_indices) = match out_normals {
        Some(ns) => (Some(ns), corner_indices.clone()),
        None if smooth_deg > 0.0 => {
            let (ns, idx) = generate_normals(&out_positions, &indices, smooth_deg);
            (Some(ns), idx)
        }
        None => (None, Vec::new()),
    };
    let uv_indices = if out_uvs.is_some() {
        corner_indices
    } else {
        Vec::new()
    };
    let mut mesh = Mesh {
        name: raw.name,
        positions: out_positions,
        normals,
        normal_indices,
        uvs: out_uvs,
        uv_indices,
        indices,
        albedo,
        ..Default::default()
    };
    mesh.closed = mesh.is_closed_manifold();
    (mesh, skipped, warning)
}

/// Most incident faces of one vertex compared pairwise; above it a vertex's corners share
/// one crease decision against the vertex's mean normal (a fan of thousands of triangles
/// would otherwise cost millions of dot products for one vertex).
const PAIRWISE_VALENCE: usize = 256;

/// Angle-weighted vertex normals with a crease angle, per face corner: the normal at
/// corner (t, v) is the sum, over the faces around vertex v whose normal is within
/// `crease_deg` of face t's, of each face's unit normal times its angle at v (Thuermer and
/// Wuethrich 1998: independent of how the surface is triangulated), normalised. Faces that
/// meet at more than the crease angle keep a hard edge. Returns the distinct normals and
/// each triangle's corner indices into them.
pub fn generate_normals(
    positions: &[[f32; 3]],
    indices: &[[u32; 3]],
    crease_deg: f64,
) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let p = |k: u32| {
        let v = positions[k as usize];
        DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)
    };
    let cos_crease = crease_deg.min(180.0).to_radians().cos();
    let faces: Vec<(DVec3, [f64; 3])> = indices
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(p);
            let n = (b - a).cross(c - a).normalize_or_zero();
            let angle = |o: DVec3, x: DVec3, y: DVec3| (x - o).angle_between(y - o);
            let ang = [angle(a, b, c), angle(b, c, a), angle(c, a, b)];
            (n, ang.map(|x| if x.is_finite() { x } else { 0.0 }))
        })
        .collect();
    // Corners around each vertex (compressed rows).
    let mut start = vec![0u32; positions.len() + 1];
    for t in indices {
        for &v in t {
            start[v as usize + 1] += 1;
        }
    }
    for i in 0..positions.len() {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut around = vec![(0u32, 0u8); indices.len() * 3];
    for (ti, t) in indices.iter().enumerate() {
        for (k, &v) in t.iter().enumerate() {
            around[fill[v as usize] as usize] = (ti as u32, k as u8);
            fill[v as usize] += 1;
        }
    }
    let mut normals: Vec<[f32; 3]> = Vec::new();
    let mut corner = vec![[0u32; 3]; indices.len()];
    let mut local: Vec<([f32; 3], u32)> = Vec::new();
    for v in 0..positions.len() {
        let ring = &around[start[v] as usize..start[v + 1] as usize];
        local.clear();
        let weighted = |&(t, k): &(u32, u8)| faces[t as usize].0 * faces[t as usize].1[k as usize];
        let mean = (ring.len() > PAIRWISE_VALENCE)
            .then(|| ring.iter().map(weighted).sum::<DVec3>().normalize_or_zero());
        for &(t, k) in ring {
            let nt = faces[t as usize].0;
            let sum: DVec3 = match mean {
                Some(m) if nt.dot(m) >= cos_crease => m,
                Some(_) => nt,
                None => ring
                    .iter()
                    .filter(|(t2, _)| faces[*t2 as usize].0.dot(nt) >= cos_crease)
                    .map(weighted)
                    .sum(),
            };
            let n = sum.try_normalize().unwrap_or(nt);
            let n = n.as_vec3().to_array();
            let id = match local.iter().find(|(m, _)| *m == n) {
                Some(&(_, id)) => id,
                None => {
                    let id = normals.len() as u32;
                    normals.push(n);
                    local.push((n, id));
                    id
                }
            };
            corner[t as usize][k as usize] = id;
        }
    }
    (normals, corner)
}

fn render(cx: &Cx, desc: Option<&RenderDesc>) -> Result<RenderSettings, SceneError> {
    let mut s = RenderSettings::default();
    let Some(r) = desc else {
        return Ok(s);
    };
    let ctx = "render";
    let range = |v: &Option<Spanned<u32>>, key: &str, max: u32, default: u32| {
        let Some(v) = v else { return Ok(default) };
        let n = *v.get_ref();
        crate::limits::count(n, max).map_err(|_| {
            cx.invalid(
                v.span(),
                ctx,
                format!("{key} = {n}: expected a value in 1..={max}"),
            )
        })
    };
    s.samples = range(&r.samples, "samples", MAX_SAMPLES, s.samples)?;
    s.spp = range(&r.spp, "spp", MAX_SPP, s.spp)?;
    s.sectors = range(&r.sectors, "sectors", MAX_SECTORS_OR_BANDS, s.sectors)?;
    s.bands = range(&r.bands, "bands", MAX_SECTORS_OR_BANDS, s.bands)?;
    if let Err(cells) = crate::limits::cells(s.sectors, s.bands) {
        let span = r
            .bands
            .as_ref()
            .or(r.sectors.as_ref())
            .map_or(0..0, Spanned::span);
        return Err(cx.invalid(
            span,
            ctx,
            format!(
                "sectors x bands = {} x {} = {cells}: expected at most 2^26 = {MAX_BUFFER_CELLS} buffer cells",
                s.sectors, s.bands
            ),
        ));
    }
    if let Some(m) = r.shadows {
        s.shadows = m;
    }
    if let Some(m) = r.sampling {
        s.sampling = m;
    }
    if let Some(a) = &r.ambient {
        s.ambient = colour(cx, a, ctx, "ambient", false)?.map(|x| x as f32);
    }
    if let Some(b) = &r.background {
        s.background = colour(cx, b, ctx, "background", false)?.map(|x| x as f32);
    }
    Ok(s)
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
