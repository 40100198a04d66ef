//! Oracle tests of the conventional candidate-selection methods (the paper's section 3.2): the
//! light buffer, the 3D grid and their combination give the brute-force clipper's visible
//! intervals at every resolution, and their selections actually select.

use glam::DVec3;
use penumbra::conventional::{Combined, Grid, LightBuffer, ResolutionError};
use penumbra::light::{Emission, LinearLight};
use penumbra::rng::Rng;
use penumbra::visibility::{Brute, Occluders, QueryCounters, VisibleSet};
use proptest::prelude::*;

mod common;

use common::intervals::{endpoint_gap, sym_diff};

fn rand_point(rng: &mut Rng, s: f64) -> DVec3 {
    DVec3::new(rng.range(-s, s), rng.range(-s, s), rng.range(-s, s))
}

fn tris(rng: &mut Rng, n: usize, size: f64) -> Vec<[DVec3; 3]> {
    (0..n)
        .map(|_| {
            let c = rand_point(rng, 2.0);
            let t = [
                c + rand_point(rng, size),
                c + rand_point(rng, size),
                c + rand_point(rng, size),
            ];
            // Exactly as Embree would hold them.
            t.map(|p| p.as_vec3().as_dvec3())
        })
        .collect()
}

/// A random scene: `n` triangles of size ~`size` in a cube of half-side 2, a random light.
fn scene(seed: u64, n: usize, size: f64) -> (LinearLight, Occluders) {
    let mut rng = Rng::new(seed);
    let t = tris(&mut rng, n, size);
    let a = rand_point(&mut rng, 1.5);
    let b = a + rand_point(&mut rng, 1.0);
    let light = LinearLight::new(a, b, [1.0; 3], 1.0, Emission::Isotropic).unwrap();
    (light, Occluders::from_triangles(t))
}

/// Resolutions of one comparison: light buffers, grids, combined pairs.
struct Res<'a> {
    lb: &'a [u32],
    grid: &'a [u32],
    comb: &'a [(u32, u32)],
}

fn methods(light: &LinearLight, occ: &Occluders, r: &Res) -> Vec<(String, Box<dyn VisibleSet>)> {
    let mut m: Vec<(String, Box<dyn VisibleSet>)> = Vec::new();
    for &n in r.lb {
        let s = LightBuffer::build(light, occ, n).unwrap();
        m.push((format!("lightbuffer {n}"), Box::new(s)));
    }
    for &g in r.grid {
        let s = Grid::build(light, occ, g).unwrap();
        m.push((format!("grid {g}"), Box::new(s)));
    }
    for &(n, g) in r.comb {
        let s = Combined::build(light, occ, n, g).unwrap();
        m.push((format!("combined {n}x{g}"), Box::new(s)));
    }
    m
}

/// Compares every method with `Brute` at each receiver; returns how many receivers see
/// the light partly (penumbra).
fn compare(light: &LinearLight, occ: &Occluders, recv: &[DVec3], r: &Res, tag: &str) -> usize {
    let brute = Brute::new(light, occ);
    let ms = methods(light, occ, r);
    let (mut vb, mut vm) = (Vec::new(), Vec::new());
    let mut c = QueryCounters::default();
    let mut partial = 0;
    for &x in recv {
        brute.visible(x, &mut vb, &mut c);
        let m: f64 = vb.iter().map(|iv| iv[1] - iv[0]).sum();
        if m > 0.0 && m < 1.0 {
            partial += 1;
        }
        for (name, s) in &ms {
            s.visible(x, &mut vm, &mut c);
            let d = sym_diff(&vb, &vm);
            let g = endpoint_gap(&vb, &vm, 1e-9);
            // 1e-9 in the light parameter: the bound of the issue. Both sides clip the
            // same triangles with the same f64 code; they differ only in the order of
            // subtraction, which moves a shared edge's projection by a few ulps (the
            // sliver rule of visibility/intervals.rs) amplified by the projection.
            assert!(
                d <= 1e-9 && g <= 1e-9,
                "{tag} {name} x {x}: brute {vb:?} {name} {vm:?} (sym diff {d:e}, gap {g:e})"
            );
        }
    }
    partial
}

