//! Whole scenes and the buffer's resolution (cases 15 to 19): invariance under translation
//! and scale, resolutions from 1x1 up, receivers on sector and band boundaries, a light
//! inside a closed mesh, and bad input files.

use std::f64::consts::{PI, TAU};

use glam::DVec3;

use super::{e_of, f32_tris, rob_vs_brute, v, visible, vs_sampled, z_light, EMISSIONS};
use crate::lab::stability::Checker;
use crate::light::reference::irradiance;
use crate::light::{Emission, LinearLight};
use crate::rng::Rng;
use crate::rob::{Rob, RobOptions};
use crate::scene;
use crate::visibility::Occluders;

/// A shipped scene (teapot-grid, 48x36, analytic) translated by 1e6 and scaled by 1e-6
/// and 1e6: images within 1/255, visible intervals within 1e-9 of the light.
pub(super) fn translation_and_scale(chk: &mut Checker) {
    crate::lab::stability::invariance::check(chk, 48, 36);
}

/// A point drawn uniformly in the cube [-s, s]^3 (x, then y, then z from `rng`).
fn point(rng: &mut Rng, s: f64) -> DVec3 {
    v(rng.range(-s, s), rng.range(-s, s), rng.range(-s, s))
}

/// A soup of `count` random triangles: each a centre in [-spread, spread]^3 and three
/// corners within `size` of it, drawn in that order (so a seed gives the same scene).
fn soup(rng: &mut Rng, count: usize, spread: f64, size: f64) -> Vec<[DVec3; 3]> {
    (0..count)
        .map(|_| {
            let c = point(rng, spread);
            [
                c + point(rng, size),
                c + point(rng, size),
                c + point(rng, size),
            ]
        })
        .collect()
}

/// Buffer resolutions 1x1 to 4096x1024 on a random scene: the visible sets of the
/// brute-force clipper at every resolution.
pub(super) fn buffer_resolutions(chk: &mut Checker) {
    let mut rng = Rng::new(16);
    let tris = f32_tris(soup(&mut rng, 150, 2.0, 0.3));
    let l = LinearLight::new(
        v(-0.3, 0.2, 2.5),
        v(0.4, -0.1, 2.8),
        [1.0; 3],
        1.0,
        Emission::Isotropic,
    )
    .unwrap();
    let xs: Vec<DVec3> = (0..150).map(|_| point(&mut rng, 2.5)).collect();
    let occ = Occluders::from_triangles(tris);
    for (n, m) in [(1, 1), (2, 1), (7, 3), (64, 8), (720, 50), (4096, 1024)] {
        let opts = RobOptions {
            sectors: n,
            bands: m,
            ..Default::default()
        };
        rob_vs_brute(chk, &format!("{n}x{m}"), &l, &occ, &opts, &xs);
    }
}

/// Receivers exactly on sector boundaries (theta = 2 pi i / n, and one ulp either
/// side) and band boundaries (phi = pi j / m), at coarse and default resolutions.
pub(super) fn receivers_on_sector_and_band_boundaries(chk: &mut Checker) {
    let occ = Occluders::from_triangles(f32_tris(soup(&mut Rng::new(17), 120, 1.5, 0.4)));
    let l = z_light(-1.0, 1.0, Emission::Isotropic);
    for (n, m) in [(8, 4), (720, 50)] {
        let mut xs = Vec::new();
        for i in 0..n.min(64) {
            let th = TAU * i as f64 / n as f64;
            for j in 1..m.min(16) {
                let ph = PI * j as f64 / m as f64;
                let rho = 2.5;
                let (x, y) = (rho * ph.sin() * th.cos(), rho * ph.sin() * th.sin());
                let z = 1.0 + rho * ph.cos();
                xs.push(v(x, y, z));
                xs.push(v(x.next_up(), y.next_down(), z));
                xs.push(v(x.next_down(), y.next_up(), z.next_up()));
            }
        }
        let opts = RobOptions {
            sectors: n,
            bands: m,
            ..Default::default()
        };
        rob_vs_brute(chk, &format!("boundaries {n}x{m}"), &l, &occ, &opts, &xs);
    }
}

