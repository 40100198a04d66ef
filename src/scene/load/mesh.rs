//! A `[[mesh]]` table: its source (inline triangles, an indexed mesh, an OBJ file, a
//! generator), its
//! materials, and its placement in the scene.

use std::borrow::Cow;

use super::*;

/// Geometry before placement.
#[derive(Default)]
pub(super) struct RawMesh {
    pub(super) name: String,
    pub(super) positions: Vec<[f64; 3]>,
    /// Aligned with `positions`.
    pub(super) normals: Option<Vec<[f64; 3]>>,
    /// Aligned with `positions`.
    pub(super) texcoords: Option<Vec<[f64; 2]>>,
    pub(super) indices: Vec<[u32; 3]>,
    kd: Option<[f64; 3]>,
    pub(super) diffuse_map: Option<crate::scene::texture::TextureRef>,
    ks: Option<[f64; 3]>,
    ns: Option<f64>,
}

/// The scene's own material keys of a mesh entry (each overrides the MTL's).
#[derive(Clone, Copy, Default)]
struct MaterialOverride {
    /// The scene's `albedo`; it replaces an MTL's `map_Kd` as it does its Kd, but not the
    /// scene's own `texture`, whose fallback colour it is.
    albedo: Option<[f64; 3]>,
    /// The scene's `texture` was given.
    texture: bool,
    specular: Option<[f64; 3]>,
    shininess: Option<f64>,
}

/// A mesh entry read and parsed, not yet placed relative to the scene origin.
pub(super) struct PendingMesh {
    pub(super) raws: Vec<RawMesh>,
    linear: DMat3,
    translate: DVec3,
    material: MaterialOverride,
    smooth_deg: f64,
    pub(super) span: Range<usize>,
    pub(super) ctx: String,
}

