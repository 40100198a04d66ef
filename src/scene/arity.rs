//! Fixed-length arrays of the scene file, checked for their exact length: serde reads the
//! first three elements of `eye = [0, -5, 2, "x"]` into `[f64; 3]` and ignores the rest, and
//! a four-vertex entry in `triangles` would become a triangle. This pass reads the same keys
//! as raw arrays, with their spans, so that a longer array is an error at its line.

use std::ops::Range;

use serde::Deserialize;
use toml::{Spanned, Value};

type Arr = Option<Spanned<Vec<Value>>>;
/// A `triangles` entry: three vertices, each an array, with their spans.
type Triangle = Spanned<Vec<Spanned<Vec<Value>>>>;

#[derive(Deserialize, Default)]
struct Doc {
    #[serde(default)]
    camera: Option<Camera>,
    #[serde(default)]
    light: Vec<Light>,
    #[serde(default)]
    mesh: Vec<Mesh>,
    #[serde(default)]
    render: Option<Render>,
}

#[derive(Deserialize, Default)]
struct Camera {
    #[serde(default)]
    eye: Arr,
    #[serde(default)]
    look_at: Arr,
    #[serde(default)]
    up: Arr,
}

#[derive(Deserialize, Default)]
struct Light {
    #[serde(default)]
    a: Arr,
    #[serde(default)]
    b: Arr,
    #[serde(default)]
    color: Arr,
}

#[derive(Deserialize, Default)]
struct Transform {
    #[serde(default)]
    rotate_deg: Arr,
    #[serde(default)]
    translate: Arr,
}

#[derive(Deserialize, Default)]
struct Material {
    #[serde(default)]
    albedo: Arr,
}

#[derive(Deserialize, Default)]
struct Mesh {
    #[serde(default)]
    triangles: Option<Vec<Triangle>>,
    #[serde(default)]
    vertices: Option<Vec<Spanned<Vec<Value>>>>,
    #[serde(default)]
    indices: Option<Vec<Spanned<Vec<Value>>>>,
    #[serde(default)]
    normals: Option<Vec<Spanned<Vec<Value>>>>,
    #[serde(default)]
    uvs: Option<Vec<Spanned<Vec<Value>>>>,
    #[serde(default)]
    transform: Option<Transform>,
    #[serde(default)]
    material: Option<Material>,
}

#[derive(Deserialize, Default)]
struct Render {
    #[serde(default)]
    ambient: Arr,
    #[serde(default)]
    background: Arr,
}

fn exact<T>(what: &str, a: &Spanned<Vec<T>>, n: usize) -> Result<(), (Range<usize>, String)> {
    let len = a.get_ref().len();
    if len > n {
        return Err((
            a.span(),
            format!("{what} has {len} elements: expected exactly {n}"),
        ));
    }
    Ok(())
}

/// Checks the fixed-length arrays of the scene text; the error is the span of the first
/// array that is too long and a message naming it. Text that does not deserialize here
/// (wrong types) is left to the loader's own, fuller messages.
pub fn check(text: &str) -> Result<(), (Range<usize>, String)> {
    let Ok(doc) = toml::from_str::<Doc>(text) else {
        return Ok(());
    };
    let three = |what: &str, a: &Arr| a.as_ref().map_or(Ok(()), |a| exact(what, a, 3));
    if let Some(c) = &doc.camera {
        three("camera: eye", &c.eye)?;
        three("camera: look_at", &c.look_at)?;
        three("camera: up", &c.up)?;
    }
    for (i, l) in doc.light.iter().enumerate() {
        three(&format!("light {}: a", i + 1), &l.a)?;
        three(&format!("light {}: b", i + 1), &l.b)?;
        three(&format!("light {}: color", i + 1), &l.color)?;
    }
    for (i, m) in doc.mesh.iter().enumerate() {
        let name = format!("mesh {}", i + 1);
        for (k, t) in m.triangles.iter().flatten().enumerate() {
            exact(&format!("{name}: triangle {}", k + 1), t, 3)?;
            for (j, v) in t.get_ref().iter().enumerate() {
                exact(
                    &format!("{name}: triangle {} vertex {}", k + 1, j + 1),
                    v,
                    3,
                )?;
            }
        }
        for (key, list, n) in [
            ("vertex", &m.vertices, 3),
            ("index triple", &m.indices, 3),
            ("normal", &m.normals, 3),
            ("uv", &m.uvs, 2),
        ] {
            for (k, v) in list.iter().flatten().enumerate() {
                // The loader names the mesh (the table the array is in) itself.
                exact(&format!("{key} {}", k + 1), v, n)?;
            }
        }
        if let Some(t) = &m.transform {
            three(&format!("{name}: transform rotate_deg"), &t.rotate_deg)?;
            three(&format!("{name}: transform translate"), &t.translate)?;
        }
        if let Some(mt) = &m.material {
            three(&format!("{name}: material albedo"), &mt.albedo)?;
        }
    }
    if let Some(r) = &doc.render {
        three("render: ambient", &r.ambient)?;
        three("render: background", &r.background)?;
    }
    Ok(())
}
