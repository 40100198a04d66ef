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

use glam::{DMat3, DVec3};
use toml::Spanned;

use super::desc::{CameraDesc, LightDesc, MeshDesc, RenderDesc, Scale, SceneDesc, TransformDesc};
use super::generators::{self, GeneratorError};
use super::obj;
use super::{Camera, Mesh, RenderSettings, Scene};
use crate::light::{Emission, LightError, LinearLight};

/// Largest accepted image side, in pixels.
pub const MAX_SIDE: u32 = 65536;
/// Largest accepted image, in pixels (2^28).
pub const MAX_PIXELS: u64 = 1 << 28;
/// Largest accepted `samples` (2^20).
pub const MAX_SAMPLES: u32 = 1 << 20;
/// Largest accepted `spp`.
pub const MAX_SPP: u32 = 4096;
/// Largest accepted `sectors` or `bands`.
pub const MAX_SECTORS_OR_BANDS: u32 = 65536;
/// Largest accepted `sectors * bands` (2^26).
pub const MAX_BUFFER_CELLS: u64 = 1 << 26;
/// Largest accepted number of triangles in a scene, over all meshes.
pub const MAX_SCENE_TRIANGLES: u64 = generators::MAX_TRIANGLES;
/// Albedo of meshes that have neither a scene material nor an MTL Kd.
pub const DEFAULT_ALBEDO: [f32; 3] = [0.8, 0.8, 0.8];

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
    // Vertices are stored in f32 relative to the centre of the placed geometry, so that a
    // scene far from the world origin keeps the precision of one near it.
    let (lo, hi) = pending.iter().map(PendingMesh::bounds).fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(a, b), (c, d)| (a.min(c), b.max(d)),
    );
    let origin = if lo.is_finite() && hi.is_finite() {
        0.5 * (lo + hi)
    } else {
        DVec3::ZERO
    };
    let mut meshes = Vec::new();
    for p in pending {
        place(&cx, p, origin, &mut meshes, &mut report)?;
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
    LinearLight::new(a, b, color, intensity, emission).map_err(|e| {
        let span = match &e {
            LightError::NonFinite { what: "endpoint" } if !a.is_finite() => l.a.span(),
            LightError::NonFinite { what: "endpoint" } => l.b.span(),
            LightError::NonFinite { what: "color" } | LightError::Negative { what: "color" } => {
                l.color.as_ref().map_or(desc.span(), Spanned::span)
            }
            LightError::NonFinite { .. } | LightError::Negative { .. } => {
                l.intensity.as_ref().map_or(desc.span(), Spanned::span)
            }
            LightError::ZeroLength { .. } => l.b.span(),
        };
        cx.err(Some(span), Some(ctx.clone()), ErrorKind::Light(e))
    })
}

/// Geometry before placement.
struct RawMesh {
    name: String,
    positions: Vec<[f64; 3]>,
    normals: Option<Vec<[f64; 3]>>,
    indices: Vec<[u32; 3]>,
    kd: Option<[f64; 3]>,
}

/// A mesh entry read and parsed, not yet placed relative to the scene origin.
struct PendingMesh {
    raws: Vec<RawMesh>,
    linear: DMat3,
    translate: DVec3,
    albedo: Option<[f64; 3]>,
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
            normals: None,
            indices,
            kd: None,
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
            kd: None,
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
                indices: r.indices,
                kd: r.kd,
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
        albedo,
        span,
        ctx,
    })
}

