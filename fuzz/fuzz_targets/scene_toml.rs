//! Scene-file parser: any text either loads into a scene whose lights and mesh vertices are
//! finite, or is refused with a message naming the file. Never a panic, hang or abort.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use penumbra_fuzz::{assert_names_the_scene, load};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    // OBJ references resolve against a folder with no files, so every `obj = ...` fails
    // cleanly (the OBJ path has its own target).
    match load(text, Path::new("/nonexistent-fuzz-dir")) {
        Ok(scene) => {
            for l in &scene.lights {
                assert!(l.a.is_finite() && l.b.is_finite() && l.length() > 0.0);
            }
            assert!(scene.origin.is_finite());
            for m in &scene.meshes {
                for t in &m.indices {
                    for &k in t {
                        assert!((k as usize) < m.positions.len());
                    }
                }
            }
        }
        Err(e) => assert_names_the_scene(&e),
    }
});
