//! Lamps you can see: each light is drawn as an emissive capsule of its display radius in
//! primary visibility only; shadow rays never meet it (Embree ray masks), so it casts no
//! shadow, and it is no receiver.

use penumbra::render;
use penumbra::scene::{load_str, Scene};
use penumbra::shadows::{Method, Receiver};
use std::path::Path;

/// A floor, one light in front of the camera at z = 1, and the light's `radius` line.
fn scene(radius: &str) -> Scene {
    let text = format!(
        "[camera]\neye = [0, -4, 1]\nlook_at = [0, 0, 1]\nfov_deg = 30\nwidth = 47\nheight = 35\n\
         [[light]]\na = [-1, 0, 1]\nb = [1, 0, 1]\nintensity = 2\ncolor = [1, 0.5, 0.25]\nemission = \"tube\"\n{radius}\n\
         [[mesh]]\ngenerator = \"plane\"\nparams = {{ size = [6, 6] }}\n\
         [render]\nbackground = [0.125, 0.125, 0.125]\nsamples = 8\n"
    );
    load_str(&text, Path::new("."), Path::new("lamp.toml")).unwrap()
}

#[test]
fn lamp_is_drawn_with_the_tube_radiance() {
    let s = scene("radius = 0.05");
    let (f, _) = render::render(&s, &Method::None, 1, &|_| {}).unwrap();
    // The image is odd-sized: its centre pixel looks straight at the segment's middle.
    let (w, h) = (f.width as usize, f.height as usize);
    let centre = f.pixels[(h / 2) * w + w / 2];
    // Le = I0 / (2 rho) = 2 / 0.1 = 20, times the colour.
    assert_eq!(centre, [20.0, 10.0, 5.0]);
    // Without a radius the lamp is not drawn: the background shows.
    let s0 = scene("radius = 0");
    let (f0, _) = render::render(&s0, &Method::None, 1, &|_| {}).unwrap();
    assert_eq!(f0.pixels[(h / 2) * w + w / 2], [0.125; 3]);
    // The default radius (1% of the length) draws it too.
    let sd = scene("");
    assert!((sd.lights[0].radius - 0.02).abs() < 1e-15);
    let (fd, _) = render::render(&sd, &Method::None, 1, &|_| {}).unwrap();
    assert_eq!(fd.pixels[(h / 2) * w + w / 2], [50.0, 25.0, 12.5]);
}

/// Every shadow ray ends on the light's segment, inside the capsule: were the lamp in the
/// shadow rays' way, every sample would be occluded. The sampled irradiance of the floor is
/// the same, bit for bit, with and without the lamp, and it is lit.
#[test]
fn lamp_casts_no_shadow() {
    let receivers: Vec<Receiver> = (0..50)
        .map(|i| {
            Receiver::free(
                glam::DVec3::new(-2.0 + 0.08 * i as f64, 0.3, 1e-4),
                glam::DVec3::Z,
                i,
            )
        })
        .collect();
    let method = Method::Sampled {
        samples: 16,
        sampling: penumbra::scene::Sampling::Stratified,
    };
    let run = |s: &Scene| {
        let p = render::prepare(s).unwrap();
        render::shadow_pass(s, &p, &receivers, &method).unwrap()
    };
    let (with, without) = (run(&scene("radius = 0.2")), run(&scene("radius = 0")));
    assert_eq!(with.irradiance, without.irradiance);
    assert!(with.visible_fraction.iter().all(|&f| f == 1.0));
    assert!(with.irradiance.iter().all(|&e| e > 0.0));
}
