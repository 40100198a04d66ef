//! `penumbra stats`: the CSV it writes on a scaled-down sample scene, its errors, and the
//! shipped sample scenes.

mod common;

use penumbra::lab::stats::CSV_HEADER;

const PREFIX: &str = "method,resolution,build_s,select_s,clip_s,shadow_s,tested_per_px,selected_per_px,intersecting_per_px,bytes,ratio_to_rob";

fn penumbra(args: &[&str]) -> std::process::Output {
    common::cli::run(args)
}

#[test]
fn csv_on_a_small_sample_scene() {
    let scene = common::repo().join("scenes/sample-a.toml");
    let out = penumbra(&[
        "stats",
        scene.to_str().unwrap(),
        "--width",
        "40",
        "--height",
        "30",
        "--repeat",
        "1",
        "--csv",
        "--resolutions",
        "rob:90x10,720x50;lightbuffer:90,720;grid:10,25;combined:720+25;brute",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "stdout:\n{stdout}\nstderr:\n{stderr}");
    assert!(CSV_HEADER.starts_with(PREFIX));
    let mut lines = stdout.lines();
    assert_eq!(lines.next(), Some(CSV_HEADER));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let names: Vec<(&str, &str)> = rows.iter().map(|r| (r[0], r[1])).collect();
    assert_eq!(
        names,
        [
            ("rob", "90x10"),
            ("rob", "720x50"),
            ("lightbuffer", "90"),
            ("lightbuffer", "720"),
            ("grid", "10^3"),
            ("grid", "25^3"),
            ("combined", "720+25^3"),
            ("brute", "-"),
        ]
    );
    let ncol = CSV_HEADER.split(',').count();
    let mut reference = 0;
    for r in &rows {
        assert_eq!(r.len(), ncol, "{r:?}");
        let num: Vec<f64> = r[2..ncol - 1].iter().map(|v| v.parse().unwrap()).collect();
        assert!(num.iter().all(|v| v.is_finite() && *v >= 0.0), "{r:?}");
        let (shadow, build, tested, selected, inters, bytes, ratio) =
            (num[3], num[0], num[4], num[5], num[6], num[7], num[8]);
        assert!(shadow >= build, "{r:?}");
        // Selection never adds candidates; clipping only finds some of the selected.
        assert!(tested >= selected && selected >= inters, "{r:?}");
        if r[0] != "brute" {
            assert!(bytes > 0.0, "{r:?}");
        }
        if r[0] == "rob" {
            // The reference is the fastest buffer row, so every buffer row is >= 1.
            assert!(ratio >= 1.0 - 1e-4, "{r:?}");
            if (ratio - 1.0).abs() < 1e-4 {
                reference += 1;
            }
        }
        // Same irradiance as the buffer, by the tolerance of `stats::AGREE_TOL`.
        assert_eq!(r[ncol - 1], "true", "{r:?}");
        assert!(num[10] <= 1e-6, "{r:?}");
    }
    assert!(reference >= 1, "no rob row at ratio 1");
    // The scene's shadows come from real occluders: some candidates meet the light triangle.
    assert!(rows.iter().all(|r| r[8].parse::<f64>().unwrap() > 0.0));
    assert!(stderr.contains("thread(s) on"), "{stderr}");
}

#[test]
fn bad_resolutions_are_one_clear_error() {
    let scene = common::repo().join("scenes/sample-b.toml");
    for bad in [
        "grid:0",
        "rob:720",
        "teapot:3",
        "grid:600",
        "rob:65536x65536",
    ] {
        let out = penumbra(&["stats", scene.to_str().unwrap(), "--resolutions", bad]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{bad}: {stderr}");
        assert!(stderr.starts_with("error: "), "{bad}: {stderr}");
    }
}

#[test]
fn sample_scenes_load() {
    let a = common::shipped("sample-a.toml", 64, 48);
    let n = a.triangle_count();
    assert!((12_000..=20_000).contains(&n), "sample A has {n} triangles");
    let b = common::shipped("sample-b.toml", 64, 48);
    assert!(
        b.triangle_count() < 500,
        "sample B has {}",
        b.triangle_count()
    );
    assert_eq!((a.lights.len(), b.lights.len()), (1, 1));
}