impl PendingMesh {
    /// Bounds of the placed (transformed) finite vertices, f64.
    pub(super) fn bounds(&self) -> (DVec3, DVec3) {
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
    pub(super) fn reach(&self) -> (f64, bool) {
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

/// Reads a `[[mesh]]` entry: its one source of geometry, its transform, material keys and
/// crease angle, in that order (the first error found is the one reported), then the
/// geometry itself from the inline triangles, the indexed mesh's arrays (its keys, or
/// `given` beside the text), the generator or the OBJ file.
pub(super) fn mesh(
    cx: &Cx,
    base_dir: &Path,
    i: usize,
    desc: &Spanned<MeshDesc>,
    given: Option<&MeshArrays>,
    report: &mut LoadReport,
) -> Result<PendingMesh, SceneError> {
    let m = desc.get_ref();
    let ctx = format!("mesh {}", i + 1);
    let arrays = indexed_arrays(desc, given);
    one_source(cx, &ctx, desc, arrays.as_ref())?;
    let (linear, translate) = transform(cx, &ctx, m.transform.as_ref())?;
    let material = material_override(cx, &ctx, m)?;
    let smooth_deg = smooth_angle(cx, &ctx, m)?;
    let (raws, span) = if let Some(tris) = &m.triangles {
        (vec![inline_triangles(cx, &ctx, tris)?], tris.span())
    } else if let Some(a) = &arrays {
        (
            vec![indexed(cx, base_dir, &ctx, m, a)?],
            a.vertices.1.clone(),
        )
    } else if let Some(kind) = &m.generator {
        (
            vec![generated(cx, &ctx, kind, m.params.as_ref())?],
            kind.span(),
        )
    } else if let Some(rel) = &m.obj {
        (from_obj(cx, &ctx, base_dir, rel, report)?, rel.span())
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

/// The arrays of an indexed mesh: `given` beside the text (at the mesh table's span), or
/// the entry's own keys.
fn indexed_arrays<'a>(
    desc: &Spanned<MeshDesc>,
    given: Option<&'a MeshArrays>,
) -> Option<Indexed<'a>> {
    let m = desc.get_ref();
    let rows = |v: &Spanned<Vec<Spanned<Vec3>>>| -> (Cow<'a, [[f64; 3]]>, Range<usize>) {
        (
            Cow::Owned(v.get_ref().iter().map(|x| **x.get_ref()).collect()),
            v.span(),
        )
    };
    match (given, &m.vertices) {
        (Some(a), _) => Some(Indexed {
            vertices: (Cow::Borrowed(&a.vertices[..]), desc.span()),
            indices: Some((Cow::Borrowed(&a.indices[..]), desc.span())),
            normals: a
                .normals
                .as_deref()
                .map(|n| (Cow::Borrowed(n), desc.span())),
            uvs: a.uvs.as_deref().map(|u| (Cow::Borrowed(u), desc.span())),
        }),
        (None, Some(v)) => Some(Indexed {
            vertices: rows(v),
            indices: m.indices.as_ref().map(|x| {
                let t: Vec<[u32; 3]> = x.get_ref().iter().map(|t| **t.get_ref()).collect();
                (Cow::Owned(t), x.span())
            }),
            normals: m.normals.as_ref().map(rows),
            uvs: m.uvs.as_ref().map(|x| {
                let t: Vec<[f64; 2]> = x.get_ref().iter().map(|t| **t.get_ref()).collect();
                (Cow::Owned(t), x.span())
            }),
        }),
        (None, None) => None,
    }
}

/// Exactly one of `obj`, `triangles`, `generator` and `vertices`, `params` only with a
/// generator, `indices`, `normals` and `uvs` only with `vertices`, and `texture` only with
/// `uvs`.
fn one_source(
    cx: &Cx,
    ctx: &str,
    desc: &Spanned<MeshDesc>,
    arrays: Option<&Indexed>,
) -> Result<(), SceneError> {
    let m = desc.get_ref();
    let sources: Vec<(&str, Range<usize>)> = [
        m.obj.as_ref().map(|v| ("obj", v.span())),
        m.triangles.as_ref().map(|v| ("triangles", v.span())),
        m.generator.as_ref().map(|v| ("generator", v.span())),
        arrays.map(|a| ("vertices", a.vertices.1.clone())),
    ]
    .into_iter()
    .flatten()
    .collect();
    const EXACTLY_ONE: &str =
        "expected exactly one of `obj`, `triangles`, `generator` or `vertices` (with `indices`)";
    match sources.as_slice() {
        [] => return Err(cx.invalid(desc.span(), ctx, format!("no geometry: {EXACTLY_ONE}"))),
        [_] => {}
        [(first, _), (second, span), ..] => {
            return Err(cx.invalid(
                span.clone(),
                ctx,
                format!("both `{first}` and `{second}` given: {EXACTLY_ONE}"),
            ))
        }
    }
    if let (Some(p), None) = (&m.params, &m.generator) {
        return Err(cx.invalid(
            p.span(),
            ctx,
            "`params` without `generator`: expected `params` only with a `generator`".into(),
        ));
    }
    for (key, span) in [
        ("indices", m.indices.as_ref().map(Spanned::span)),
        ("normals", m.normals.as_ref().map(Spanned::span)),
        ("uvs", m.uvs.as_ref().map(Spanned::span)),
    ] {
        if let (Some(span), None) = (span, arrays) {
            return Err(cx.invalid(
                span,
                ctx,
                format!("`{key}` without `vertices`: expected `{key}` only with `vertices`"),
            ));
        }
    }
    let texture = m.material.as_ref().and_then(|mat| mat.texture.as_ref());
    if let (Some(t), None) = (texture, arrays.and_then(|a| a.uvs.as_ref())) {
        return Err(cx.invalid(
            t.span(),
            ctx,
            "`texture` without `uvs`: expected a texture only on a mesh with `vertices` and `uvs`"
                .into(),
        ));
    }
    Ok(())
}

/// The entry's `material` keys, checked: colours in [0, 1], a Phong exponent in
/// [0, `MAX_SHININESS`].
fn material_override(cx: &Cx, ctx: &str, m: &MeshDesc) -> Result<MaterialOverride, SceneError> {
    let albedo = match m.material.as_ref().and_then(|mat| mat.albedo.as_ref()) {
        Some(a) => Some(colour(cx, a, ctx, "albedo", true)?),
        None => None,
    };
    let specular = match m.material.as_ref().and_then(|mat| mat.specular.as_ref()) {
        Some(a) => Some(colour(cx, a, ctx, "specular", true)?),
        None => None,
    };
    let shininess = match m.material.as_ref().and_then(|mat| mat.shininess.as_ref()) {
        Some(v) => {
            let n = *v.get_ref();
            if !(0.0..=MAX_SHININESS).contains(&n) {
                return Err(cx.invalid(
                    v.span(),
                    ctx,
                    format!("shininess = {n}: expected a Phong exponent in [0, {MAX_SHININESS}]"),
                ));
            }
            Some(n)
        }
        None => None,
    };
    Ok(MaterialOverride {
        albedo,
        texture: m.material.as_ref().is_some_and(|mat| mat.texture.is_some()),
        specular,
        shininess,
    })
}

/// `smooth_angle_deg`, in [0, 180] degrees, or the default crease angle.
fn smooth_angle(cx: &Cx, ctx: &str, m: &MeshDesc) -> Result<f64, SceneError> {
    Ok(match &m.smooth_angle_deg {
        Some(v) => {
            let d = *v.get_ref();
            if !(0.0..=180.0).contains(&d) {
                return Err(cx.invalid(
                    v.span(),
                    ctx,
                    format!("smooth_angle_deg = {d}: expected a crease angle in [0, 180] degrees"),
                ));
            }
            d
        }
        None => DEFAULT_SMOOTH_ANGLE_DEG,
    })
}

/// `triangles`: at least one, three corners each, no vertex shared (welding later shares
/// equal positions).
fn inline_triangles(
    cx: &Cx,
    ctx: &str,
    tris: &Spanned<Vec<Spanned<TriangleDesc>>>,
) -> Result<RawMesh, SceneError> {
    let t = tris.get_ref();
    if t.is_empty() {
        return Err(cx.invalid(
            tris.span(),
            ctx,
            "triangles = []: expected at least one triangle [[x,y,z],[x,y,z],[x,y,z]]".into(),
        ));
    }
    let positions: Vec<[f64; 3]> = t
        .iter()
        .flat_map(|tri| tri.get_ref().iter().map(|v| **v.get_ref()))
        .collect();
    let indices = (0..t.len() as u32)
        .map(|k| [3 * k, 3 * k + 1, 3 * k + 2])
        .collect();
    Ok(RawMesh {
        name: "triangles".into(),
        positions,
        indices,
        ..Default::default()
    })
}

/// `generator` with its `params` (an empty table without them); errors at the line of
/// `params`, or of `generator` when there are none. A mesh whose indices or normals do
/// not fit its vertices is refused as a generator bug rather than read out of bounds.
fn generated(
    cx: &Cx,
    ctx: &str,
    kind: &Spanned<String>,
    params: Option<&Spanned<toml::Table>>,
) -> Result<RawMesh, SceneError> {
    let empty = toml::Table::new();
    let table = params.map_or(&empty, |p| p.get_ref());
    let span = params.map_or(kind.span(), Spanned::span);
    let g = generators::generate(kind.get_ref(), table).map_err(|e| {
        cx.err(
            Some(span.clone()),
            Some(ctx.to_string()),
            ErrorKind::Generator(e),
        )
    })?;
    let nv = g.positions.len();
    if g.indices.iter().flatten().any(|&k| k as usize >= nv)
        || g.normals.as_ref().is_some_and(|n| n.len() != nv)
    {
        return Err(cx.invalid(
            span,
            ctx,
            format!(
                "generator `{}` produced inconsistent indices or normals: expected a valid mesh (a generator bug)",
                kind.get_ref()
            ),
        ));
    }
    let to64 = |v: &[f32; 3]| v.map(f64::from);
    Ok(RawMesh {
        name: if g.name.is_empty() {
            kind.get_ref().clone()
        } else {
            g.name.clone()
        },
        positions: g.positions.iter().map(to64).collect(),
        normals: g.normals.as_ref().map(|n| n.iter().map(to64).collect()),
        indices: g.indices.clone(),
        ..Default::default()
    })
}

/// `obj`: the file relative to the scene's folder, one raw mesh per group and material;
/// its warnings go to `report`, its errors name the OBJ line and the scene's `obj` line.
fn from_obj(
    cx: &Cx,
    ctx: &str,
    base_dir: &Path,
    rel: &Spanned<String>,
    report: &mut LoadReport,
) -> Result<Vec<RawMesh>, SceneError> {
    let path = base_dir.join(rel.get_ref());
    let models = obj::load_obj(&path, &mut report.warnings).map_err(|e| {
        cx.err(
            Some(rel.span()),
            Some(ctx.to_string()),
            ErrorKind::Obj {
                path: path.clone(),
                line: e.line,
                message: e.message,
            },
        )
    })?;
    Ok(models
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
        .collect())
}

/// The arrays of an indexed mesh with the spans errors point at.
struct Indexed<'a> {
    vertices: Rows<'a, f64, 3>,
    indices: Option<Rows<'a, u32, 3>>,
    normals: Option<Rows<'a, f64, 3>>,
    uvs: Option<Rows<'a, f64, 2>>,
}

/// Rows of an indexed mesh's array (borrowed from the arrays given, or read from the
/// text) and the span errors about them point at.
type Rows<'a, T, const N: usize> = (Cow<'a, [[T; N]]>, Range<usize>);

/// An indexed mesh: `vertices` and `indices`, with optional per-vertex `normals` and
/// `uvs` and the material's `texture` (read through the same gate as an MTL's `map_Kd`).
fn indexed(
    cx: &Cx,
    base_dir: &Path,
    ctx: &str,
    m: &MeshDesc,
    a: &Indexed,
) -> Result<RawMesh, SceneError> {
    let (vertices, vspan) = (&a.vertices.0[..], a.vertices.1.clone());
    let nv = vertices.len();
    if nv == 0 {
        return Err(cx.invalid(
            vspan,
            ctx,
            "vertices = []: expected at least three vertices [x, y, z]".into(),
        ));
    }
    let Some((indices, ispan)) = a.indices.as_ref().map(|(i, s)| (&i[..], s.clone())) else {
        return Err(cx.invalid(
            vspan,
            ctx,
            "`vertices` without `indices`: expected the triangles as `indices = [[i, j, k], ...]` (0-based)".into(),
        ));
    };
    if indices.is_empty() {
        return Err(cx.invalid(
            ispan,
            ctx,
            "indices = []: expected at least one triangle [i, j, k]".into(),
        ));
    }
    if let Some((k, t)) = indices
        .iter()
        .enumerate()
        .find(|(_, t)| t.iter().any(|&i| i as usize >= nv))
    {
        return Err(cx.invalid(
            ispan,
            ctx,
            format!(
                "triangle {} = {t:?} indexes past the {nv} vertices: expected indices from 0 to {}",
                k + 1,
                nv - 1
            ),
        ));
    }
    let per_vertex = |key: &str, span: Range<usize>, n: usize| {
        if n == nv {
            Ok(())
        } else {
            Err(cx.invalid(
                span,
                ctx,
                format!("{n} {key} for {nv} vertices: expected one per vertex"),
            ))
        }
    };
    if let Some((n, span)) = &a.normals {
        per_vertex("normals", span.clone(), n.len())?;
    }
    if let Some((uv, span)) = &a.uvs {
        per_vertex("uvs", span.clone(), uv.len())?;
    }
    let mat = m.material.as_ref();
    let diffuse_map = mat
        .and_then(|mat| mat.texture.as_ref())
        .map(|t| TextureRef {
            path: base_dir.join(t.get_ref()),
            mtl: cx.file.to_path_buf(),
            line: cx.location(t.span().start).line,
            key: "texture",
        });
    Ok(RawMesh {
        name: "vertices".into(),
        positions: vertices.to_vec(),
        normals: a.normals.as_ref().map(|n| n.0.to_vec()),
        // Texture coordinates matter only with a texture (as an OBJ's `vt`).
        texcoords: a
            .uvs
            .as_ref()
            .filter(|_| diffuse_map.is_some())
            .map(|uv| uv.0.to_vec()),
        indices: indices.to_vec(),
        diffuse_map,
        ..Default::default()
    })
}

/// Textures by path, loaded once per scene (None: could not be loaded, warned once).
pub(super) type TextureCache = HashMap<PathBuf, Option<Arc<Texture>>>;

/// Places a parsed mesh entry relative to the scene origin, cleans it and appends its
/// meshes to `out`: each raw mesh gets its material ([`shade`]) and is placed, welded and
/// cleaned ([`finish`]); the warnings about normals are given once per entry; an entry
/// left with no triangle is an error ([`nothing_left`]).
pub(super) fn place(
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
        let shading = shade(&mut raw, &material, textures, report, &where_, &ctx);
        let (mut mesh, skipped, warning) =
            finish(raw, linear, translate - origin, shading.albedo, smooth_deg);
        mesh.texture = shading.texture.filter(|_| mesh.uvs.is_some());
        mesh.specular = shading.specular;
        mesh.shininess = shading.shininess;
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
    report_normals(&normal_warnings, &where_, &ctx, report);
    if out.len() == first {
        return Err(nothing_left(cx, span, &ctx, total, (lo, hi), origin));
    }
    Ok(())
}

/// A raw mesh's material: the scene's keys override the MTL's, which override the
/// defaults.
struct Shading {
    albedo: [f32; 3],
    texture: Option<Arc<Texture>>,
    specular: [f32; 3],
    shininess: f32,
}

/// The material of `raw`, its texture opened through `textures` (a texture that cannot be
/// opened is one warning and the Kd colour); a mesh without a texture loses its texture
/// coordinates.
fn shade(
    raw: &mut RawMesh,
    material: &MaterialOverride,
    textures: &mut TextureCache,
    report: &mut LoadReport,
    where_: &str,
    ctx: &str,
) -> Shading {
    let albedo = material
        .albedo
        .or(raw.kd)
        .map_or(DEFAULT_ALBEDO, |c| c.map(|x| x as f32));
    // The scene's albedo overrides an MTL's texture as it does Kd (not its own texture).
    let keep = material.albedo.is_none() || material.texture;
    let texture = match raw.diffuse_map.take().filter(|_| keep) {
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
    Shading {
        albedo,
        texture,
        specular,
        shininess,
    }
}

/// One warning per distinct message about normals, naming the first meshes it concerns.
fn report_normals(
    normal_warnings: &[(String, String)],
    where_: &str,
    ctx: &str,
    report: &mut LoadReport,
) {
    let mut seen: Vec<&str> = Vec::new();
    for (w, _) in normal_warnings {
        if seen.contains(&w.as_str()) {
            continue;
        }
        seen.push(w);
        let names: Vec<&str> = normal_warnings
            .iter()
            .filter(|(x, _)| x == w)
            .map(|(_, n)| n.as_str())
            .collect();
        report.warnings.push(format!(
            "{where_}: {ctx} ({}): {w}",
            obj::first_names(&names)
        ));
    }
}

/// The error for an entry none of whose `total` triangles survived cleaning: a mesh small
/// against its distance from the scene's centre (which the other meshes set) collapses
/// when stored in f32 relative to it (f32 keeps 24 bits, so a mesh below ~1e-4 of that
/// distance loses its shape, though it has area in f64); otherwise all were degenerate.
fn nothing_left(
    cx: &Cx,
    span: Range<usize>,
    ctx: &str,
    total: usize,
    (lo, hi): (DVec3, DVec3),
    origin: DVec3,
) -> SceneError {
    let extent = (hi - lo).max_element();
    let dist = (lo - origin).abs().max((hi - origin).abs()).max_element();
    if extent.is_finite() && extent > 0.0 && extent < dist * 1e-4 {
        return cx.invalid(
            span,
            ctx,
            format!(
                "all {total} triangles collapse when stored in f32 relative to the scene's centre {:?} (the middle of all meshes): the mesh is {extent:e} across at {dist:e} from it, below f32's precision there; expected the meshes nearer each other (or fewer far-away ones)",
                origin.to_array()
            ),
        );
    }
    cx.invalid(
        span,
        ctx,
        format!("all {total} triangles are degenerate: expected at least one triangle with nonzero area and finite vertices"),
    )
}
