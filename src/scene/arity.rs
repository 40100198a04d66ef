//! Fixed-length arrays of the scene file, checked for their exact length: serde reads the
//! first three elements of `eye = [0, -5, 2, "x"]` into `[f64; 3]` and ignores the rest, and
//! a four-vertex entry in `triangles` would become a triangle. The schema is `desc`'s alone:
//! each fixed-length array there is a [`Fixed`] that counts what the file wrote, and this
//! pass walks the parsed description in file order, so that a longer array is an error at
//! its line. Every table is destructured field by field, so a key added to `desc` does not
//! compile until it is placed here, checked or not.

use std::ops::Range;

use toml::Spanned;

use super::desc::{
    CameraDesc, Fixed, LightDesc, MaterialDesc, MeshDesc, RenderDesc, SceneDesc, TransformDesc,
};

/// The span of an array that is too long, and a message naming it.
type TooLong = (Range<usize>, String);

fn exact<T, const N: usize>(what: &str, a: &Spanned<Fixed<T, N>>) -> Result<(), TooLong> {
    let len = a.get_ref().len;
    if len > N {
        return Err((
            a.span(),
            format!("{what} has {len} elements: expected exactly {N}"),
        ));
    }
    Ok(())
}

fn optional<T, const N: usize>(
    what: &str,
    a: &Option<Spanned<Fixed<T, N>>>,
) -> Result<(), TooLong> {
    a.as_ref().map_or(Ok(()), |a| exact(what, a))
}

/// Checks the fixed-length arrays of a parsed scene; the error is the span of the first
/// array that is too long and a message naming it.
pub fn check(doc: &SceneDesc) -> Result<(), TooLong> {
    let SceneDesc {
        camera,
        light,
        mesh,
        render,
    } = doc;
    let CameraDesc {
        eye,
        look_at,
        up,
        fov_deg: _,
        width: _,
        height: _,
    } = camera.get_ref();
    exact("camera: eye", eye)?;
    exact("camera: look_at", look_at)?;
    optional("camera: up", up)?;
    for (i, l) in light.iter().enumerate() {
        let LightDesc {
            a,
            b,
            color,
            intensity: _,
            emission: _,
            radius: _,
        } = l.get_ref();
        exact(&format!("light {}: a", i + 1), a)?;
        exact(&format!("light {}: b", i + 1), b)?;
        optional(&format!("light {}: color", i + 1), color)?;
    }
    for (i, m) in mesh.iter().enumerate() {
        mesh_arrays(&format!("mesh {}", i + 1), m.get_ref())?;
    }
    if let Some(r) = render {
        let RenderDesc {
            shadows: _,
            samples: _,
            sampling: _,
            sectors: _,
            bands: _,
            spp: _,
            ambient,
            background,
        } = r;
        optional("render: ambient", ambient)?;
        optional("render: background", background)?;
    }
    Ok(())
}

/// A `[[mesh]]` entry's arrays: each inline triangle and its vertices, the transform's
/// rotation and translation (its per-axis `scale` is strict already: see `desc::Scale`),
/// the material's colours.
fn mesh_arrays(name: &str, m: &MeshDesc) -> Result<(), TooLong> {
    let MeshDesc {
        obj: _,
        triangles,
        generator: _,
        params: _,
        vertices,
        indices,
        normals,
        uvs,
        transform,
        material,
        smooth_angle_deg: _,
    } = m;
    for (k, t) in triangles.iter().flat_map(|t| t.get_ref()).enumerate() {
        exact(&format!("{name}: triangle {}", k + 1), t)?;
        for (j, v) in t.get_ref().iter().enumerate() {
            exact(&format!("{name}: triangle {} vertex {}", k + 1, j + 1), v)?;
        }
    }
    // An indexed mesh's rows (the loader names the mesh, the table they are in, itself).
    let rows = |key: &str, list: Option<&Vec<Spanned<super::desc::Vec3>>>| {
        for (k, v) in list.into_iter().flatten().enumerate() {
            exact(&format!("{key} {}", k + 1), v)?;
        }
        Ok::<(), TooLong>(())
    };
    rows("vertex", vertices.as_ref().map(Spanned::get_ref))?;
    for (k, v) in indices.iter().flat_map(|t| t.get_ref()).enumerate() {
        exact(&format!("index triple {}", k + 1), v)?;
    }
    rows("normal", normals.as_ref().map(Spanned::get_ref))?;
    for (k, v) in uvs.iter().flat_map(|t| t.get_ref()).enumerate() {
        exact(&format!("uv {}", k + 1), v)?;
    }
    if let Some(t) = transform {
        let TransformDesc {
            scale: _,
            rotate_deg,
            translate,
        } = t;
        optional(&format!("{name}: transform rotate_deg"), rotate_deg)?;
        optional(&format!("{name}: transform translate"), translate)?;
    }
    if let Some(mt) = material {
        let MaterialDesc {
            albedo,
            specular,
            shininess: _,
            texture: _,
        } = mt;
        optional(&format!("{name}: material albedo"), albedo)?;
        optional(&format!("{name}: material specular"), specular)?;
    }
    Ok(())
}
