//! Every generator against its documented triangle counts, closedness and orientation,
//! and the parameter errors.

use std::f64::consts::{PI, TAU};

use glam::DVec3;

use super::*;

fn table(s: &str) -> toml::Table {
    s.parse().expect("valid toml")
}

fn gen(kind: &str, params: &str) -> Mesh {
    generate(kind, &table(params)).unwrap_or_else(|e| panic!("{e}"))
}

fn err(kind: &str, params: &str) -> String {
    match generate(kind, &table(params)) {
        Ok(m) => panic!(
            "{kind} {params}: expected an error, got {} triangles",
            m.triangle_count()
        ),
        Err(e) => e.to_string(),
    }
}

/// The invariants every generated mesh must have.
fn check(m: &Mesh) {
    assert!(m.triangle_count() > 0, "{}", m.name);
    assert!(
        m.positions.iter().flatten().all(|x| x.is_finite()),
        "{}: non-finite coordinate",
        m.name
    );
    for i in 0..m.triangle_count() {
        for &k in &m.indices[i] {
            assert!((k as usize) < m.positions.len());
        }
        let [a, b, c] = m
            .triangle(i)
            .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64));
        assert!(
            (b - a).cross(c - a).length() > 0.0,
            "{}: triangle {i} degenerate",
            m.name
        );
    }
    if let Some(n) = &m.normals {
        assert_eq!(n.len(), m.positions.len(), "{}", m.name);
        for v in n {
            let l = (v[0] as f64).hypot(v[1] as f64).hypot(v[2] as f64);
            assert!((l - 1.0).abs() < 1e-5, "{}: normal length {l}", m.name);
        }
    }
    assert_eq!(m.closed, m.is_closed_manifold(), "{}: closed flag", m.name);
    if m.closed {
        assert!(
            m.signed_volume() > 0.0,
            "{}: volume {}",
            m.name,
            m.signed_volume()
        );
    }
    assert_eq!(m.albedo, [0.8, 0.8, 0.8]);
}

#[test]
fn defaults_have_documented_counts_and_invariants() {
    let expect = [
        ("plane", 2, false, false),
        ("box", 12, true, false),
        ("sphere", 960, true, true),
        ("cylinder", 256, true, true),
        ("grid", 216, true, false),
        ("blocks", 1200, true, false),
        ("teapot", 5424, true, true),
        ("airplane", 404, true, false),
    ];
    assert_eq!(KINDS.len(), expect.len());
    for (kind, tris, closed, smooth) in expect {
        let m = gen(kind, "");
        assert_eq!(m.name, kind);
        check(&m);
        assert_eq!(m.triangle_count(), tris, "{kind}");
        assert_eq!(m.closed, closed, "{kind}");
        assert_eq!(m.normals.is_some(), smooth, "{kind}");
    }
}

#[test]
fn non_default_parameters_keep_invariants() {
    for (kind, params, tris) in [
        (
            "plane",
            "subdivisions = 5\nsize = [2, 3]\ncenter = [1, -1]",
            50,
        ),
        ("sphere", "segments = 3\nrings = 2", 6),
        (
            "sphere",
            "segments = 7\nrings = 3\ncenter = [1, 2, 3]\nradius = 0.1",
            28,
        ),
        ("cylinder", "segments = 3", 24),
        ("cylinder", "caps = false", 64),
        ("grid", "cells = 1", 48),
        ("blocks", "n = 1", 12),
        (
            "blocks",
            "n = 7\ngap = 0.02\nmin_height = 1\nmax_height = 1",
            588,
        ),
        ("teapot", "detail = 0.01", 84),
        ("teapot", "spout = false\nhandle = false\nscale = 3", 3456),
        ("teapot", "detail = 2.5", 0),
        ("airplane", "length = 20", 404),
    ] {
        let m = gen(kind, params);
        check(&m);
        if tris > 0 {
            assert_eq!(m.triangle_count(), tris, "{kind} {params}");
        }
    }
}

