//! MTL path: arbitrary bytes as the MTL file of an OBJ (two materials used, a small texture
//! beside it), through the loader: our MTL reader and the numeric-field table, tobj's
//! material names, texture opening, the memory check and decoding. Either a scene whose
//! materials are in range (albedo and specular in [0, 1], shininess in [0, 10000]), or an
//! error naming the scene file. Never a panic, hang or abort.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;

fn dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("penumbra-fuzz-mtl-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(
            d.join("fuzz.obj"),
            "mtllib fuzz.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\n\
             usemtl m\nf 1/1 2/2 3/3\nusemtl n\nf 2/2 4/4 3/3\n",
        )
        .unwrap();
        image::RgbImage::from_fn(4, 4, |x, y| image::Rgb([60 * x as u8, 60 * y as u8, 9]))
            .save_with_format(d.join("t.png"), image::ImageFormat::Png)
            .unwrap();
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
"#;

fuzz_target!(|data: &[u8]| {
    let d = dir();
    std::fs::write(d.join("fuzz.mtl"), data).unwrap();
    match penumbra::scene::load_str(SCENE, d, std::path::Path::new("fuzz.toml")) {
        Ok(scene) => {
            // The render's order: the estimate checked, then the textures decoded.
            let limit = Some((1u64 << 30, "fuzz limit".to_string()));
            if penumbra::render::tiles::check(&scene, 1, limit).is_ok() {
                scene.decode_textures();
            }
            for m in &scene.meshes {
                let unit = |c: &[f32; 3]| c.iter().all(|x| (0.0..=1.0).contains(x));
                assert!(unit(&m.albedo) && unit(&m.specular), "{m:?}");
                assert!((0.0..=10_000.0).contains(&m.shininess), "{}", m.shininess);
                for t in 0..m.triangle_count() {
                    let a = m.albedo_at(t, 0.25, 0.25);
                    assert!(a.iter().all(|x| (0.0..=1.0).contains(x)), "{a:?}");
                }
            }
        }
        Err(e) => {
            let s = e.to_string();
            assert!(s.starts_with("fuzz.toml"), "{s}");
        }
    }
});
