//! Criterion benchmarks of the ray-oriented buffer: its build, the cylindrical
//! scan-conversion of the paper's section 3.3.4 (`Rob::build`, and `SpanPlan::new` alone, the
//! spans without the cells), and its query, the shadowing algorithm of section 3.3.5
//! (`visible_coherent` and `visible` over rows of neighbouring receivers).
//!
//! Scene: the shipped `scenes/teapot-grid.toml` (a teapot on a base plane under a grid of
//! bars, one linear light), with 96 x 96 receivers just above the base plane, taken row by
//! row as a renderer takes pixels, each row one run of `visible_coherent`.
//!
//! `cargo bench --bench rob` (`-- --quick` for a short run); each benchmark is held to a
//! short warm-up and measurement, so the whole run takes well under a minute.

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::DVec3;
use penumbra::light::LinearLight;
use penumbra::rob::{Rob, RobOptions, SpanPlan};
use penumbra::scene;
use penumbra::visibility::{Occluders, QueryCounters};

/// Receivers per row, and rows.
const ROW: usize = 96;

/// The buffer resolutions benchmarked: the shipped scenes' and the paper's finest.
const RESOLUTIONS: [(u32, u32); 2] = [(360, 25), (720, 50)];

/// The shipped scene's light, its occluders, and the receivers in rows of `ROW`.
fn setup() -> (LinearLight, Occluders, Vec<DVec3>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/teapot-grid.toml");
    let sc = scene::load(&path).expect("the shipped scene loads");
    let occ = Occluders::from_scene(&sc);
    let light = sc.lights[0].clone();
    // The base plane is the 6 x 6 square at z = 0; the receivers 1e-3 above it, as a
    // receiver offset would put them.
    let at = |k: usize| -3.0 + 6.0 * (k as f64 + 0.5) / ROW as f64;
    let receivers = (0..ROW * ROW)
        .map(|k| DVec3::new(at(k % ROW), at(k / ROW), 1e-3))
        .collect();
    (light, occ, receivers)
}

fn options(sectors: u32, bands: u32) -> RobOptions {
    RobOptions {
        sectors,
        bands,
        ..RobOptions::default()
    }
}

fn build(c: &mut Criterion) {
    let (light, occ, _) = setup();
    let mut g = c.benchmark_group("build");
    g.throughput(Throughput::Elements(occ.len() as u64));
    for (n, m) in RESOLUTIONS {
        let opts = options(n, m);
        let res = format!("{n}x{m}");
        g.bench_with_input(BenchmarkId::new("Rob::build", &res), &opts, |b, o| {
            b.iter(|| Rob::build(&light, &occ, o))
        });
        g.bench_with_input(BenchmarkId::new("SpanPlan::new", &res), &opts, |b, o| {
            b.iter(|| SpanPlan::new(&light, &occ, o, None))
        });
    }
    g.finish();
}

fn query(c: &mut Criterion) {
    let (light, occ, receivers) = setup();
    let mut g = c.benchmark_group("query");
    g.throughput(Throughput::Elements(receivers.len() as u64));
    for (n, m) in RESOLUTIONS {
        let rob = Rob::build(&light, &occ, &options(n, m));
        let res = format!("{n}x{m}");
        let mut out = Vec::new();
        let mut hint = Vec::new();
        g.bench_function(BenchmarkId::new("visible_coherent", &res), |b| {
            b.iter(|| {
                let mut counters = QueryCounters::default();
                for row in receivers.chunks(ROW) {
                    hint.clear();
                    for &x in row {
                        rob.visible_coherent(x, &mut out, &mut counters, &mut hint);
                        black_box(&out);
                    }
                }
                counters
            })
        });
        g.bench_function(BenchmarkId::new("visible", &res), |b| {
            b.iter(|| {
                let mut counters = QueryCounters::default();
                for &x in &receivers {
                    rob.visible(x, &mut out, &mut counters);
                    black_box(&out);
                }
                counters
            })
        });
    }
    g.finish();
}

/// Short runs: ten samples after half a second of warm-up, two seconds of measurement.
fn config() -> Criterion {
    Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! {
    name = benches;
    config = config();
    targets = build, query
}
criterion_main!(benches);
