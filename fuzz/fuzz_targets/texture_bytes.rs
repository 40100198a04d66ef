//! Texture path: arbitrary bytes as the PNG or JPEG file that an MTL's `map_Kd` names (the
//! format is told by the content), through the loader: the regular-file gate and header
//! parse at load, the render's memory check (with a 1 GiB limit, as `--max-memory 1`), and
//! decoding. Either texels in [0, 1] wherever the quad is sampled, or a warning and the Kd
//! colour. Never a panic, hang or abort.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use penumbra_fuzz::{
    assert_albedo_in_unit, decode_within_limit, load, obj_scene, scratch, write_quad_obj,
};

fn dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = scratch("tex");
        write_quad_obj(&d, ["m", "m"]);
        std::fs::write(
            d.join("fuzz.mtl"),
            "newmtl m\nKd 0.25 0.5 0.75\nmap_Kd fuzz.img\n",
        )
        .unwrap();
        d
    })
}

fuzz_target!(|data: &[u8]| {
    let d = dir();
    std::fs::write(d.join("fuzz.img"), data).unwrap();
    let scene = match load(&obj_scene(""), d) {
        Ok(s) => s,
        Err(e) => panic!("a texture never fails the load: {e}"),
    };
    if !decode_within_limit(&scene) {
        return;
    }
    for m in &scene.meshes {
        assert_albedo_in_unit(m, &[(0.0, 0.0), (0.3, 0.6), (1.0, 0.0), (0.0, 1.0)]);
    }
});
