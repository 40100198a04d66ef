//! Texture path: arbitrary bytes as the PNG or JPEG file that an MTL's `map_Kd` names (the
//! format is told by the content), through the loader: the regular-file gate and header
//! parse at load, the render's memory check (with a 1 GiB limit, as `--max-memory 1`), and
//! decoding. Either texels in [0, 1] wherever the quad is sampled, or a warning and the Kd
//! colour. Never a panic, hang or abort.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;

fn dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("penumbra-fuzz-tex-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(
            d.join("fuzz.obj"),
            "mtllib fuzz.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\n\
             usemtl m\nf 1/1 2/2 3/3\nf 2/2 4/4 3/3\n",
        )
        .unwrap();
        std::fs::write(
            d.join("fuzz.mtl"),
            "newmtl m\nKd 0.25 0.5 0.75\nmap_Kd fuzz.img\n",
        )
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
    std::fs::write(d.join("fuzz.img"), data).unwrap();
    let scene = match penumbra::scene::load_str(SCENE, d, std::path::Path::new("fuzz.toml")) {
        Ok(s) => s,
        Err(e) => panic!("a texture never fails the load: {e}"),
    };
    let limit = Some((1u64 << 30, "fuzz limit".to_string()));
    if penumbra::render::tiles::check(&scene, 1, limit).is_err() {
        return;
    }
    scene.decode_textures();
    for m in &scene.meshes {
        for t in 0..m.triangle_count() {
            for (u, v) in [(0.0, 0.0), (0.3, 0.6), (1.0, 0.0), (0.0, 1.0)] {
                let a = m.albedo_at(t, u, v);
                assert!(a.iter().all(|x| (0.0..=1.0).contains(x)), "{a:?}");
            }
        }
    }
});