/// Receivers: mostly in and around the occluders' box (half-side ~2.6), one in ten far
/// outside it and the grid's, one in ten on an occluder (the rendering case: the
/// receiver's own triangle is a candidate whose section passes through P).
fn receivers(seed: u64, n: usize, occ: &Occluders) -> Vec<DVec3> {
    let mut rng = Rng::new(seed ^ 0xABCD);
    (0..n)
        .map(|i| match i % 10 {
            0 => rand_point(&mut rng, 12.0),
            1 if !occ.is_empty() => {
                let t = occ.tris[rng.below(occ.len() as u64) as usize];
                let (u, v) = (rng.next_f64(), rng.next_f64());
                let (u, v) = if u + v > 1.0 {
                    (1.0 - u, 1.0 - v)
                } else {
                    (u, v)
                };
                t[0] + u * (t[1] - t[0]) + v * (t[2] - t[0])
            }
            _ => rand_point(&mut rng, 3.0),
        })
        .collect()
}

const ALL: Res = Res {
    lb: &[1, 7, 90, 720],
    grid: &[1, 3, 10, 50],
    comb: &[(1, 1), (7, 3), (90, 10), (720, 50)],
};

#[test]
fn conventional_equal_brute_force_across_resolutions() {
    for seed in 0..6 {
        let (light, occ) = scene(seed, 60, 0.6);
        let recv = receivers(seed, 2000, &occ);
        let partial = compare(&light, &occ, &recv, &ALL, &format!("seed {seed}"));
        assert!(partial * 10 >= recv.len(), "only {partial} in penumbra");
    }
}

#[test]
fn conventional_equal_brute_force_small_triangles() {
    let (light, occ) = scene(99, 1500, 0.15);
    let recv = receivers(99, 3000, &occ);
    let r = Res {
        lb: &[90, 720],
        grid: &[10, 50],
        comb: &[(90, 10), (720, 50)],
    };
    let partial = compare(&light, &occ, &recv, &r, "small");
    assert!(partial * 10 >= recv.len(), "only {partial} in penumbra");
}

/// A light along world z: its frame is the world translated and scaled exactly, so world
/// points with x = y = 0 are exactly on the frame axis and take the axis branch; the
/// floor and a few triangles are pierced by the axis, listed in every sector.
#[test]
fn conventional_equal_brute_force_on_the_axis() {
    let mut rng = Rng::new(7);
    let mut t = tris(&mut rng, 80, 0.5);
    let f = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
    t.push([f(-3.0, -3.0, -2.5), f(3.0, -3.0, -2.5), f(0.0, 4.0, -2.5)]);
    t.push([f(-0.5, -0.5, 2.5), f(0.5, -0.5, 2.7), f(0.0, 0.5, 2.6)]);
    let occ = Occluders::from_triangles(t);
    let light = LinearLight::new(
        f(0.0, 0.0, -1.0),
        f(0.0, 0.0, 1.0),
        [1.0; 3],
        1.0,
        Emission::Isotropic,
    )
    .unwrap();
    let mut recv: Vec<DVec3> = (0..400)
        .map(|_| f(0.0, 0.0, rng.range(-4.0, 4.0)))
        .collect();
    recv.extend((0..400).map(|_| {
        // Near the axis but off it: the light plane branch with a tiny r_P.
        let e = 10f64.powf(rng.range(-9.0, -2.0));
        f(rng.range(-e, e), rng.range(-e, e), rng.range(-4.0, 4.0))
    }));
    recv.extend((0..800).map(|_| rand_point(&mut rng, 3.0)));
    compare(&light, &occ, &recv, &ALL, "axis");
    // The axis branch really ran, and found the floor below.
    let lb = LightBuffer::build(&light, &occ, 90).unwrap();
    let mut v = Vec::new();
    lb.visible(f(0.0, 0.0, -3.0), &mut v, &mut QueryCounters::default());
    assert!(v.is_empty(), "{v:?}");
    assert_eq!(lb.select_only(f(0.0, 0.0, -3.0)), 0);
}

