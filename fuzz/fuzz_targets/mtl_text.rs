//! MTL path: arbitrary bytes as the MTL file of an OBJ (two materials used, a small texture
//! beside it), through the loader: our MTL reader and the numeric-field table, tobj's
//! material names, texture opening, the memory check and decoding. Either a scene whose
//! materials are in range (albedo and specular in [0, 1], shininess in [0, 10000]), or an
//! error naming the scene file. Never a panic, hang or abort.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use penumbra_fuzz::{
    assert_albedo_in_unit, assert_names_the_scene, decode_within_limit, load, obj_scene, scratch,
    write_quad_obj,
};

fn dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = scratch("mtl");
        write_quad_obj(&d, ["m", "n"]);
        image::RgbImage::from_fn(4, 4, |x, y| image::Rgb([60 * x as u8, 60 * y as u8, 9]))
            .save_with_format(d.join("t.png"), image::ImageFormat::Png)
            .unwrap();
        d
    })
}

fuzz_target!(|data: &[u8]| {
    let d = dir();
    std::fs::write(d.join("fuzz.mtl"), data).unwrap();
    match load(&obj_scene(""), d) {
        Ok(scene) => {
            decode_within_limit(&scene);
            for m in &scene.meshes {
                let unit = |c: &[f32; 3]| c.iter().all(|x| (0.0..=1.0).contains(x));
                assert!(unit(&m.albedo) && unit(&m.specular), "{m:?}");
                assert!((0.0..=10_000.0).contains(&m.shininess), "{}", m.shininess);
                assert_albedo_in_unit(m, &[(0.25, 0.25)]);
            }
        }
        Err(e) => assert_names_the_scene(&e),
    }
});