#[test]
fn plane_faces_up_and_spans_its_size() {
    let m = gen("plane", "size = [4, 2]\ncenter = [1, 0]\nsubdivisions = 3");
    for i in 0..m.triangle_count() {
        let [a, b, c] = m
            .triangle(i)
            .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64));
        assert!((b - a).cross(c - a).z > 0.0);
    }
    let area: f64 = (0..m.triangle_count())
        .map(|i| {
            let [a, b, c] = m
                .triangle(i)
                .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64));
            (b - a).cross(c - a).length() / 2.0
        })
        .sum();
    assert!((area - 8.0).abs() < 1e-5);
    let xs: Vec<f32> = m.positions.iter().map(|p| p[0]).collect();
    assert_eq!(xs.iter().cloned().fold(f32::MAX, f32::min), -1.0);
    assert_eq!(xs.iter().cloned().fold(f32::MIN, f32::max), 3.0);
}

#[test]
fn box_volume_is_exact() {
    let m = gen("box", "min = [0, 0, 0]\nmax = [1, 2, 3]");
    check(&m);
    assert_eq!(m.signed_volume(), 6.0);
    let m = gen("box", "min = [-1.5, 2, -4]\nmax = [0.5, 2.5, 4]");
    assert_eq!(m.signed_volume(), 8.0);
}

#[test]
fn sphere_volume_converges() {
    // The UV sphere is the convex hull of points on the sphere (its quads are planar
    // isosceles trapezoids), so its volume is below 4/3 pi r^3, and every face's plane
    // lies at a distance >= r cos(rho) from the center, rho being the angular
    // circumradius of a face, at most half the diagonal: rho^2 <= ((2 pi / segments)^2
    // + (pi / rings)^2) / 4. Hence 0 < 1 - V / V0 <= 1 - cos^3(rho) <= 1.5 rho^2.
    let r = 2.0;
    let v0 = 4.0 / 3.0 * PI * r * r * r;
    let mut last = f64::INFINITY;
    for (q, rings) in [(8, 4), (32, 16), (128, 64), (256, 128)] {
        let m = gen(
            "sphere",
            &format!("radius = {r}\nsegments = {q}\nrings = {rings}"),
        );
        let deficit = 1.0 - m.signed_volume() / v0;
        let rho2 = ((TAU / q as f64).powi(2) + (PI / rings as f64).powi(2)) / 4.0;
        // 1e-6: f32 rounding of the vertices.
        assert!(deficit > -1e-6, "{q}x{rings}: {deficit}");
        assert!(
            deficit <= 1.5 * rho2 + 1e-6,
            "{q}x{rings}: {deficit} vs {rho2}"
        );
        assert!(deficit < last);
        last = deficit;
    }
    assert!(last < 1e-3);
}

#[test]
fn sphere_normals_are_radial() {
    let m = gen("sphere", "center = [1, 2, 3]\nradius = 0.5");
    let n = m.normals.as_ref().unwrap();
    for (p, n) in m.positions.iter().zip(n) {
        for k in 0..3 {
            let radial = (p[k] - [1.0, 2.0, 3.0][k]) / 0.5;
            assert!((radial - n[k]).abs() < 1e-5);
        }
    }
}

#[test]
fn cylinder_volume_is_the_prism_volume() {
    let (r, h, q) = (0.7, 2.0, 40);
    let m = gen(
        "cylinder",
        &format!("radius = {r}\nheight = {h}\nsegments = {q}"),
    );
    check(&m);
    let v = q as f64 / 2.0 * r * r * (TAU / q as f64).sin() * h;
    assert!((m.signed_volume() / v - 1.0).abs() < 1e-5);
    let zs = m.positions.iter().map(|p| p[2]);
    assert_eq!(zs.clone().fold(f32::MAX, f32::min), 0.0);
    assert_eq!(zs.fold(f32::MIN, f32::max), 2.0);
}

