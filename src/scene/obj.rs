//! OBJ/MTL loading through `tobj`, with a line-numbered validation pass of our own in
//! front of it (tobj reports neither the line of an error nor non-finite coordinates).

use std::cell::RefCell;
use std::io::Cursor;
use std::path::{Path, PathBuf};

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
    pub diffuse_map: Option<PathBuf>,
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
pub fn load_obj(path: &Path, warnings: &mut Vec<String>) -> Result<Vec<RawModel>, ObjError> {
    let text =
        crate::files::read_text(path, crate::files::MAX_OBJ_BYTES).map_err(|e| ObjError {
            line: None,
            message: format!("cannot read: {e}: expected a readable OBJ file"),
        })?;
    validate(&text)?;

    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mtl_failures: RefCell<Vec<(PathBuf, String)>> = RefCell::new(Vec::new());
    // The directory of each loaded MTL file with its number of materials, in load order
    // (tobj appends the libraries' materials in that order): texture paths are relative to
    // the MTL file that names them.
    let mtl_dirs: RefCell<Vec<(PathBuf, usize)>> = RefCell::new(Vec::new());
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let loaded = tobj::load_obj_buf(&mut Cursor::new(text.as_bytes()), &options, |p| {
        let full = dir.join(p);
        // Our own read (regular files only, capped), then tobj's parser.
        let r = match crate::files::read_text(&full, crate::files::MAX_MTL_BYTES) {
            Ok(text) => tobj::load_mtl_buf(&mut Cursor::new(text.as_bytes())),
            Err(e) => {
                mtl_failures
                    .borrow_mut()
                    .push((full.clone(), e.to_string()));
                return Err(tobj::LoadError::OpenFileFailed);
            }
        };
        match &r {
            Err(e) => mtl_failures.borrow_mut().push((full, e.to_string())),
            Ok((mats, _)) => mtl_dirs.borrow_mut().push((
                full.parent().map(Path::to_path_buf).unwrap_or_default(),
                mats.len(),
            )),
        }
        r
    });
    let (models, materials) = loaded.map_err(|e| ObjError {
        line: None,
        message: format!("malformed OBJ ({e}): expected a valid Wavefront OBJ file"),
    })?;
    for (mtl, why) in mtl_failures.into_inner() {
        warnings.push(format!(
            "OBJ file {}: material library {} could not be loaded ({why}); using the scene's albedo, or the default grey where it sets none",
            path.display(),
            mtl.display()
        ));
    }
    let materials = materials.unwrap_or_default();
    let mtl_dirs = mtl_dirs.into_inner();
    let mtl_dir_of = |mut i: usize| -> PathBuf {
        for (d, n) in &mtl_dirs {
            if i < *n {
                return d.clone();
            }
            i -= n;
        }
        dir.clone()
    };
    // Per-group findings, reported once per OBJ file (a file of 42 groups gives one
    // warning, not 42): what, and the groups concerned.
    let mut missing_normals: Vec<String> = Vec::new();
    let mut missing_uvs: Vec<String> = Vec::new();
    let mut emissive: Vec<String> = Vec::new();

    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "obj".to_string());
    let mut out = Vec::with_capacity(models.len());
    for model in models {
        let m = model.mesh;
        let name = if model.name.is_empty() || model.name == "unnamed_object" {
            stem.clone()
        } else {
            model.name
        };
        if m.positions.len() % 3 != 0 || m.indices.len() % 3 != 0 {
            return Err(ObjError {
                line: None,
                message: format!(
                    "model `{name}`: inconsistent vertex data: expected whole triangles"
                ),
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
        let normals = if m.normals.is_empty() {
            None
        } else if m.normals.len() != m.positions.len() {
            missing_normals.push(name.clone());
            None
        } else {
            Some(
                m.normals
                    .chunks_exact(3)
                    .map(|c| [c[0] as f64, c[1] as f64, c[2] as f64])
                    .collect(),
            )
        };
        let material = m
            .material_id
            .and_then(|i| materials.get(i).map(|mat| (i, mat)));
        let diffuse_map = material.and_then(|(i, mat)| {
            mat.diffuse_texture
                .as_ref()
                .filter(|t| !t.trim().is_empty())
                .map(|t| mtl_dir_of(i).join(t.trim()))
        });
        let texcoords = if diffuse_map.is_none() {
            None
        } else if m.texcoords.len() != nv * 2 {
            missing_uvs.push(name.clone());
            None
        } else {
            Some(
                m.texcoords
                    .chunks_exact(2)
                    .map(|c| [c[0] as f64, c[1] as f64])
                    .collect(),
            )
        };
        let ks = material.and_then(|(_, mat)| mat.specular).and_then(|ks| {
            if ks.iter().all(|c| c.is_finite() && (0.0..=1.0).contains(c)) {
                Some(ks.map(f64::from))
            } else {
                warnings.push(format!(
                    "OBJ file {}: material `{}` has Ks {ks:?} outside [0, 1]; no specular term",
                    path.display(),
                    mat_name(material)
                ));
                None
            }
        });
        let ns = material
            .and_then(|(_, mat)| mat.shininess)
            .map(f64::from)
            .filter(|n| n.is_finite() && *n >= 0.0)
            .map(|n| n.min(crate::scene::MAX_SHININESS));
        if let Some((_, mat)) = material {
            if mat.emissive.is_some_and(|ke| ke.iter().any(|c| *c > 0.0)) {
                emissive.push(format!("`{name}` (material `{}`)", mat.name));
            }
        }
        let kd = match material.map(|(_, mat)| mat) {
            Some(mat) => match mat.diffuse {
                Some(kd) if kd.iter().all(|c| c.is_finite() && (0.0..=1.0).contains(c)) => {
                    Some(kd.map(f64::from))
                }
                Some(kd) => {
                    warnings.push(format!(
                        "OBJ file {}: material `{}` has Kd {kd:?} outside [0, 1]; using the default grey albedo",
                        path.display(),
                        mat.name
                    ));
                    None
                }
                None => None,
            },
            None => None,
        };
        out.push(RawModel {
            name,
            positions,
            normals,
            texcoords,
            indices,
            kd,
            diffuse_map,
            ks,
            ns,
        });
    }
    let groups = |names: &[String]| -> String {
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
    };
    if !missing_normals.is_empty() {
        warnings.push(format!(
            "OBJ file {}: {} group(s) have vertices without a normal ({}); their normals are generated instead",
            path.display(),
            missing_normals.len(),
            groups(&missing_normals)
        ));
    }
    if !missing_uvs.is_empty() {
        warnings.push(format!(
            "OBJ file {}: {} textured group(s) have vertices without texture coordinates ({}); they use the Kd colour",
            path.display(),
            missing_uvs.len(),
            groups(&missing_uvs)
        ));
    }
    if !emissive.is_empty() {
        warnings.push(format!(
            "OBJ file {}: emissive material (Ke) on {}: emission from meshes is not part of the light model (only [[light]] segments emit); rendered as a diffuse surface",
            path.display(),
            emissive.join(", ")
        ));
    }
    if out.iter().all(|m| m.indices.is_empty()) {
        return Err(ObjError {
            line: None,
            message: "no faces: expected at least one `f` line with 3 or more vertices".into(),
        });
    }
    Ok(out)
}

fn mat_name(m: Option<(usize, &tobj::Material)>) -> &str {
    m.map_or("", |(_, mat)| mat.name.as_str())
}

/// Line-numbered checks of vertex data and face indices, before tobj sees the text.
fn validate(text: &str) -> Result<(), ObjError> {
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
            Some("v") => {
                seen[0] += 1;
                let xs: Vec<&str> = words.collect();
                check_floats(ln, "vertex", &xs, 3, true)?;
            }
            Some("vt") => {
                seen[1] += 1;
                let xs: Vec<&str> = words.collect();
                check_floats(ln, "texture coordinate", &xs, 2, false)?;
            }
            Some("vn") => {
                seen[2] += 1;
                let xs: Vec<&str> = words.collect();
                check_floats(ln, "normal", &xs, 3, false)?;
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

fn check_floats(
    ln: usize,
    what: &str,
    xs: &[&str],
    n: usize,
    finite: bool,
) -> Result<(), ObjError> {
    if xs.len() < n {
        return Err(ObjError::at(
            ln,
            format!(
                "{what} with {} numbers (truncated file?): expected {n}",
                xs.len()
            ),
        ));
    }
    for x in &xs[..n] {
        match x.parse::<f32>() {
            Ok(v) if finite && !v.is_finite() => {
                return Err(ObjError::at(
                    ln,
                    format!("{what} coordinate `{x}` is not finite: expected finite numbers"),
                ))
            }
            Ok(_) => {}
            Err(_) => {
                return Err(ObjError::at(
                    ln,
                    format!("{what} coordinate `{x}` is not a number: expected {n} numbers"),
                ))
            }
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
