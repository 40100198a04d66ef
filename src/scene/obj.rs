//! OBJ loading through `tobj`, with a line-numbered validation pass of our own in front of
//! it (tobj reports neither the line of an error nor non-finite coordinates); MTL files are
//! read by our own reader ([`super::mtl`]), and tobj is given only their material names.

use std::cell::RefCell;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use super::fields::{self, Policy, Reading};
use super::mtl;
use super::texture::TextureRef;

/// One OBJ model (an `o`/`g` group with one material), before placement.
#[derive(Debug)]
pub struct RawModel {
    /// The model name (`o`/`g`), or the file stem when the OBJ has none.
    pub name: String,
    /// Vertex positions.
    pub positions: Vec<[f64; 3]>,
    /// Per-vertex normals, aligned with `positions`, when every vertex has one. tobj splits
    /// a position that carries several normals into several vertices, so these are the
    /// file's normals per face corner: hard edges stay hard.
    pub normals: Option<Vec<[f64; 3]>>,
    /// Texture coordinates (`vt`), aligned with `positions`, when every vertex has one.
    pub texcoords: Option<Vec<[f64; 2]>>,
    /// Triangles, every index checked against `positions`.
    pub indices: Vec<[u32; 3]>,
    /// The material's diffuse colour (Kd), when the model has a usable one.
    pub kd: Option<[f64; 3]>,
    /// The material's diffuse texture (`map_Kd`), resolved relative to its MTL file.
    pub diffuse_map: Option<TextureRef>,
    /// The material's specular colour (Ks), when it has a usable one.
    pub ks: Option<[f64; 3]>,
    /// The material's specular exponent (Ns), when it has a usable one.
    pub ns: Option<f64>,
}

/// Why an OBJ file was refused.
#[derive(Debug)]
pub struct ObjError {
    /// 1-based line in the OBJ file, where there is one.
    pub line: Option<usize>,
    /// What was wrong and what was expected.
    pub message: String,
}

impl ObjError {
    fn at(line: usize, message: String) -> Self {
        ObjError {
            line: Some(line),
            message,
        }
    }
}

/// Reads, validates and triangulates `path`. Warnings (missing or bad MTL, dropped
/// normals) are appended to `warnings`.
///
/// The phases, in order: read and validate the text (line-numbered errors), parse it with
/// tobj and its material libraries with our reader (`parse`), report the libraries'
/// warnings and failures, convert each tobj model (`raw_model`), report what was found
/// per group once per file (`GroupFindings::report`), and refuse a file without faces.
pub fn load_obj(path: &Path, warnings: &mut Vec<String>) -> Result<Vec<RawModel>, ObjError> {
    let text =
        crate::files::read_text(path, crate::files::MAX_OBJ_BYTES).map_err(|e| ObjError {
            line: None,
            message: format!("cannot read: {e}: expected a readable OBJ file"),
        })?;
    validate(&text, path, warnings)?;

    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let parsed = parse(&text, &dir)?;
    warnings.extend(parsed.mtl_warnings);
    for (mtl, why) in parsed.mtl_failures {
        warnings.push(format!(
            "OBJ file {}: material library {} could not be loaded ({why}); using the scene's albedo, or the default grey where it sets none",
            path.display(),
            mtl.display()
        ));
    }
    // Material id -> (its MTL file, the material).
    let materials: Vec<(&Path, &mtl::Material)> = parsed
        .libraries
        .iter()
        .flat_map(|(f, ms)| ms.iter().map(move |m| (f.as_path(), m)))
        .collect();

    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "obj".to_string());
    let mut findings = GroupFindings::default();
    let mut out = Vec::with_capacity(parsed.models.len());
    for model in parsed.models {
        out.push(raw_model(model, &stem, &materials, &mut findings)?);
    }
    findings.report(path, warnings);
    if out.iter().all(|m| m.indices.is_empty()) {
        return Err(ObjError {
            line: None,
            message: "no faces: expected at least one `f` line with 3 or more vertices".into(),
        });
    }
    Ok(out)
}

