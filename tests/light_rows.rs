//! Rows of collinear lights answered by one clipper (`shadows::groups`) give what one
//! clipper a light gives: the same visible intervals to 1e-9 of each light's length (the
//! clippers' own agreement with brute force), so the same irradiance to 1e-9 of it; and
//! where a face holds one light of a row but not the row, the row is answered light by
//! light.

mod common;

use glam::DVec3;
use penumbra::light::LinearLight;
use penumbra::scene::{SceneBuilder, ShadowMode};
use penumbra::shadows::analytic::irradiance;
use penumbra::shadows::{PassOptions, Selection, SelectionOptions, ShadowResult};

/// The analytic pass keeping the intervals, with rows shared or not, at most `budget` bytes
/// of cells at once (0: one sector a range, so that the receivers are queried in subsets).
fn pass(s: &common::Setup, selection: Selection, rows: bool, budget: usize) -> ShadowResult {
    let opts = SelectionOptions {
        light_rows: rows,
        ..SelectionOptions::for_camera(&s.scene, true, 16)
    };
    let pass = PassOptions {
        keep_intervals: true,
        cell_budget_bytes: budget,
        ..Default::default()
    };
    irradiance(&s.scene, &s.receivers, Some((selection, &opts)), &pass).unwrap()
}

/// Intervals within 1e-9 (in each light's own parameter; slivers below that ignored) and
/// irradiance within 1e-9 of the unoccluded scale of the light at that receiver.
fn assert_close(a: &ShadowResult, b: &ShadowResult, what: &str) {
    let (ia, ib) = (a.intervals.as_ref().unwrap(), b.intervals.as_ref().unwrap());
    let mut worst: f64 = 0.0;
    for (k, (x, y)) in ia.iter().zip(ib).enumerate() {
        let gap = common::intervals::endpoint_gap(x, y, 1e-9);
        assert!(gap <= 1e-9, "{what}: pair {k}: {x:?} vs {y:?}");
        let scale = a.irradiance[k].abs().max(b.irradiance[k].abs()).max(1e-300);
        worst = worst.max((a.irradiance[k] - b.irradiance[k]).abs() / scale);
    }
    assert!(
        worst <= 1e-9,
        "{what}: irradiance differs by {worst:e} relative"
    );
}

fn light_on(a: DVec3, b: DVec3, template: &LinearLight) -> LinearLight {
    LinearLight {
        a,
        b,
        ..template.clone()
    }
}

#[test]
fn a_row_shares_one_clipper_and_gives_each_light_its_own_shadow() {
    // teapot-grid's light, cut into a row along its diagonal line (not exactly collinear in
    // f64): one light reversed, two overlapping, short gaps; and one light off the line.
    let mut scene = common::shipped("teapot-grid.toml", 80, 60);
    scene.render.shadows = ShadowMode::Analytic;
    let l = scene.lights[0].clone();
    let at = |t: f64| l.a + t * (l.b - l.a);
    scene.lights = vec![
        light_on(at(-0.3), at(-1.0), &l),
        light_on(at(-0.2), at(0.4), &l),
        light_on(at(0.3), at(0.9), &l),
        light_on(at(1.0), at(1.6), &l),
        light_on(
            at(0.0) + DVec3::new(0.3, -0.3, 0.0),
            at(1.0) + DVec3::new(0.3, -0.3, 0.0),
            &l,
        ),
    ];
    let s = common::Setup::new(scene, 1);
    for (selection, budget) in [
        (Selection::Rob, usize::MAX),
        (Selection::Rob, 0),
        (Selection::Brute, usize::MAX),
    ] {
        let shared = pass(&s, selection, true, budget);
        let alone = pass(&s, selection, false, budget);
        let what = format!("{selection:?} budget {budget}");
        let sharing: Vec<Option<usize>> = shared
            .stats
            .builds
            .iter()
            .map(|b| b.as_ref().and_then(|b| b.shared_with))
            .collect();
        assert_eq!(
            sharing,
            vec![None, Some(0), Some(0), Some(0), None],
            "{what}: the four lights on the line are one row"
        );
        assert!(alone
            .stats
            .builds
            .iter()
            .flatten()
            .all(|b| b.shared_with.is_none()));
        let f = &alone.visible_fraction;
        assert!(
            f.iter().any(|&f| f > 0.05 && f < 0.95),
            "{what}: no penumbra, the test proves little"
        );
        assert_close(&shared, &alone, &what);
    }
}

#[test]
fn a_face_holding_one_light_of_a_row_but_not_the_row_splits_it() {
    // A row along x at y = 0, z = 1, and a sheet z = 1 + 2.5e-6 x over x in [-1, 4]: within
    // the hold tolerance (`mounted::HOLD_TOLERANCE` of the largest coordinate, 3.8e-6 here)
    // of light 1's ends (0 and 2.5e-6), not of the far ends of the others (5.5e-6 and
    // 8.5e-6). Light 1 therefore ignores the sheet and the others do not; a ceiling seen
    // from below the ceiling and above the sheet receives light 1 only.
    let d = 2.5e-6;
    let z = |x: f64| 1.0 + d * x;
    let scene = SceneBuilder::new([1.7, -2.5, 1.6], [1.7, 0.0, 2.0], 40, 30)
        .light([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], 1.0)
        .light_radius(0.0)
        .light([1.2, 0.0, 1.0], [2.2, 0.0, 1.0], 1.0)
        .light_radius(0.0)
        .light([2.4, 0.0, 1.0], [3.4, 0.0, 1.0], 1.0)
        .light_radius(0.0)
        .triangles(&[
            [
                [-1.0, -3.0, z(-1.0)],
                [4.0, -3.0, z(4.0)],
                [-1.0, 3.0, z(-1.0)],
            ],
            [
                [4.0, -3.0, z(4.0)],
                [4.0, 3.0, z(4.0)],
                [-1.0, 3.0, z(-1.0)],
            ],
        ])
        .triangles(&[
            [[-4.0, -4.0, 2.0], [8.0, -4.0, 2.0], [-4.0, 4.0, 2.0]],
            [[8.0, -4.0, 2.0], [8.0, 4.0, 2.0], [-4.0, 4.0, 2.0]],
        ])
        .shadows(ShadowMode::Analytic)
        .build()
        .unwrap();
    let s = common::Setup::new(scene, 1);
    let shared = pass(&s, Selection::Rob, true, usize::MAX);
    let alone = pass(&s, Selection::Rob, false, usize::MAX);
    assert!(
        shared
            .stats
            .builds
            .iter()
            .flatten()
            .all(|b| b.shared_with.is_none()),
        "the row must be split: {:?}",
        shared.stats.builds
    );
    assert_close(&shared, &alone, "split row");
    // On the ceiling (receivers above the sheet), light 1 is seen and the others are not.
    let nl = 3;
    let ceiling: Vec<usize> = (0..s.receivers.len())
        .filter(|&i| s.receivers[i].x.z > 1.5)
        .collect();
    assert!(!ceiling.is_empty(), "the camera must see the ceiling");
    for &i in &ceiling {
        let f = &shared.visible_fraction[i * nl..(i + 1) * nl];
        assert!(
            f[0] > 0.99 && f[1] == 0.0 && f[2] == 0.0,
            "receiver {i}: {f:?}"
        );
    }
}
