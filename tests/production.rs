//! Production layouts: huge ground planes, far fixtures, lights
//! mounted on surfaces, concave creases, tiles. Each scene is written inline.

use std::path::Path;

use penumbra::render::{self, primary, Frame, Limits};
use penumbra::scene::{self, Sampling, Scene};
use penumbra::shadows::{Method, Selection, SelectionOptions};

fn load(text: &str) -> Scene {
    scene::load::load_str(text, Path::new("."), Path::new("mem/scene.toml")).unwrap()
}

fn sampled(n: u32) -> Method {
    Method::Sampled {
        samples: n,
        sampling: Sampling::Stratified,
    }
}

fn analytic() -> Method {
    Method::Analytic {
        selection: Selection::Rob,
        opts: SelectionOptions::default(),
    }
}

fn frame(s: &Scene, m: &Method) -> Frame {
    render::render(s, m, 1, &|_| {}).unwrap().0
}

/// Which pixels see geometry.
fn covered(s: &Scene) -> Vec<bool> {
    let p = render::prepare(s).unwrap();
    let g = primary::trace(s, &p.embree, &p.geom_mesh, 1, &|_| {});
    g.samples.iter().map(Option::is_some).collect()
}

/// Largest difference of 8-bit sRGB channels over the pixels `mask` keeps.
fn max_diff8(a: &Frame, b: &Frame, mask: &[bool]) -> u8 {
    let (a, b) = (a.to_srgb8(0.0), b.to_srgb8(0.0));
    let mut m = 0;
    for (i, keep) in mask.iter().enumerate() {
        if *keep {
            for c in 0..3 {
                m = m.max(a[3 * i + c].abs_diff(b[3 * i + c]));
            }
        }
    }
    m
}

fn mean(f: &Frame) -> f64 {
    f.pixels
        .iter()
        .map(|p| p.iter().map(|&c| c as f64).sum::<f64>())
        .sum::<f64>()
        / (3 * f.pixels.len()) as f64
}

const GROUND_CAMERA: &str =
    "[camera]\neye = [3, -4, 2.5]\nlook_at = [0, 0, 0.3]\nwidth = 48\nheight = 36\n\
    [[light]]\na = [-1, -0.5, 2.5]\nb = [1, 0.5, 2.5]\nintensity = 3\n\
    [[mesh]]\ngenerator = \"box\"\nparams = { min = [-0.4, -0.4, 0], max = [0.4, 0.4, 0.7] }\n\
    [[mesh]]\ngenerator = \"blocks\"\nparams = { n = 3, cell = 0.2, gap = 0.1, seed = 2 }\n\
    transform = { translate = [1.0, -0.8, 0] }\n";

fn ground(size: f64, extra: &str) -> Scene {
    load(&format!(
        "{GROUND_CAMERA}[[mesh]]\ngenerator = \"plane\"\nparams = {{ size = [{size}, {size}] }}\n{extra}"
    ))
}

/// The receiver offset follows the hit point's own precision, not the scene's size:
/// a ground plane grown from 6 to 1e6 units, or a dark light 1e6 away, changes no pixel
/// that both scenes see, in any shadow mode.
#[test]
fn a_huge_ground_plane_or_a_far_fixture_changes_nothing() {
    let small = ground(6.0, "");
    let mask = covered(&small);
    assert!(mask.iter().filter(|&&c| c).count() > mask.len() / 2);
    let huge = ground(1e6, "");
    let far = ground(
        6.0,
        "[[light]]\na = [1e6, 0, 10]\nb = [1e6, 1, 10]\nintensity = 0\n",
    );
    for m in [Method::None, sampled(16), analytic()] {
        let base = frame(&small, &m);
        for (name, other) in [("1e6 plane", &huge), ("far light", &far)] {
            let d = max_diff8(&base, &frame(other, &m), &mask);
            assert!(d <= 1, "{name}, {m:?}: pixels differ by {d}/255");
        }
    }
}