/// Places a parsed mesh entry relative to the scene origin, cleans it and appends its
/// meshes to `out`.
fn place(
    cx: &Cx,
    pending: PendingMesh,
    origin: DVec3,
    out: &mut Vec<Mesh>,
    report: &mut LoadReport,
) -> Result<(), SceneError> {
    let PendingMesh {
        raws,
        linear,
        translate,
        albedo,
        span,
        ctx,
    } = pending;
    let total: usize = raws.iter().map(|r| r.indices.len()).sum();
    let first = out.len();
    for raw in raws {
        let albedo = albedo
            .or(raw.kd)
            .map_or(DEFAULT_ALBEDO, |c| c.map(|x| x as f32));
        let (mesh, skipped, warning) = finish(raw, linear, translate - origin, albedo);
        let where_ = format!("{}:{}", cx.file.display(), cx.location(span.start).line);
        if let Some(w) = warning {
            report
                .warnings
                .push(format!("{where_}: {ctx} (`{}`): {w}", mesh.name));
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
    if out.len() == first {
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
/// degenerate triangles skipped and a warning about dropped normals.
fn finish(
    raw: RawMesh,
    linear: DMat3,
    translate: DVec3,
    albedo: [f32; 3],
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
        warning = Some("zero or non-finite normals; per-vertex normals dropped".to_string());
    }
    let flip = linear.determinant() < 0.0;

    // Weld vertices at identical positions, so that the topology (and closedness) does
    // not depend on how the file split vertices for normals or texture coordinates.
    let mut map: HashMap<[u32; 3], u32> = HashMap::new();
    let mut remap = Vec::with_capacity(positions.len());
    let mut welded: Vec<[f32; 3]> = Vec::new();
    let mut welded_normals: Vec<[f32; 3]> = Vec::new();
    let mut normals_agree = true;
    for (k, p) in positions.iter().enumerate() {
        let fresh = welded.len() as u32;
        let idx = if p.iter().all(|x| x.is_finite()) {
            *map.entry(weld_key(*p)).or_insert(fresh)
        } else {
            fresh
        };
        if idx == fresh {
            welded.push(*p);
            if let Some(ns) = &normals {
                welded_normals.push(ns[k]);
            }
        } else if let Some(ns) = &normals {
            let (n0, n1) = (
                glam::Vec3::from(welded_normals[idx as usize]),
                glam::Vec3::from(ns[k]),
            );
            if n0.dot(n1) < 1.0 - 1e-6 {
                normals_agree = false;
            }
        }
        remap.push(idx);
    }
    if normals.is_some() && !normals_agree {
        warning = Some(
            "different normals at one position (hard edges); per-vertex normals dropped, the geometric normal will be used"
                .to_string(),
        );
        normals = None;
    }

    let mut skipped = 0;
    let mut used = vec![u32::MAX; welded.len()];
    let mut out_positions = Vec::new();
    let mut out_normals = Vec::new();
    let mut indices = Vec::with_capacity(raw.indices.len());
    for t in &raw.indices {
        let mut w = t.map(|k| remap[k as usize]);
        if flip {
            w.swap(1, 2);
        }
        if w[0] == w[1] || w[1] == w[2] || w[0] == w[2] || degenerate(w.map(|k| welded[k as usize]))
        {
            skipped += 1;
            continue;
        }
        indices.push(w.map(|k| {
            let slot = &mut used[k as usize];
            if *slot == u32::MAX {
                *slot = out_positions.len() as u32;
                out_positions.push(welded[k as usize]);
                if normals.is_some() {
                    out_normals.push(welded_normals[k as usize]);
                }
            }
            *slot
        }));
    }
    let mut mesh = Mesh {
        name: raw.name,
        positions: out_positions,
        normals: normals.map(|_| out_normals),
        indices,
        albedo,
        closed: false,
    };
    mesh.closed = mesh.is_closed_manifold();
    (mesh, skipped, warning)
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
        if n == 0 || n > max {
            Err(cx.invalid(
                v.span(),
                ctx,
                format!("{key} = {n}: expected a value in 1..={max}"),
            ))
        } else {
            Ok(n)
        }
    };
    s.samples = range(&r.samples, "samples", MAX_SAMPLES, s.samples)?;
    s.spp = range(&r.spp, "spp", MAX_SPP, s.spp)?;
    s.sectors = range(&r.sectors, "sectors", MAX_SECTORS_OR_BANDS, s.sectors)?;
    s.bands = range(&r.bands, "bands", MAX_SECTORS_OR_BANDS, s.bands)?;
    let cells = s.sectors as u64 * s.bands as u64;
    if cells > MAX_BUFFER_CELLS {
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