/// The first three of `names` in backquotes, and how many more there are: "`a`, `b`, `c`
/// and 4 more". Warnings about many groups or meshes name a few, not all.
pub(super) fn first_names(names: &[&str]) -> String {
    const SHOWN: usize = 3;
    let mut s = names
        .iter()
        .take(SHOWN)
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > SHOWN {
        s += &format!(" and {} more", names.len() - SHOWN);
    }
    s
}

/// What tobj made of a validated OBJ text, with the material libraries it asked for.
struct Parsed {
    /// tobj's models, one per group and material.
    models: Vec<tobj::Model>,
    /// Each loaded MTL file with its materials, in load order: tobj appends the libraries'
    /// materials in that order, so that its material ids index the concatenation. Texture
    /// paths are relative to the MTL file that names them.
    libraries: Vec<(PathBuf, Vec<mtl::Material>)>,
    /// The MTL reader's warnings (bad numbers), in the order read.
    mtl_warnings: Vec<String>,
    /// The libraries that could not be loaded, and why.
    mtl_failures: Vec<(PathBuf, String)>,
}

/// Parses `text` (already validated) with tobj, triangulated with one index per corner;
/// the MTL files it names (relative to `dir`) are read by our reader, and tobj is given
/// only their material names. A library that fails is recorded, not an error.
fn parse(text: &str, dir: &Path) -> Result<Parsed, ObjError> {
    let mtl_failures: RefCell<Vec<(PathBuf, String)>> = RefCell::new(Vec::new());
    let mtl_warnings: RefCell<Vec<String>> = RefCell::new(Vec::new());
    let libraries: RefCell<Vec<(PathBuf, Vec<mtl::Material>)>> = RefCell::new(Vec::new());
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let loaded = tobj::load_obj_buf(&mut Cursor::new(text.as_bytes()), &options, |p| {
        let full = dir.join(p);
        // Our own read (regular files only, capped) and reader; tobj parses only the
        // `newmtl` lines we give it, one per material, to map `usemtl` names to ids.
        let mats = match crate::files::read_text(&full, crate::files::MAX_MTL_BYTES) {
            Ok(text) => mtl::parse(&text, &full, &mut mtl_warnings.borrow_mut()),
            Err(e) => {
                mtl_failures
                    .borrow_mut()
                    .push((full.clone(), e.to_string()));
                return Err(tobj::LoadError::OpenFileFailed);
            }
        };
        let names: String = mats
            .iter()
            .map(|m| format!("newmtl {}\n", m.name))
            .collect();
        let r = tobj::load_mtl_buf(&mut Cursor::new(names.as_bytes()));
        match &r {
            // The names are non-empty and trimmed, one a line: tobj reads each back.
            Ok((got, _)) if got.len() == mats.len() => libraries.borrow_mut().push((full, mats)),
            Ok(_) => {
                mtl_failures
                    .borrow_mut()
                    .push((full, "material names not read back (a bug)".into()));
                return Err(tobj::LoadError::MaterialParseError);
            }
            Err(e) => mtl_failures.borrow_mut().push((full, e.to_string())),
        }
        r
    });
    let (models, _) = loaded.map_err(|e| ObjError {
        line: None,
        message: format!("malformed OBJ ({e}): expected a valid Wavefront OBJ file"),
    })?;
    Ok(Parsed {
        models,
        libraries: libraries.into_inner(),
        mtl_warnings: mtl_warnings.into_inner(),
        mtl_failures: mtl_failures.into_inner(),
    })
}

/// Per-group findings, reported once per OBJ file (a file of 42 groups gives one warning,
/// not 42): the groups concerned by each.
#[derive(Default)]
struct GroupFindings {
    /// Groups some of whose vertices lack a normal (all their normals are generated).
    missing_normals: Vec<String>,
    /// Textured groups some of whose vertices lack texture coordinates (they use Kd).
    missing_uvs: Vec<String>,
    /// Groups whose material emits (`Ke`), with the material's name.
    emissive: Vec<String>,
}