/// Embree's side: a shadow ray leaving a triangle 1e6 across must not hit that
/// triangle again (f32 error of 0.06 near the origin): the lit floor stays lit. The plane
/// is tilted, so that its vertices' coordinates carry f32 error in every axis.
#[test]
fn a_huge_triangle_does_not_shadow_itself() {
    let s = load(
        "[camera]\neye = [0, -3, 2.5]\nlook_at = [0, 0, 0.15]\nwidth = 24\nheight = 18\n\
         [[light]]\na = [-1, 0, 2.2]\nb = [1, 0, 2.2]\n\
         [[mesh]]\ntriangles = [[[-1e6, -1e6, -500000.3], [1e6, -1e6, 100000.7], [0, 1e6, 200000.1]]]\n",
    );
    let p = render::prepare(&s).unwrap();
    let g = primary::trace(&s, &p.embree, &p.geom_mesh, 1, &|_| {});
    let (receivers, _) = g.receivers();
    assert_eq!(receivers.len(), 24 * 18);
    let r = render::shadow_pass(&s, &p, &receivers, &sampled(8)).unwrap();
    let dark = r.visible_fraction.iter().filter(|&&f| f != 1.0).count();
    assert_eq!(
        dark, 0,
        "{dark} receivers see part of the light hidden by their own floor"
    );
}

/// A light mounted on a surface (flush with a ceiling, lying in a floor, in a box
/// face) renders the same analytic and sampled, and sampled is not black.
#[test]
fn lights_mounted_on_surfaces_render_the_same_both_ways() {
    let camera = "[camera]\neye = [0, -1.9, 1.5]\nlook_at = [0, 0, 1.2]\nfov_deg = 90\nwidth = 40\nheight = 30\n";
    let room = "[[mesh]]\ngenerator = \"box\"\nparams = { min = [-2, -2, 0], max = [2, 2, 3] }\n\
                [[mesh]]\ngenerator = \"box\"\nparams = { min = [-0.3, -0.3, 0], max = [0.3, 0.3, 0.8] }\n";
    for (name, light) in [
        ("flush with the ceiling", "a = [-1, 0, 3]\nb = [1, 0, 3]"),
        ("lying in the floor", "a = [-1.5, 1, 0]\nb = [1.5, 1, 0]"),
        (
            "in a box face",
            "a = [-0.2, -0.3, 0.4]\nb = [0.2, -0.3, 0.4]",
        ),
        ("crossing the floor", "a = [1, 1, -0.5]\nb = [1, 1, 0.5]"),
    ] {
        let s = load(&format!(
            "{camera}[[light]]\n{light}\nintensity = 4\n{room}"
        ));
        let a = frame(&s, &analytic());
        let b = frame(
            &s,
            &Method::Sampled {
                samples: 1024,
                sampling: Sampling::Regular,
            },
        );
        let mask = vec![true; a.pixels.len()];
        let d = max_diff8(&a, &b, &mask);
        assert!(mean(&a) > 0.01, "{name}: the analytic image is black");
        let rel = (mean(&a) - mean(&b)).abs() / mean(&a);
        assert!(rel < 0.01, "{name}: means {} and {}", mean(&a), mean(&b));
        assert!(d <= 6, "{name}: pixels differ by {d}/255");
    }
}

/// The image is byte-identical whatever the tiling, in every shadow mode and with
/// jittered subpixel samples (spp 3) or pieces of one row (spp 64).
#[test]
fn tiles_give_the_same_bytes() {
    let s = ground(6.0, "");
    for spp in [1, 3, 64] {
        let mut s = s.clone();
        s.camera.width = 20;
        s.camera.height = 9;
        for m in [Method::None, sampled(4), analytic()] {
            let whole = render::render(&s, &m, spp, &|_| {}).unwrap().0;
            for tile in [1, 37, 200] {
                let limits = Limits {
                    tile_samples: Some(tile),
                    ..Default::default()
                };
                let tiled = render::render_within(&s, &m, spp, &limits, &|_, _, _| {})
                    .unwrap()
                    .0;
                let same = whole
                    .pixels
                    .iter()
                    .zip(&tiled.pixels)
                    .all(|(a, b)| a.map(f32::to_bits) == b.map(f32::to_bits));
                assert!(
                    same && whole.pixels.len() == tiled.pixels.len(),
                    "spp {spp}, tile {tile}, {m:?}"
                );
            }
        }
    }
}

