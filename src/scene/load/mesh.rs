//! A `[[mesh]]` table: its source (inline triangles, an indexed mesh, an OBJ file, a
//! generator), its
//! materials, and its placement in the scene.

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
    // The arrays of an indexed mesh: its keys, or those given beside the text (at the
    // mesh table's span).
    let arrays = match (given, &m.vertices) {
        (Some(a), _) => Some(Indexed {
            vertices: (&a.vertices, desc.span()),
            indices: Some((&a.indices, desc.span())),
            normals: a.normals.as_deref().map(|n| (n, desc.span())),
            uvs: a.uvs.as_deref().map(|u| (u, desc.span())),
        }),
        (None, Some(v)) => Some(Indexed {
            vertices: (v.get_ref(), v.span()),
            indices: m.indices.as_ref().map(|x| (&x.get_ref()[..], x.span())),
            normals: m.normals.as_ref().map(|x| (&x.get_ref()[..], x.span())),
            uvs: m.uvs.as_ref().map(|x| (&x.get_ref()[..], x.span())),
        }),
        (None, None) => None,
    };
    let sources: Vec<(&str, Range<usize>)> = [
        m.obj.as_ref().map(|v| ("obj", v.span())),
        m.triangles.as_ref().map(|v| ("triangles", v.span())),
        m.generator.as_ref().map(|v| ("generator", v.span())),
        arrays.as_ref().map(|a| ("vertices", a.vertices.1.clone())),
    ]
    .into_iter()
    .flatten()
    .collect();
    const EXACTLY_ONE: &str =
        "expected exactly one of `obj`, `triangles`, `generator` or `vertices` (with `indices`)";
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
    for (key, span) in [
        ("indices", m.indices.as_ref().map(Spanned::span)),
        ("normals", m.normals.as_ref().map(Spanned::span)),
        ("uvs", m.uvs.as_ref().map(Spanned::span)),
    ] {
        if let (Some(span), None) = (span, &arrays) {
            return Err(cx.invalid(
                span,
                &ctx,
                format!("`{key}` without `vertices`: expected `{key}` only with `vertices`"),
            ));
        }
    }
    let texture = m.material.as_ref().and_then(|mat| mat.texture.as_ref());
    if let (Some(t), None) = (texture, arrays.as_ref().and_then(|a| a.uvs.as_ref())) {
        return Err(cx.invalid(
            t.span(),
            &ctx,
            "`texture` without `uvs`: expected a texture only on a mesh with `vertices` and `uvs`"
                .into(),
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
        texture: texture.is_some(),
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
    } else if let Some(a) = &arrays {
        let raw = indexed(cx, base_dir, &ctx, m, a)?;
        (vec![raw], a.vertices.1.clone())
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

/// The arrays of an indexed mesh with the spans errors point at.
struct Indexed<'a> {
    vertices: (&'a [[f64; 3]], Range<usize>),
    indices: Option<(&'a [[u32; 3]], Range<usize>)>,
    normals: Option<(&'a [[f64; 3]], Range<usize>)>,
    uvs: Option<(&'a [[f64; 2]], Range<usize>)>,
}

/// An indexed mesh: `vertices` and `indices`, with optional per-vertex `normals` and
/// `uvs` and the material's `texture` (read through the same gate as an MTL's `map_Kd`).
fn indexed(
    cx: &Cx,
    base_dir: &Path,
    ctx: &str,
    m: &MeshDesc,
    a: &Indexed,
) -> Result<RawMesh, SceneError> {
    let (vertices, vspan) = (a.vertices.0, a.vertices.1.clone());
    let nv = vertices.len();
    if nv == 0 {
        return Err(cx.invalid(
            vspan,
            ctx,
            "vertices = []: expected at least three vertices [x, y, z]".into(),
        ));
    }
    let Some((indices, ispan)) = a.indices.clone() else {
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
/// meshes to `out`.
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
