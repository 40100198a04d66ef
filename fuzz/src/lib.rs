//! What the fuzz targets share: a scratch folder per target and process, the quad OBJ
//! that the MTL and texture targets hang their material on, the scene around a fuzzed
//! file, the load under the name every error must start with, and the render's order of
//! the memory check before texture decoding.

use std::path::{Path, PathBuf};

use penumbra::scene::{self, Mesh, Scene, SceneError};

/// The file name the scenes are loaded under: every load error must start with it.
pub const SCENE_FILE: &str = "fuzz.toml";

/// A fresh folder for `target`'s files in this process (the fuzzer's workers are
/// processes, so each writes its own files).
pub fn scratch(target: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("penumbra-fuzz-{target}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A unit quad of two textured triangles in `fuzz.obj`, naming the library `fuzz.mtl`:
/// `materials` are the `usemtl` names of its two faces.
pub fn write_quad_obj(dir: &Path, materials: [&str; 2]) {
    let [m, n] = materials;
    let use_n = if m == n {
        String::new()
    } else {
        format!("usemtl {n}\n")
    };
    std::fs::write(
        dir.join("fuzz.obj"),
        format!(
            "mtllib fuzz.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\n\
             usemtl {m}\nf 1/1 2/2 3/3\n{use_n}f 2/2 4/4 3/3\n"
        ),
    )
    .unwrap();
}

/// A small scene: a camera, one light, and one mesh from `fuzz.obj` with the extra keys
/// `mesh_keys` (one `key = value` a line, or nothing).
pub fn obj_scene(mesh_keys: &str) -> String {
    format!(
        "[camera]\neye = [0, -5, 1]\nlook_at = [0, 0, 0]\nwidth = 8\nheight = 8\n\
         [[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\n\
         [[mesh]]\nobj = \"fuzz.obj\"\n{mesh_keys}"
    )
}

/// Loads `text` with paths relative to `dir`, under [`SCENE_FILE`].
pub fn load(text: &str, dir: &Path) -> Result<Scene, SceneError> {
    scene::load_str(text, dir, Path::new(SCENE_FILE))
}

/// A load error must name the scene file first.
pub fn assert_names_the_scene(e: &SceneError) {
    let s = e.to_string();
    assert!(s.starts_with(SCENE_FILE), "{s}");
}

/// The render's order: the memory estimate checked (under 1 GiB, as `--max-memory 1`),
/// then the textures decoded. False where the estimate is refused (nothing decoded).
pub fn decode_within_limit(scene: &Scene) -> bool {
    let limit = Some((1u64 << 30, "fuzz limit".to_string()));
    if penumbra::render::tiles::check(scene, 1, limit).is_err() {
        return false;
    }
    scene.decode_textures();
    true
}

/// The albedo of every triangle of `m` at the barycentrics `(u, v)` is in [0, 1].
pub fn assert_albedo_in_unit(m: &Mesh, at: &[(f64, f64)]) {
    for t in 0..m.triangle_count() {
        for &(u, v) in at {
            let a = m.albedo_at(t, u, v);
            assert!(a.iter().all(|x| (0.0..=1.0).contains(x)), "{a:?}");
        }
    }
}