/// A request that cannot fit is refused before anything is allocated, naming the
/// estimate and the limit.
#[test]
fn a_render_larger_than_memory_is_refused_up_front() {
    let mut s = ground(6.0, "");
    s.camera.width = 16384;
    s.camera.height = 16384;
    let limits = Limits {
        memory: Some((1 << 30, "limit given".into())),
        ..Default::default()
    };
    let t = std::time::Instant::now();
    let e = render::render_within(&s, &Method::None, 1, &limits, &|_, _, _| {})
        .unwrap_err()
        .to_string();
    assert!(t.elapsed().as_secs() < 2);
    assert!(
        e.contains("estimated")
            && e.contains("frame 6.00 GiB")
            && e.contains("1.00 GiB limit given"),
        "{e}"
    );
}

/// At a concave crease where the floor's edge meets a wall (the Cornell box's
/// floor and walls, coordinates as in its OBJ), both methods see the same receiver, so no
/// floor receiver is dark in analytic and lit in sampled, and sampled converges there as N
/// grows. Before, receivers a hair behind the wall in f64 rounded to its front in f32.
#[test]
fn concave_creases_agree_between_methods() {
    let quad = |q: [[f64; 3]; 4]| {
        format!(
            "[{:?}, {:?}, {:?}], [{:?}, {:?}, {:?}],\n",
            q[0], q[1], q[2], q[0], q[2], q[3]
        )
    };
    let mut tris = String::new();
    for q in [
        [
            [-1.01, 0.0, 0.99],
            [1.0, 0.0, 0.99],
            [1.0, 0.0, -1.04],
            [-0.99, 0.0, -1.04],
        ],
        [
            [-1.02, 1.99, 0.99],
            [-1.02, 1.99, -1.04],
            [1.0, 1.99, -1.04],
            [1.0, 1.99, 0.99],
        ],
        [
            [-0.99, 0.0, -1.04],
            [1.0, 0.0, -1.04],
            [1.0, 1.99, -1.04],
            [-1.02, 1.99, -1.04],
        ],
        [
            [1.0, 0.0, -1.04],
            [1.0, 0.0, 0.99],
            [1.0, 1.99, 0.99],
            [1.0, 1.99, -1.04],
        ],
        [
            [-1.01, 0.0, 0.99],
            [-0.99, 0.0, -1.04],
            [-1.02, 1.99, -1.04],
            [-1.02, 1.99, 0.99],
        ],
    ] {
        tris += &quad(q);
    }
    let s = load(&format!(
        "[camera]\neye = [0, 1, 3.9]\nlook_at = [0, 1, 0]\nup = [0, 1, 0]\nfov_deg = 40\n\
         width = 320\nheight = 320\n\
         [[light]]\na = [-0.3, 1.9, 0]\nb = [0.3, 1.9, 0]\nintensity = 2\n\
         [[mesh]]\ntriangles = [\n{tris}]\n"
    ));
    let p = render::prepare(&s).unwrap();
    let g = primary::trace(&s, &p.embree, &p.geom_mesh, 1, &|_| {});
    // The floor's receivers near the right wall's crease.
    let (receivers, _) = g.receivers();
    let receivers: Vec<_> = receivers
        .into_iter()
        .filter(|r| r.x.y < 0.01 && r.x.x > 0.9)
        .collect();
    assert!(receivers.len() > 100);
    let exact = render::shadow_pass(&s, &p, &receivers, &analytic()).unwrap();
    let emax = exact.irradiance.iter().cloned().fold(0.0, f64::max);
    let err = |n: u32| -> f64 {
        let m = Method::Sampled {
            samples: n,
            sampling: Sampling::Regular,
        };
        let r = render::shadow_pass(&s, &p, &receivers, &m).unwrap();
        let dark_lit = exact
            .irradiance
            .iter()
            .zip(&r.irradiance)
            .filter(|(&a, &b)| a == 0.0 && b > 0.1 * emax)
            .count();
        assert_eq!(
            dark_lit, 0,
            "N = {n}: receivers dark in analytic, lit in sampled"
        );
        exact
            .irradiance
            .iter()
            .zip(&r.irradiance)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
            / emax
    };
    let (coarse, fine) = (err(64), err(1024));
    assert!(
        fine < coarse / 4.0,
        "max error {coarse} at N = 64, {fine} at N = 1024"
    );
}
