//! OBJ path: arbitrary bytes as an OBJ file, read through our validation pass and tobj into
//! the loader's mesh building (placement, welding, degenerate-triangle removal). Either a
//! scene with in-range indices and finite vertices, or an error naming the OBJ file.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;

fn dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("penumbra-fuzz-obj-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    })
}

const SCENE: &str = r#"
[camera]
eye = [0, -5, 1]
look_at = [0, 0, 0]
width = 8
height = 8
[[light]]
a = [-1, 0, 3]
b = [1, 0, 3]
[[mesh]]
obj = "fuzz.obj"
transform = { scale = 2.0, rotate_deg = [10, 20, 30], translate = [1, 2, 3] }
"#;

fuzz_target!(|data: &[u8]| {
    let d = dir();
    std::fs::write(d.join("fuzz.obj"), data).unwrap();
    match penumbra::scene::load_str(SCENE, d, std::path::Path::new("fuzz.toml")) {
        Ok(scene) => {
            for m in &scene.meshes {
                for t in &m.indices {
                    for &k in t {
                        let p = m.positions[k as usize];
                        assert!(p.iter().all(|x| x.is_finite()));
                    }
                }
            }
        }
        Err(e) => {
            let s = e.to_string();
            assert!(s.starts_with("fuzz.toml"), "{s}");
        }
    }
});