impl GroupFindings {
    /// One warning per kind of finding, naming the first few groups.
    fn report(self, path: &Path, warnings: &mut Vec<String>) {
        let groups = |names: &[String]| -> String {
            first_names(&names.iter().map(String::as_str).collect::<Vec<_>>())
        };
        if !self.missing_normals.is_empty() {
            warnings.push(format!(
                "OBJ file {}: {} group(s) have vertices without a normal ({}); their normals are generated instead",
                path.display(),
                self.missing_normals.len(),
                groups(&self.missing_normals)
            ));
        }
        if !self.missing_uvs.is_empty() {
            warnings.push(format!(
                "OBJ file {}: {} textured group(s) have vertices without texture coordinates ({}); they use the Kd colour",
                path.display(),
                self.missing_uvs.len(),
                groups(&self.missing_uvs)
            ));
        }
        if !self.emissive.is_empty() {
            warnings.push(format!(
                "OBJ file {}: emissive material (Ke) on {}: emission from meshes is not part of the light model (only [[light]] segments emit); rendered as a diffuse surface",
                path.display(),
                self.emissive.join(", ")
            ));
        }
    }
}

/// One tobj model as a [`RawModel`]: its name (the file's `stem` when it has none), its
/// triangles checked against its vertices, its normals and texture coordinates where
/// every vertex has them, and its material's colours and texture.
fn raw_model(
    model: tobj::Model,
    stem: &str,
    materials: &[(&Path, &mtl::Material)],
    findings: &mut GroupFindings,
) -> Result<RawModel, ObjError> {
    let m = model.mesh;
    let name = if model.name.is_empty() || model.name == "unnamed_object" {
        stem.to_string()
    } else {
        model.name
    };
    let (positions, indices) = triangles(&m, &name)?;
    let nv = positions.len();
    let normals = if m.normals.is_empty() {
        None
    } else if m.normals.len() != m.positions.len() {
        findings.missing_normals.push(name.clone());
        None
    } else {
        Some(
            m.normals
                .chunks_exact(3)
                .map(|c| [c[0] as f64, c[1] as f64, c[2] as f64])
                .collect(),
        )
    };
    let material = m.material_id.and_then(|i| materials.get(i)).copied();
    let diffuse_map = material.and_then(|(file, mat)| {
        let (tex, line) = mat.map_kd.as_ref()?;
        let mtl_dir = file.parent().unwrap_or(Path::new(""));
        Some(TextureRef {
            path: mtl_dir.join(tex),
            mtl: file.to_path_buf(),
            line: *line,
            key: "map_Kd",
        })
    });
    let texcoords = if diffuse_map.is_none() {
        None
    } else if m.texcoords.len() != nv * 2 {
        findings.missing_uvs.push(name.clone());
        None
    } else {
        Some(
            m.texcoords
                .chunks_exact(2)
                .map(|c| [c[0] as f64, c[1] as f64])
                .collect(),
        )
    };
    // The MTL reader checked every number (fields::FIELDS): these are in range.
    let (kd, ks, ns) = match material {
        Some((_, mat)) => (mat.kd, mat.ks, mat.ns),
        None => (None, None, None),
    };
    if let Some((_, mat)) = material {
        if mat.ke.is_some_and(|ke| ke.iter().any(|c| *c > 0.0)) {
            findings
                .emissive
                .push(format!("`{name}` (material `{}`)", mat.name));
        }
    }
    Ok(RawModel {
        name,
        positions,
        normals,
        texcoords,
        indices,
        kd,
        diffuse_map,
        ks,
        ns,
    })
}

/// A model's vertex positions and its triangles (indices into them).
type Triangles = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// The positions of a tobj mesh in f64 and its triangles, every index checked against
/// them (model `name` in the errors).
fn triangles(m: &tobj::Mesh, name: &str) -> Result<Triangles, ObjError> {
    if !m.positions.len().is_multiple_of(3) || !m.indices.len().is_multiple_of(3) {
        return Err(ObjError {
            line: None,
            message: format!("model `{name}`: inconsistent vertex data: expected whole triangles"),
        });
    }
    let nv = m.positions.len() / 3;
    let positions: Vec<[f64; 3]> = m
        .positions
        .chunks_exact(3)
        .map(|c| [c[0] as f64, c[1] as f64, c[2] as f64])
        .collect();
    let mut indices = Vec::with_capacity(m.indices.len() / 3);
    for t in m.indices.chunks_exact(3) {
        for &i in t {
            if i as usize >= nv {
                return Err(ObjError {
                    line: None,
                    message: format!(
                        "model `{name}`: a face refers to vertex {} but the model has {nv}: expected indices of existing vertices",
                        i as u64 + 1
                    ),
                });
            }
        }
        indices.push([t[0], t[1], t[2]]);
    }
    Ok((positions, indices))
}

