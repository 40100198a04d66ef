//! The passes (AOVs): the image is the same bit for bit with and without them, they agree
//! with the image they come from, `penumbra render --aov` writes them as named EXR layers
//! beside the image's own channels, and a render's cancel flag stops it.

mod common;

use common::*;
use penumbra::render::{self, passes::PASS_NAMES, RenderError, RenderOptions};
use penumbra::scene::Sampling;
use penumbra::shadows::Method;
use std::process::Command;
use std::sync::atomic::AtomicBool;

fn rendered(scene: &penumbra::Scene, m: &Method, spp: u32, passes: bool) -> render::Rendered {
    let opts = RenderOptions {
        passes,
        ..Default::default()
    };
    render::render_with(scene, m, spp, &opts, &|_, _, _| {}).unwrap()
}

#[test]
fn the_image_is_the_same_with_passes_and_they_agree_with_it() {
    let scene = shipped("teapot-grid.toml", 64, 48);
    for m in [analytic(), sampled(8, Sampling::Regular)] {
        let plain = rendered(&scene, &m, 1, false);
        let with = rendered(&scene, &m, 1, true);
        assert!(plain.passes.is_none());
        assert_eq!(plain.frame, with.frame, "{m:?}");
        let p = with.passes.unwrap();
        let nl = scene.lights.len();
        assert_eq!((p.width, p.height, p.lights), (64, 48, nl));
        assert_eq!(p.irradiance.len(), 64 * 48 * nl);
        // Diffuse, one sample a pixel: the image is the albedo times the lights' coloured
        // irradiance over pi plus the ambient (glossy scenes excepted).
        let glossy = scene
            .meshes
            .iter()
            .any(|m| m.specular.iter().any(|&k| k > 0.0));
        let mut lit = 0;
        for px in 0..64 * 48 {
            let cov = p.coverage[px];
            assert!(cov == 0.0 || cov == 1.0, "{cov}");
            for l in 0..nl {
                let v = p.visible[px * nl + l];
                assert!((0.0..=1.0).contains(&v), "{v}");
            }
            if cov == 0.0 {
                assert_eq!(p.position[px], [0.0; 3]);
                continue;
            }
            let n = p.normal[px];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            assert!((len - 1.0).abs() < 1e-5, "{len}");
            if glossy {
                continue;
            }
            for c in 0..3 {
                let e: f64 = (0..nl)
                    .map(|l| scene.lights[l].color[c] * p.irradiance[px * nl + l] as f64)
                    .sum();
                let amb = scene.render.ambient[c] as f64;
                let want = p.albedo[px][c] as f64 * (e / std::f64::consts::PI + amb);
                let got = with.frame.pixels[px][c] as f64;
                assert!((got - want).abs() <= 1e-5 * want.max(1e-3), "{got} {want}");
                lit += usize::from(want > 0.0);
            }
        }
        assert!(lit > 100, "{lit}");
    }
}

#[test]
fn passes_are_means_over_the_samples_that_see_a_surface() {
    let scene = shipped("teapot-grid.toml", 32, 24);
    let p = rendered(&scene, &analytic(), 4, true).passes.unwrap();
    // Edge pixels see the surface with some of their samples only.
    assert!(p.coverage.iter().any(|&c| c > 0.0 && c < 1.0));
    assert!(p
        .coverage
        .iter()
        .all(|&c| [0.0, 0.25, 0.5, 0.75, 1.0].contains(&c)));
}

#[test]
fn a_set_cancel_flag_stops_the_render() {
    let scene = shipped("teapot-grid.toml", 32, 24);
    let stop = AtomicBool::new(true);
    for m in [analytic(), sampled(4, Sampling::Stratified)] {
        let opts = RenderOptions {
            cancel: Some(&stop),
            ..Default::default()
        };
        let e = render::render_with(&scene, &m, 1, &opts, &|_, _, _| {}).unwrap_err();
        assert!(matches!(e, RenderError::Cancelled), "{e}");
    }
    // Set once the primary rays are done: the sampled pass stops between its batches.
    let stop = AtomicBool::new(false);
    let opts = RenderOptions {
        cancel: Some(&stop),
        ..Default::default()
    };
    let e = render::render_with(
        &scene,
        &sampled(4, Sampling::Stratified),
        1,
        &opts,
        &|s, _, _| {
            if s == render::Stage::Shadows {
                stop.store(true, std::sync::atomic::Ordering::Relaxed);
            }
        },
    )
    .unwrap_err();
    assert!(matches!(e, RenderError::Cancelled), "{e}");
}

/// The channels of an EXR file: name and values.
fn channels(path: &std::path::Path) -> Vec<(String, Vec<f32>)> {
    use exr::prelude::*;
    let image = read_all_flat_layers_from_file(path).unwrap();
    let layer = &image.layer_data[0];
    layer
        .channel_data
        .list
        .iter()
        .map(|c| {
            let v = match &c.sample_data {
                FlatSamples::F32(v) => v.clone(),
                other => panic!("not f32: {other:?}"),
            };
            (c.name.to_string(), v)
        })
        .collect()
}

#[test]
fn the_cli_writes_the_passes_as_named_exr_layers() {
    let dir = std::env::temp_dir().join(format!("penumbra-aov-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = repo().join("scenes/teapot-grid.toml");
    let run = |out: &str, aov: Option<&str>| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_penumbra"));
        c.args(["render", "-q", "--width", "40", "--height", "30", "-o"])
            .arg(dir.join(out))
            .arg(&scene);
        if let Some(a) = aov {
            c.args(["--aov", a]);
        }
        c.output().unwrap()
    };
    assert!(run("plain.exr", None).status.success());
    let o = run("all.exr", Some("all"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run("two.exr", Some("albedo,visible"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let plain = channels(&dir.join("plain.exr"));
    let all = channels(&dir.join("all.exr"));
    let names: Vec<&str> = all.iter().map(|(n, _)| n.as_str()).collect();
    for want in [
        "R",
        "G",
        "B",
        "irradiance.light0",
        "visible.light0",
        "position.X",
        "normal.Z",
        "albedo.G",
        "coverage.A",
    ] {
        assert!(names.contains(&want), "{want} not in {names:?}");
    }
    // The image's channels, bit for bit those of the render without passes.
    for c in ["R", "G", "B"] {
        let a = &plain.iter().find(|(n, _)| n == c).unwrap().1;
        let b = &all.iter().find(|(n, _)| n == c).unwrap().1;
        assert!(
            a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
            "{c}"
        );
    }
    let two: Vec<String> = channels(&dir.join("two.exr"))
        .into_iter()
        .map(|c| c.0)
        .collect();
    assert!(two.iter().any(|n| n == "albedo.R") && two.iter().any(|n| n == "visible.light0"));
    assert!(!two.iter().any(|n| n.starts_with("position")), "{two:?}");
    assert_eq!(PASS_NAMES.len(), 6);
    // Refused: passes into a PNG, an unknown pass.
    let o = run("x.png", Some("all"));
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("expected an output ending in .exr"));
    let o = run("x.exr", Some("depth"));
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown pass `depth`"));
    std::fs::remove_dir_all(&dir).ok();
}
