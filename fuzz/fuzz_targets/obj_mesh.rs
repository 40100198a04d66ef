//! OBJ path: arbitrary bytes as an OBJ file, read through our validation pass and tobj into
//! the loader's mesh building (placement, welding, degenerate-triangle removal). Either a
//! scene with in-range indices and finite vertices, or an error naming the OBJ file.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use penumbra_fuzz::{assert_names_the_scene, load, obj_scene, scratch};

fn dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| scratch("obj"))
}

fuzz_target!(|data: &[u8]| {
    let d = dir();
    std::fs::write(d.join("fuzz.obj"), data).unwrap();
    let text = obj_scene(
        "transform = { scale = 2.0, rotate_deg = [10, 20, 30], translate = [1, 2, 3] }\n",
    );
    match load(&text, d) {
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
        Err(e) => assert_names_the_scene(&e),
    }
});