/// Line-numbered checks of vertex data (by the table of [`fields::FIELDS`]) and face
/// indices, before tobj sees the text.
fn validate(text: &str, path: &Path, warnings: &mut Vec<String>) -> Result<(), ObjError> {
    // Totals first: positive indices may refer to any vertex of the file.
    let (mut nv, mut nvt, mut nvn) = (0usize, 0usize, 0usize);
    for line in text.lines() {
        match line.split_whitespace().next() {
            Some("v") => nv += 1,
            Some("vt") => nvt += 1,
            Some("vn") => nvn += 1,
            _ => {}
        }
    }
    let totals = [nv, nvt, nvn];
    let mut seen = [0usize; 3];
    for (k, line) in text.lines().enumerate() {
        let ln = k + 1;
        let mut words = line.split_whitespace();
        match words.next() {
            Some(key @ ("v" | "vt" | "vn")) => {
                seen[["v", "vt", "vn"]
                    .iter()
                    .position(|k| *k == key)
                    .unwrap_or(0)] += 1;
                let xs: Vec<&str> = words.collect();
                if let Some(field) = fields::field(key) {
                    if let Reading::Bad {
                        message, policy, ..
                    } = fields::read(field, &xs)
                    {
                        if policy == Policy::Error {
                            return Err(ObjError::at(ln, message));
                        }
                        // No OBJ field warns today (the table's OBJ rows are errors); one
                        // that did would be named with its line, and tobj would read it.
                        warnings.push(format!("OBJ file {}:{ln}: {message}", path.display()));
                    }
                }
            }
            Some("f") => {
                let corners: Vec<&str> = words.collect();
                if corners.len() < 3 {
                    return Err(ObjError::at(
                        ln,
                        format!(
                            "face with {} vertices (truncated file?): expected at least 3 vertex indices",
                            corners.len()
                        ),
                    ));
                }
                for c in corners {
                    check_corner(ln, c, &seen, &totals)?;
                }
            }
            // Polylines are skipped, but tobj still resolves their indices: check them here,
            // where the line number is known.
            Some("l") => {
                for c in words {
                    check_corner(ln, c, &seen, &totals)?;
                }
            }
            _ => {}
        }
    }
    Ok(())
}

fn check_corner(
    ln: usize,
    corner: &str,
    seen: &[usize; 3],
    totals: &[usize; 3],
) -> Result<(), ObjError> {
    const WHAT: [&str; 3] = ["vertex", "texture coordinate", "normal"];
    let parts: Vec<&str> = corner.split('/').collect();
    if parts.len() > 3 || parts[0].is_empty() {
        return Err(ObjError::at(
            ln,
            format!("face corner `{corner}`: expected v, v/vt, v//vn or v/vt/vn"),
        ));
    }
    for (j, p) in parts.iter().enumerate() {
        if p.is_empty() {
            continue;
        }
        let Ok(x) = p.parse::<i64>() else {
            return Err(ObjError::at(
                ln,
                format!("face corner `{corner}`: `{p}` is not an integer: expected v, v/vt, v//vn or v/vt/vn"),
            ));
        };
        let ok = if x > 0 {
            (x as u64) <= totals[j] as u64
        } else if x < 0 {
            x.unsigned_abs() <= seen[j] as u64
        } else {
            false
        };
        if !ok && totals[j] == 0 {
            return Err(ObjError::at(
                ln,
                format!(
                    "face corner `{corner}` refers to {} {x}, but the file defines none: expected corners without them, or `{}` lines",
                    WHAT[j],
                    ["v", "vt", "vn"][j]
                ),
            ));
        }
        if !ok {
            let n = if x < 0 { seen[j] } else { totals[j] };
            return Err(ObjError::at(
                ln,
                format!(
                    "face refers to {} {x}, but {} {n}: expected an index in 1..={n} or -{n}..=-1",
                    WHAT[j],
                    if x < 0 {
                        "the lines above define"
                    } else {
                        "the file defines"
                    }
                ),
            ));
        }
    }
    Ok(())
}