#[test]
fn blocks_are_deterministic_and_seeded() {
    let a = gen("blocks", "seed = 5");
    let b = gen("blocks", "seed = 5");
    let c = gen("blocks", "seed = 6");
    assert_eq!(a.positions, b.positions);
    assert_eq!(a.indices, b.indices);
    assert_ne!(a.positions, c.positions);
    // Heights inside the range.
    let m = gen("blocks", "min_height = 0.2\nmax_height = 0.3\nseed = -3");
    let zmax = m.positions.iter().map(|p| p[2]).fold(0.0, f32::max);
    let zmin = m.positions.iter().map(|p| p[2]).fold(1.0, f32::min);
    assert!(zmax < 0.3 + 1e-6 && zmax > 0.2);
    assert_eq!(zmin, 0.0);
}

#[test]
fn blocks_scale_to_a_million_triangles() {
    let t = std::time::Instant::now();
    let m = gen("blocks", "n = 300");
    assert_eq!(m.triangle_count(), 1_080_000);
    assert_eq!(m.positions.len(), 720_000);
    assert!(t.elapsed().as_secs_f64() < 1.0, "{:?}", t.elapsed());
}

#[test]
fn teapot_is_about_one_unit_high_and_detailed() {
    let m = gen("teapot", "");
    assert!(m.triangle_count() > 3000);
    let zs = m.positions.iter().map(|p| p[2]);
    let (lo, hi) = (
        zs.clone().fold(f32::MAX, f32::min),
        zs.fold(f32::MIN, f32::max),
    );
    assert!(lo.abs() < 1e-6 && (hi - 1.0).abs() < 1e-6, "{lo} {hi}");
    let big = gen("teapot", "detail = 14");
    assert!(big.triangle_count() > 1_000_000);
}

#[test]
fn grid_bars_span_the_size() {
    let m = gen(
        "grid",
        "size = 2\ncells = 4\nbar_width = 0.1\nthickness = 0.2\nz = 1",
    );
    check(&m);
    let xs = m.positions.iter().map(|p| p[0]);
    let hi = xs.fold(f32::MIN, f32::max);
    assert!((hi - (1.0 + 0.05 + 0.001)).abs() < 1e-6);
    assert_eq!(m.triangle_count(), 24 * 5);
}

#[test]
fn bad_parameters_name_the_key() {
    let cases = [
        ("sphere", "radiu = 1", "radiu"),
        ("sphere", "radius = -1", "radius"),
        ("sphere", "radius = \"big\"", "radius"),
        ("sphere", "segments = 2", "segments"),
        ("sphere", "segments = 1000000000000", "segments"),
        ("sphere", "segments = 100000\nrings = 100000", "segments"),
        ("sphere", "segments = 2.5", "segments"),
        ("sphere", "center = [1, 2]", "center"),
        ("grid", "cells = 0", "cells"),
        ("grid", "bar_width = 1", "bar_width"),
        ("blocks", "n = 2000", "20000000"),
        ("blocks", "n = -1", "`n`"),
        ("blocks", "gap = -0.1", "gap"),
        ("blocks", "min_height = 0.5\nmax_height = 0.1", "max_height"),
        ("blocks", "seed = 1.5", "seed"),
        ("box", "min = [0, 0, 0]\nmax = [1, 0, 1]", "max"),
        ("plane", "size = [1, 0]", "size"),
        ("plane", "subdivisions = 5000", "20000000"),
        ("cylinder", "height = nan", "height"),
        ("cylinder", "caps = 1", "caps"),
        ("teapot", "detail = 1000", "detail"),
        ("teapot", "detail = 0", "detail"),
        ("airplane", "length = inf", "length"),
        ("airplane", "wings = 2", "wings"),
    ];
    for (kind, params, key) in cases {
        let e = err(kind, params);
        assert!(e.contains(key), "{kind} {params}: {e}");
        assert!(e.contains(kind), "{e}");
    }
    let e = err("torus", "");
    for k in KINDS {
        assert!(e.contains(k), "{e}");
    }
}

#[test]
fn too_small_for_f32_is_an_error() {
    let e = err("sphere", "center = [1e6, 1e6, 1e6]\nradius = 1e-9");
    assert!(e.contains("f32"), "{e}");
    let e = err("box", "min = [0, 0, 0]\nmax = [1e39, 1, 1]");
    assert!(e.contains("f32"), "{e}");
}
