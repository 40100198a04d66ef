//! Analytic shadows streamed light by light, with the buffer laid out a range of sectors at
//! a time, give exactly the result of each light's whole clipper built on its own and
//! queried by a plain loop written here.

mod common;

use penumbra::light::LightGeometry;
use penumbra::scene::ShadowMode;
use penumbra::shadows::analytic::{build_clipper, evaluate, irradiance, occluders_for};
use penumbra::shadows::mounted::without_holders;
use penumbra::shadows::{PassOptions, Selection, SelectionOptions, ShadowResult};
use penumbra::visibility::QueryCounters;

/// The receivers of one coherent run of queries in `analytic::irradiance` (its fixed chunks).
const RUN: usize = 256;

/// Every light's whole clipper, built alone over that light's occluders, queried at every
/// receiver in runs of `RUN` in receiver order, integrated by `evaluate`.
fn all_at_once(s: &common::Setup, selection: Selection, opts: &SelectionOptions) -> ShadowResult {
    let nl = s.scene.lights.len();
    let nr = s.receivers.len();
    let points: Vec<_> = s.receivers.iter().map(|r| r.x).collect();
    let mut out = ShadowResult {
        lights: nl,
        irradiance: vec![0.0; nr * nl],
        specular: vec![0.0; nr * nl],
        visible_fraction: vec![0.0; nr * nl],
        intervals: Some(vec![Vec::new(); nr * nl]),
        ..Default::default()
    };
    let mut c = QueryCounters::default();
    for (li, l) in s.scene.lights.iter().enumerate() {
        let occ = without_holders(occluders_for(&s.scene, l, &s.receivers), l);
        let clipper = build_clipper(l, &occ, selection, opts, Some(&points)).unwrap();
        let geom = LightGeometry::of(l);
        let (mut vis, mut hint) = (Vec::new(), Vec::new());
        for (ri, r) in s.receivers.iter().enumerate() {
            if ri % RUN == 0 {
                hint.clear();
            }
            match &clipper {
                Some(v) => v.visible_coherent(r.x, &mut vis, &mut c, &mut hint),
                None => vis = vec![[0.0, 1.0]],
            }
            let k = ri * nl + li;
            (out.irradiance[k], out.specular[k]) = evaluate(l, &geom, r, &vis);
            out.visible_fraction[k] = vis.iter().map(|iv| iv[1] - iv[0]).sum();
            out.intervals.as_mut().unwrap()[k] = vis.clone();
        }
    }
    out.stats.counters = c;
    out
}

/// `analytic::irradiance` keeping the intervals, with at most `budget` bytes of cells at once.
fn streamed(
    s: &common::Setup,
    selection: Selection,
    opts: &SelectionOptions,
    budget: usize,
) -> ShadowResult {
    let pass = PassOptions {
        keep_intervals: true,
        cell_budget_bytes: budget,
        ..Default::default()
    };
    irradiance(&s.scene, &s.receivers, Some((selection, opts)), &pass).unwrap()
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
        let opts = SelectionOptions::default();
        let whole = all_at_once(&s, Selection::Rob, &opts);
        assert!(
            whole.visible_fraction.iter().any(|&f| f > 0.0 && f < 1.0),
            "{name}: no penumbra, the test proves little"
        );
        for budget in [0, 4096, 1 << 20, usize::MAX] {
            let st = streamed(&s, Selection::Rob, &opts, budget);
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
        for selection in [Selection::LightBuffer, Selection::Brute] {
            let a = all_at_once(&s, selection, &opts);
            let b = streamed(&s, selection, &opts, 0);
            assert_same(&a, &b, true, &format!("{name} {selection:?}"));
        }
    }
}

#[test]
fn an_analytic_pass_stops_when_asked_part_way() {
    // One light, two batches of receivers: the flag turns true at its second poll, the first
    // batch's (the first poll is the light's own, before its build), so a pass that polled
    // only between lights would report every pair done; this one stops before any.
    use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
    let mut scene = common::shipped("teapot-grid.toml", 96, 72);
    scene.render.shadows = ShadowMode::Analytic;
    let s = common::Setup::new(scene, 1);
    let method = penumbra::shadows::Method::of_scene(&s.scene);
    let run = |after: usize| {
        let polls = AtomicUsize::new(0);
        let done = AtomicU64::new(0);
        let progress = |d: u64, _| {
            done.fetch_max(d, Ordering::Relaxed);
        };
        let pass = PassOptions {
            progress: &progress,
            ..Default::default()
        };
        let cancelled = || polls.fetch_add(1, Ordering::Relaxed) >= after;
        let r = penumbra::render::shadow_pass_cancellable(
            &s.scene,
            &s.prepared,
            &s.receivers,
            &method,
            &pass,
            &cancelled,
        );
        (r, done.load(Ordering::Relaxed))
    };
    let total = s.receivers.len() as u64;
    assert!(total > 4096, "two batches at least");
    let (r, done) = run(1);
    assert!(matches!(r, Err(penumbra::render::RenderError::Cancelled)));
    assert!(done < total, "stopped after {done} of {total} pairs");
    let (r, done) = run(usize::MAX);
    assert!(r.is_ok());
    assert_eq!(done, total);
}

/// Each buffer's build names its phases in order, from the gathering of its occluders to
/// the cells' layout (the scene's adjacency once, with the first light of the events
/// method), each timed once: their sum is at most the build's time.
#[test]
fn a_buffer_build_reports_its_phases_within_its_time() {
    let mut scene = common::shipped("airplane-blocks.toml", 48, 36);
    scene.render.shadows = ShadowMode::Analytic;
    let s = common::Setup::new(scene, 1);
    let opts = SelectionOptions::default();
    let names = |b: &penumbra::visibility::BuildStats| -> Vec<&str> {
        b.phases.iter().map(|p| p.0).collect()
    };
    let rob = [
        "gather",
        "cull and frame",
        "receiver reach",
        "scan",
        "cells",
    ];
    let events = ["gather", "cull", "edges", "receiver boxes", "scan", "cells"];
    // The first light of the events method builds the scene's adjacency after gathering.
    let first_events: Vec<&str> = [events[0], "adjacency"]
        .into_iter()
        .chain(events[1..].iter().copied())
        .collect();
    for (selection, first, rest) in [
        (Selection::Rob, rob.to_vec(), rob.to_vec()),
        (Selection::Events, first_events, events.to_vec()),
    ] {
        let r = streamed(&s, selection, &opts, usize::MAX);
        let builds: Vec<_> = r.stats.builds.iter().flatten().collect();
        assert_eq!(builds.len(), 2, "{selection:?}: a buffer a light");
        assert_eq!(names(builds[0]), first, "{selection:?}");
        assert_eq!(names(builds[1]), rest, "{selection:?}");
        for b in builds {
            assert!(b.phases.iter().all(|p| p.1 >= 0.0 && p.1.is_finite()));
            let sum: f64 = b.phases.iter().map(|p| p.1).sum();
            // Each phase is an interval of the build's own, so only the rounding of the
            // seconds' sums can put them above it.
            assert!(
                sum <= b.build_s * (1.0 + 1e-9) + 1e-9,
                "{selection:?}: {b:?}"
            );
        }
    }
}