/// The light inside a closed box: every receiver outside is dark (with culling asked
/// for too: it must refuse, the light being inside); receivers on the inner walls see the
/// whole light (the box is convex), matched against the quadrature and Embree.
pub(super) fn light_inside_a_closed_mesh(chk: &mut Checker) {
    let bx = scene::generators::generate(
        "box",
        &toml::from_str("min = [-1.0, -1.0, -1.0]\nmax = [1.0, 1.0, 1.0]").unwrap(),
    )
    .unwrap();
    chk.ok("box is closed", bx.closed);
    let meshes = [bx];
    let occ = Occluders::from_meshes(&meshes, DVec3::ZERO);
    let tris = occ.tris.clone();
    for em in EMISSIONS {
        let l = LinearLight::new(v(-0.5, 0.0, 0.0), v(0.5, 0.1, 0.2), [1.0; 3], 1.0, em).unwrap();
        for cull in [false, true] {
            let opts = RobOptions {
                cull,
                outside: vec![v(5.0, 4.0, 3.0)],
                ..Default::default()
            };
            let rob = Rob::build(&l, &occ, &opts);
            chk.ok(
                "nothing culled with the light inside",
                rob.stats().culled == 0,
            );
            for k in 0..40 {
                let a = k as f64 / 40.0 * TAU;
                let x = v(3.0 * a.cos(), 3.0 * a.sin(), -2.0 + 0.1 * k as f64);
                let n = (v(0.0, 0.0, 0.0) - x).normalize();
                let vis = visible(&rob, x);
                let e = e_of(&l, x, n, &vis);
                chk.ok(
                    &format!("outside dark at {x}: {vis:?} E={e}"),
                    vis.is_empty() && e == 0.0,
                );
            }
        }
        let mut recv = Vec::new();
        for k in 0..20 {
            let t = -0.9 + 0.09 * k as f64;
            recv.push((v(t, 0.3, -1.0 + 1e-5), v(0.0, 0.0, 1.0)));
            recv.push((v(1.0 - 1e-5, t, 0.2), v(-1.0, 0.0, 0.0)));
            recv.push((v(0.1, -1.0 + 1e-5, t), v(0.0, 1.0, 0.0)));
        }
        let xs: Vec<DVec3> = recv.iter().map(|r| r.0).collect();
        let vis = rob_vs_brute(chk, "inside", &l, &occ, &RobOptions::default(), &xs);
        for (i, &(x, n)) in recv.iter().enumerate() {
            chk.intervals("inside sees all", &vis[i], &[[0.0, 1.0]], 0.0);
            let want = irradiance(&l, x, n, &[[0.0, 1.0]]);
            chk.rel(
                "inside irradiance",
                e_of(&l, x, n, &vis[i]),
                want,
                want,
                1e-12,
            );
        }
        vs_sampled(chk, &format!("{em:?} inside"), &l, &tris, &recv, &vis);
    }
}

/// Bad scene and OBJ files: each refused with a message that names the file (and the
/// line where there is one) and says what was expected; none panics.
pub(super) fn bad_input_files(chk: &mut Checker) {
    let dir = std::env::temp_dir().join(format!("penumbra-stability-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let good_head = "[camera]\neye = [0, -5, 1]\nlook_at = [0, 0, 0]\nwidth = 8\nheight = 8\n\
                     [[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\n";
    let objs: [(&str, &str); 3] = [
        ("truncated.obj", "v 0 0 0\nv 1 0 0\nv 0 1"),
        ("missing-vertex.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n"),
        ("nan.obj", "v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
    ];
    for (name, text) in objs {
        let _ = std::fs::write(dir.join(name), text);
    }
    let cases: Vec<(&str, String, bool)> = vec![
        ("empty", String::new(), false),
        (
            "truncated",
            format!("{good_head}[[mesh]]\ngenerator = \"pla"),
            true,
        ),
        (
            "unknown key",
            format!("{good_head}[[mesh]]\ngenerator = \"plane\"\ncolour = 1\n"),
            true,
        ),
        (
            "wrong type",
            format!("{good_head}[[mesh]]\ngenerator = 7\n"),
            true,
        ),
        (
            "negative size",
            format!("{good_head}[[mesh]]\ngenerator = \"plane\"\nparams = {{ size = [-1, 2] }}\n"),
            false,
        ),
        (
            "absurd resolution",
            good_head.replace("width = 8\nheight = 8", "width = 40000\nheight = 40000")
                + "[[mesh]]\ngenerator = \"plane\"\n",
            true,
        ),
        (
            "truncated obj",
            format!("{good_head}[[mesh]]\nobj = \"truncated.obj\"\n"),
            false,
        ),
        (
            "obj missing vertex",
            format!("{good_head}[[mesh]]\nobj = \"missing-vertex.obj\"\n"),
            false,
        ),
        (
            "obj nan",
            format!("{good_head}[[mesh]]\nobj = \"nan.obj\"\n"),
            false,
        ),
        (
            "missing obj",
            format!("{good_head}[[mesh]]\nobj = \"nowhere.obj\"\n"),
            false,
        ),
    ];
    for (what, text, has_line) in cases {
        let path = dir.join(format!("{}.toml", what.replace(' ', "-")));
        let _ = std::fs::write(&path, &text);
        let r =
            std::panic::catch_unwind(|| scene::load(&path).map(|_| ()).map_err(|e| e.to_string()));
        match r {
            Err(_) => chk.ok(&format!("{what}: panicked"), false),
            Ok(Ok(())) => chk.ok(&format!("{what}: accepted"), false),
            Ok(Err(msg)) => {
                let p = path.display().to_string();
                let line_ok = !has_line || msg[p.len()..].starts_with(':');
                let says = msg.contains("expected") || msg.contains("must");
                chk.ok(
                    &format!("{what}: `{msg}` names the file, the line and what was expected"),
                    msg.starts_with(&p) && says && line_ok,
                );
            }
        }
    }
    for (what, path) in [
        ("missing file", dir.join("absent.toml")),
        ("directory", dir.clone()),
    ] {
        match scene::load(&path) {
            Ok(_) => chk.ok(&format!("{what}: accepted"), false),
            Err(e) => {
                let msg = e.to_string();
                chk.ok(
                    &format!("{what}: `{msg}`"),
                    msg.starts_with(&path.display().to_string()) && msg.contains("expected"),
                );
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