/// Candidates per receiver at fine resolution on many small triangles: each method keeps
/// a small fraction of the scene, and the combination never more than either list.
#[test]
fn selection_selects() {
    let (light, occ) = scene(42, 2000, 0.1);
    let recv = receivers(42, 2000, &occ);
    let lb = LightBuffer::build(&light, &occ, 720).unwrap();
    let grid = Grid::build(&light, &occ, 50).unwrap();
    let comb = Combined::build(&light, &occ, 720, 50).unwrap();
    let brute = Brute::new(&light, &occ);
    let n = brute.triangle_count() as f64;
    let mut sums = [0usize; 3];
    let mut counters = [QueryCounters::default(); 4];
    let mut v = Vec::new();
    for &x in &recv {
        let k = [lb.select_only(x), grid.select_only(x), comb.select_only(x)];
        assert!(k[2] <= k[0].min(k[1]), "x {x}: {k:?}");
        // The timing passes call selection through the trait: it must do the same work.
        let sets: [&dyn VisibleSet; 4] = [&lb, &grid, &comb, &brute];
        let through: Vec<usize> = sets.iter().map(|s| s.select_only(x)).collect();
        assert_eq!(through, [k[0], k[1], k[2], brute.triangle_count()], "x {x}");
        for i in 0..3 {
            sums[i] += k[i];
        }
        // The counters agree with select_only.
        let before = counters[0].tested;
        lb.visible(x, &mut v, &mut counters[0]);
        assert_eq!((counters[0].tested - before) as usize, k[0]);
        grid.visible(x, &mut v, &mut counters[1]);
        comb.visible(x, &mut v, &mut counters[2]);
        brute.visible(x, &mut v, &mut counters[3]);
    }
    let avg = sums.map(|s| s as f64 / recv.len() as f64);
    let passed = counters[3].passed as f64 / recv.len() as f64;
    eprintln!(
        "{} triangles: candidates per receiver lightbuffer(720) {:.1}, grid(50) {:.1}, \
         combined(720x50) {:.1}; brute passed {passed:.2}, combined passed {:.2}",
        n,
        avg[0],
        avg[1],
        avg[2],
        counters[2].passed as f64 / recv.len() as f64
    );
    for (a, name) in avg.iter().zip(["lightbuffer", "grid", "combined"]) {
        assert!(*a < 0.25 * n, "{name}: {a} of {n}");
    }
    // The per-receiver subset relation, summed through the counters.
    assert!(counters[1].tested >= counters[2].tested);
    assert!(counters[0].tested >= counters[2].tested);
    // Stats are filled.
    for s in [lb.stats(), grid.stats(), comb.stats()] {
        assert_eq!(s.triangles, 2000);
        assert!(s.entries >= 2000 && s.cells_filled > 0 && s.bytes > 0);
    }
}

#[test]
fn absurd_resolutions_are_refused() {
    let (light, occ) = scene(1, 10, 0.5);
    assert_eq!(
        LightBuffer::build(&light, &occ, 0).unwrap_err(),
        ResolutionError::Sectors(0)
    );
    assert_eq!(
        LightBuffer::build(&light, &occ, 65537).unwrap_err(),
        ResolutionError::Sectors(65537)
    );
    assert_eq!(
        Grid::build(&light, &occ, 513).unwrap_err(),
        ResolutionError::Grid(513)
    );
    assert_eq!(
        Combined::build(&light, &occ, 90, 0).unwrap_err(),
        ResolutionError::Grid(0)
    );
    assert!(LightBuffer::build(&light, &occ, 65536).is_ok());
}

/// Same lists whatever the thread count: the build is deterministic.
#[test]
fn build_is_deterministic_across_thread_counts() {
    let (light, occ) = scene(3, 9000, 0.2);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (a, b) = one.install(|| {
        (
            Combined::build(&light, &occ, 90, 10).unwrap(),
            Grid::build(&light, &occ, 10).unwrap(),
        )
    });
    let (c, d) = (
        Combined::build(&light, &occ, 90, 10).unwrap(),
        Grid::build(&light, &occ, 10).unwrap(),
    );
    assert_eq!(a.stats().entries, c.stats().entries);
    assert_eq!(a.stats().cells_filled, c.stats().cells_filled);
    let mut rng = Rng::new(8);
    let (mut v1, mut v2) = (Vec::new(), Vec::new());
    for _ in 0..300 {
        let x = rand_point(&mut rng, 3.0);
        let (mut c1, mut c2) = (QueryCounters::default(), QueryCounters::default());
        a.visible(x, &mut v1, &mut c1);
        c.visible(x, &mut v2, &mut c2);
        // Identical candidate order gives bit-identical results.
        assert_eq!(v1, v2);
        assert_eq!(c1, c2);
        b.visible(x, &mut v1, &mut c1);
        d.visible(x, &mut v2, &mut c2);
        assert_eq!(v1, v2);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn prop_conventional_equal_brute_force(seed in any::<u64>(), n in 1usize..80,
                                           size in 0.05f64..1.5, sectors in 1u32..2000,
                                           g in 1u32..64) {
        let (light, occ) = scene(seed, n, size);
        let recv = receivers(seed, 400, &occ);
        let r = Res { lb: &[sectors], grid: &[g], comb: &[(sectors, g)] };
        compare(&light, &occ, &recv, &r, &format!("seed {seed}"));
    }
}
