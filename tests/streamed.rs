//! Analytic shadows streamed light by light, with the buffer laid out a range of sectors at
//! a time, give exactly the result of all lights' whole buffers built at once.

mod common;

use penumbra::scene::ShadowMode;
use penumbra::shadows::analytic::{occluders_for, shade_streamed_within, AnalyticLights};
use penumbra::shadows::mounted::without_holders;
use penumbra::shadows::{Accel, AccelOptions, ShadowResult};

fn all_at_once(s: &common::Setup, accel: Accel, opts: &AccelOptions) -> ShadowResult {
    let occ: Vec<_> = s
        .scene
        .lights
        .iter()
        .map(|l| without_holders(occluders_for(&s.scene, l, &s.receivers), l))
        .collect();
    AnalyticLights::build_each(&s.scene.lights, &occ, accel, opts, Some(&s.receivers))
        .unwrap()
        .shade(&s.receivers, true)
}

/// Bit for bit on these scenes: each receiver's query reads the same entries, and the
/// coherence hints (which carry over between neighbouring receivers, so differ when
/// receivers are grouped by sector range) change only the order in which the same hidden
/// intervals are removed. The work counters are equal only when the receivers run in the
/// same order (`same_runs`).
fn assert_same(a: &ShadowResult, b: &ShadowResult, same_runs: bool, what: &str) {
    assert_eq!(a.irradiance, b.irradiance, "{what}: irradiance");
    assert_eq!(a.specular, b.specular, "{what}: specular");
    assert_eq!(
        a.visible_fraction, b.visible_fraction,
        "{what}: visible fraction"
    );
    assert_eq!(a.intervals, b.intervals, "{what}: intervals");
    let (ca, cb) = (&a.stats.counters, &b.stats.counters);
    assert_eq!(ca.receivers, cb.receivers, "{what}: receivers");
    if same_runs {
        assert_eq!(ca, cb, "{what}: counters");
    }
}

#[test]
fn streamed_equals_all_lights_at_once() {
    // Two lights (airplane-blocks) and one (teapot-grid); budgets from one sector a range
    // to the whole buffer.
    for name in ["airplane-blocks.toml", "teapot-grid.toml"] {
        let mut scene = common::shipped(name, 96, 72);
        scene.render.shadows = ShadowMode::Analytic;
        let s = common::Setup::new(scene, 1);
        let opts = AccelOptions::default();
        let whole = all_at_once(&s, Accel::Rob, &opts);
        assert!(
            whole.visible_fraction.iter().any(|&f| f > 0.0 && f < 1.0),
            "{name}: no penumbra, the test proves little"
        );
        for budget in [0, 4096, 1 << 20, usize::MAX] {
            let st = shade_streamed_within(
                &s.scene,
                &s.receivers,
                Accel::Rob,
                &opts,
                true,
                budget,
                &|_, _| {},
            )
            .unwrap();
            let groups: Vec<usize> = st.stats.builds.iter().flatten().map(|b| b.groups).collect();
            let one_range = groups.iter().all(|&g| g == 1);
            assert_same(&whole, &st, one_range, &format!("{name} budget {budget}"));
            if budget == 0 {
                assert!(
                    groups.iter().all(|&g| g > 1),
                    "{name}: budget 0 must split: {groups:?}"
                );
            }
        }
        // The other clippers stream light by light too.
        for accel in [Accel::LightBuffer, Accel::Brute] {
            let a = all_at_once(&s, accel, &opts);
            let b =
                shade_streamed_within(&s.scene, &s.receivers, accel, &opts, true, 0, &|_, _| {})
                    .unwrap();
            assert_same(&a, &b, true, &format!("{name} {accel:?}"));
        }
    }
}
