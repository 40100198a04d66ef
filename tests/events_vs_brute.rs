//! Oracle tests of the silhouette-event path (`rob::events`): its visible intervals equal
//! the brute-force clipper's on closed and open meshes, boundaries, non-manifold and
//! inconsistently oriented edges, T-junctions, coincident duplicate faces, edges through a
//! light end or through the receivers' plane, lights piercing a mesh, receivers on the
//! mesh, and every resolution from 1x1 to 4096x1024. The rays are the exact segment test
//! (`visibility::SegmentTest`), so the comparison is of the events themselves.
//!
//! Tolerance: 1e-9 in the light parameter, as for the triangle buffer
//! (tests/rob_vs_brute.rs). An event's height is the projection of the edge's crossing
//! point, the brute force's interval ends the projections of the triangles' section ends
//! on the same edges: the same point computed along two routes, a few ulps apart before a
//! projection that amplifies them by at most the receiver's distance over its height
//! above the occluder.

use glam::DVec3;
use penumbra::light::{Emission, LinearLight};
use penumbra::rng::Rng;
use penumbra::rob::events::EventClipper;
use penumbra::rob::RobOptions;
use penumbra::visibility::{Brute, Occluders, QueryCounters, VisibleSet};
use proptest::prelude::*;

mod common;

use common::intervals::{endpoint_gap, sym_diff};

const RESOLUTIONS: [(u32, u32); 6] = [(1, 1), (2, 1), (7, 3), (90, 10), (720, 50), (4096, 1024)];

/// The f64 of the f32 Embree would hold.
fn f32ed(p: DVec3) -> DVec3 {
    p.as_vec3().as_dvec3()
}

fn rand_point(rng: &mut Rng, s: f64) -> DVec3 {
    DVec3::new(rng.range(-s, s), rng.range(-s, s), rng.range(-s, s))
}

fn light(a: DVec3, b: DVec3) -> LinearLight {
    LinearLight::new(a, b, [1.0; 3], 1.0, Emission::Isotropic).unwrap()
}

/// A closed, outward-oriented icosphere (subdivided `k` times), its vertices shared
/// exactly between faces (after rounding to f32, once per vertex).
fn icosphere(c: DVec3, r: f64, k: u32) -> Vec<[DVec3; 3]> {
    let (v, f) = common::unit_icosphere(k);
    let v: Vec<DVec3> = v.iter().map(|&p| f32ed(c + r * p)).collect();
    f.iter().map(|t| t.map(|i| v[i])).collect()
}

/// A welded height field over the square [-s, s]^2 at height z0 (n x n cells, random
/// heights of amplitude `amp`), with the cells of `holes` left out (boundary edges inside).
fn sheet(rng: &mut Rng, z0: f64, s: f64, n: usize, amp: f64, holes: usize) -> Vec<[DVec3; 3]> {
    let h: Vec<f64> = (0..(n + 1) * (n + 1))
        .map(|_| rng.range(-amp, amp))
        .collect();
    let p = |i: usize, j: usize| {
        f32ed(DVec3::new(
            -s + 2.0 * s * i as f64 / n as f64,
            -s + 2.0 * s * j as f64 / n as f64,
            z0 + h[j * (n + 1) + i],
        ))
    };
    let gone: Vec<usize> = (0..holes)
        .map(|_| rng.below((n * n) as u64) as usize)
        .collect();
    let mut out = Vec::new();
    for j in 0..n {
        for i in 0..n {
            if gone.contains(&(j * n + i)) {
                continue;
            }
            out.push([p(i, j), p(i + 1, j), p(i + 1, j + 1)]);
            out.push([p(i, j), p(i + 1, j + 1), p(i, j + 1)]);
        }
    }
    out
}

/// Counts over one comparison.
#[derive(Default, Debug)]
struct Seen {
    receivers: usize,
    partial: usize,
    events: u64,
    fallbacks: u64,
    /// Entries of the buffers built for any point, of those built for the receivers
    /// (receiver and wedge filters), and those the wedge filter left out of the latter.
    entries: usize,
    entries_filtered: usize,
    thinned: usize,
    /// Edges left out before the scan as a silhouette from no light point, and the pieces
    /// of those kept, of the buffers built for any point.
    unseen: usize,
    pieces: usize,
}

/// The light part (in s) above the plane through `x` with normal `n`.
fn horizon(l: &LinearLight, x: DVec3, n: DVec3) -> [f64; 2] {
    let (g0, g1) = (n.dot(l.a - x), n.dot(l.b - x));
    match (g0 > 0.0, g1 > 0.0) {
        (true, true) => [0.0, 1.0],
        (false, false) => [0.0, 0.0],
        (true, false) => [0.0, g0 / (g0 - g1)],
        (false, true) => [g0 / (g0 - g1), 1.0],
    }
}

fn clip(v: &[[f64; 2]], [lo, hi]: [f64; 2]) -> Vec<[f64; 2]> {
    v.iter()
        .map(|iv| [iv[0].max(lo), iv[1].min(hi)])
        .filter(|iv| iv[1] > iv[0])
        .collect()
}

/// The events clipper at every resolution of `res` against brute force, at receivers
/// `xs` (with their normal where on a surface: then compared above their horizon only).
fn agree(
    label: &str,
    l: &LinearLight,
    occ: &Occluders,
    res: &[(u32, u32)],
    xs: &[(DVec3, Option<DVec3>)],
    cull: bool,
) -> Seen {
    let brute = Brute::new(l, occ);
    let mut seen = Seen::default();
    let mut vb = Vec::new();
    for &(s, b) in res {
        let opts = RobOptions {
            sectors: s,
            bands: b,
            cull,
            outside: xs.iter().map(|x| x.0).collect(),
        };
        // Built for any point, and for these receivers only (the cells filtered to them,
        // as a render builds them).
        let at: Vec<DVec3> = xs.iter().map(|x| x.0).collect();
        let evs = [
            EventClipper::build(l, occ, &opts),
            EventClipper::build_for(l, occ, &opts, &at),
        ];
        seen.entries += evs[0].build_stats().entries;
        seen.entries_filtered += evs[1].build_stats().entries;
        seen.thinned += evs[1].build_stats().thinned;
        seen.unseen += evs[0].build_stats().unseen;
        seen.pieces += evs[0].build_stats().pieces;
        assert_eq!(
            evs[0].build_stats().thinned,
            0,
            "{label}: thinned unfiltered"
        );
        let mut c = QueryCounters::default();
        let mut ve = Vec::new();
        for (&(x, n), ev) in xs.iter().flat_map(|x| evs.iter().map(move |e| (x, e))) {
            brute.visible(x, &mut vb, &mut QueryCounters::default());
            ev.visible_from(x, n, (u32::MAX, u32::MAX), &mut ve, &mut c, &mut Vec::new());
            let (want, got) = match n {
                Some(n) => {
                    let h = horizon(l, x, n);
                    (clip(&vb, h), clip(&ve, h))
                }
                None => (vb.clone(), ve.clone()),
            };
            let m: f64 = want.iter().map(|iv| iv[1] - iv[0]).sum();
            seen.partial += (m > 1e-6 && m < 1.0 - 1e-6) as usize;
            seen.receivers += 1;
            let d = sym_diff(&want, &got);
            let g = endpoint_gap(&want, &got, 1e-9);
            assert!(
                d <= 1e-9 && g <= 1e-9,
                "{label} res {s}x{b} x {x} n {n:?}: brute {want:?} events {got:?} (sym diff {d:e}, gap {g:e})"
            );
        }
        seen.events += c.events;
        seen.fallbacks += c.fallbacks;
    }
    seen
}

/// The events path must carry the answer (events met, few fallbacks) and the scene must
/// have penumbrae, or the comparison proves little.
fn assert_exercised(label: &str, s: &Seen, max_fallback_share: f64) {
    assert!(s.events > 0, "{label}: no event met ({s:?})");
    assert!(
        s.partial * 20 >= s.receivers,
        "{label}: only {} of {} receivers in penumbra",
        s.partial,
        s.receivers
    );
    assert!(
        (s.fallbacks as f64) <= max_fallback_share * s.receivers as f64,
        "{label}: {} fallbacks of {} receivers",
        s.fallbacks,
        s.receivers
    );
}

fn points(rng: &mut Rng, n: usize, s: f64) -> Vec<(DVec3, Option<DVec3>)> {
    (0..n).map(|_| (rand_point(rng, s), None)).collect()
}

/// Random triangle soups: every edge a boundary edge, triangles crossing each other.
fn soup(seed: u64, n: usize, size: f64) -> (LinearLight, Occluders) {
    let mut rng = Rng::new(seed);
    let mut tris = Vec::with_capacity(n);
    for _ in 0..n {
        let c = rand_point(&mut rng, 2.0);
        tris.push([0, 1, 2].map(|_| f32ed(c + rand_point(&mut rng, size))));
    }
    let a = rand_point(&mut rng, 1.5);
    let b = a + rand_point(&mut rng, 1.0);
    (light(a, b), Occluders::from_triangles(tris))
}

#[test]
fn triangle_soups_at_every_resolution() {
    for seed in 0..3 {
        let (l, occ) = soup(seed, 60, 0.6);
        let xs = points(&mut Rng::new(seed + 100), 600, 3.0);
        let s = agree(&format!("soup {seed}"), &l, &occ, &RESOLUTIONS, &xs, false);
        assert_exercised("soup", &s, 0.01);
    }
}

/// Closed spheres (manifold, consistently oriented: silhouettes of +-2), with back-face
/// culling on and off, one of them pierced by the light.
#[test]
fn closed_meshes_culled_or_not_and_pierced() {
    let mut tris = icosphere(DVec3::new(0.3, 0.1, -1.0), 0.6, 2);
    tris.extend(icosphere(DVec3::new(-0.8, 0.5, 0.2), 0.4, 1));
    // This one holds part of the light: the light pierces it twice.
    tris.extend(icosphere(DVec3::new(0.0, 0.0, 1.45), 0.3, 2));
    let mut occ = Occluders::from_triangles(tris);
    occ.orientation = vec![Some(true)];
    let l = light(DVec3::new(-0.2, 0.0, 1.4), DVec3::new(0.3, 0.1, 2.3));
    let mut rng = Rng::new(7);
    let xs: Vec<_> = (0..800)
        .map(|_| (rand_point(&mut rng, 2.0) - DVec3::new(0.0, 0.0, 2.0), None))
        .collect();
    for cull in [false, true] {
        let s = agree(
            "spheres",
            &l,
            &occ,
            &[(1, 1), (90, 10), (720, 50)],
            &xs,
            cull,
        );
        assert_exercised("spheres", &s, 0.01);
        // Smooth closed meshes: most edges are a silhouette from few receivers, so the
        // wedge filter must have left a good part out, or the filtered buffers went
        // untested.
        assert!(
            s.thinned * 10 >= s.entries_filtered,
            "spheres cull {cull}: the wedge filter left out {} entries, {} kept",
            s.thinned,
            s.entries_filtered
        );
        // Most of a sphere's folds face the whole light or face away from all of it:
        // left out before the scan, or that filter went untested.
        assert!(
            s.unseen >= s.pieces,
            "spheres cull {cull}: {} edges unseen from the light, {} pieces kept",
            s.unseen,
            s.pieces
        );
    }
}

/// Open height fields with holes (boundary edges inside), and receivers on them: each
/// receiver a point of the sheet lifted along its normal, compared above its horizon.
#[test]
fn open_sheets_with_holes_and_receivers_on_them() {
    let mut rng = Rng::new(11);
    let mut tris = sheet(&mut rng, 0.0, 2.0, 14, 0.15, 20);
    tris.extend(sheet(&mut rng, 0.9, 0.7, 6, 0.2, 6));
    let l = light(DVec3::new(-0.6, -0.2, 1.8), DVec3::new(0.7, 0.4, 1.9));
    // Receivers on the lower sheet's faces (lifted by 1e-9 along the face normal).
    let mut xs = Vec::new();
    for _ in 0..700 {
        let t = tris[rng.below(14 * 14 * 2 - 40) as usize];
        let (u, v) = (rng.next_f64(), rng.next_f64());
        let (u, v) = if u + v > 1.0 {
            (1.0 - u, 1.0 - v)
        } else {
            (u, v)
        };
        let p = t[0] + u * (t[1] - t[0]) + v * (t[2] - t[0]);
        let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize();
        xs.push((p + 1e-9 * n, Some(n)));
    }
    xs.extend(points(&mut rng, 200, 2.0));
    let s = agree(
        "sheets",
        &l,
        &Occluders::from_triangles(tris),
        &RESOLUTIONS,
        &xs,
        false,
    );
    assert_exercised("sheets", &s, 0.01);
}

/// Non-manifold fins (three faces on one edge), coincident duplicate faces (four faces on
/// an edge), T-junctions (a vertex on another face's edge, not welded) and a sphere with
/// half its faces turned inside out (inconsistent orientation).
#[test]
fn non_manifold_duplicates_t_junctions_and_flipped_faces() {
    let mut rng = Rng::new(5);
    let mut tris = Vec::new();
    // Fins: three faces on the edge (p, q).
    for k in 0..4 {
        let p = f32ed(DVec3::new(-1.0 + 0.6 * k as f64, -0.3, -0.8));
        let q = f32ed(p + DVec3::new(0.2, 0.7, 0.1));
        for _ in 0..3 {
            tris.push([p, q, f32ed(p + rand_point(&mut rng, 0.5))]);
        }
    }
    // Duplicates: a small welded sheet, every face twice.
    let dup = sheet(&mut rng, -0.3, 0.5, 4, 0.1, 0);
    tris.extend(dup.iter().copied());
    tris.extend(dup.iter().map(|t| [t[0], t[2], t[1]]));
    // T-junctions: a big triangle beside two small ones whose shared vertex lies on its
    // edge.
    let (a, b) = (DVec3::new(-1.5, 0.8, -0.5), DVec3::new(1.5, 0.8, -0.5));
    let m = f32ed((a + b) / 2.0);
    let (a, b) = (f32ed(a), f32ed(b));
    tris.push([a, b, f32ed(DVec3::new(0.0, 1.6, -0.4))]);
    let low = f32ed(DVec3::new(0.0, 0.1, -0.6));
    tris.push([a, m, low]);
    tris.push([m, b, low]);
    // A sphere with every other face flipped.
    for (i, t) in icosphere(DVec3::new(0.8, -0.9, -0.2), 0.35, 1)
        .into_iter()
        .enumerate()
    {
        tris.push(if i % 2 == 0 { t } else { [t[0], t[2], t[1]] });
    }
    let l = light(DVec3::new(-0.4, 0.0, 0.9), DVec3::new(0.5, 0.2, 1.2));
    let xs: Vec<_> = (0..800)
        .map(|_| (rand_point(&mut rng, 2.0) - DVec3::new(0.0, 0.0, 2.3), None))
        .collect();
    let s = agree(
        "non-manifold",
        &l,
        &Occluders::from_triangles(tris),
        &[(1, 1), (7, 3), (360, 25), (4096, 1024)],
        &xs,
        false,
    );
    assert_exercised("non-manifold", &s, 0.01);
}

/// Edges through a light end (a vertex at each end), faces reaching through the
/// receivers' plane (the floor the receivers lie on), and a sheet the light passes
/// through: the degenerate ones may fall back, and every answer is exact.
#[test]
fn edges_through_light_ends_and_the_receivers_plane() {
    let (a, b) = (DVec3::new(0.0, 0.0, 1.0), DVec3::new(1.0, 0.0, 1.2));
    let (a, b) = (f32ed(a), f32ed(b));
    let l = light(a, b);
    let mut rng = Rng::new(9);
    let mut tris = vec![
        [
            a,
            f32ed(a + DVec3::new(0.3, 0.4, -0.5)),
            f32ed(a + DVec3::new(-0.4, 0.2, -0.6)),
        ],
        [
            b,
            f32ed(b + DVec3::new(0.2, -0.5, -0.4)),
            f32ed(b + DVec3::new(0.1, 0.4, -0.7)),
        ],
    ];
    // Triangles standing on and through the floor z = 0.
    for _ in 0..12 {
        let c = DVec3::new(rng.range(-1.5, 2.5), rng.range(-1.5, 1.5), 0.0);
        tris.push([
            f32ed(c + DVec3::new(0.0, 0.0, -0.3)),
            f32ed(c + DVec3::new(0.3, 0.1, 0.6)),
            f32ed(c + DVec3::new(-0.2, 0.3, 0.5)),
        ]);
    }
    // A sheet across the light's middle: the light pierces it.
    tris.extend(
        sheet(&mut rng, 1.1, 0.4, 3, 0.05, 0)
            .into_iter()
            .map(|t| t.map(|p| f32ed(p + DVec3::new(0.5, 0.0, 0.0)))),
    );
    // The floor itself, and receivers on it.
    tris.extend(sheet(&mut rng, 0.0, 3.0, 6, 0.0, 0));
    let up = DVec3::Z;
    let xs: Vec<_> = (0..900)
        .map(|_| {
            let x = DVec3::new(rng.range(-2.5, 3.0), rng.range(-2.5, 2.5), 1e-9);
            (x, Some(up))
        })
        .collect();
    let s = agree(
        "light ends and floor",
        &l,
        &Occluders::from_triangles(tris),
        &[(1, 1), (90, 10), (720, 50)],
        &xs,
        false,
    );
    assert_exercised("light ends and floor", &s, 0.05);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]
    #[test]
    fn prop_events_equal_brute_force(seed in any::<u64>(), n in 1usize..60, size in 0.05f64..1.5,
                                     sectors in 1u32..800, bands in 1u32..80) {
        let (l, occ) = soup(seed, n, size);
        let xs = points(&mut Rng::new(seed ^ 0x5EED), 200, 3.0);
        agree(&format!("soup {seed}"), &l, &occ, &[(sectors, bands)], &xs, false);
    }

    #[test]
    fn prop_closed_spheres_equal_brute_force(seed in any::<u64>(), k in 0u32..3, cull in any::<bool>()) {
        let mut rng = Rng::new(seed);
        let mut tris = Vec::new();
        for _ in 0..3 {
            tris.extend(icosphere(rand_point(&mut rng, 1.5), rng.range(0.1, 0.8), k));
        }
        let mut occ = Occluders::from_triangles(tris);
        occ.orientation = vec![Some(true)];
        let a = rand_point(&mut rng, 2.0);
        let l = light(a, a + rand_point(&mut rng, 1.0));
        let xs = points(&mut rng, 200, 3.0);
        // The spheres may overlap, or hold the light or a receiver: culling is then not
        // valid and `cullable` refuses it, as it must.
        agree(&format!("spheres {seed}"), &l, &occ, &[(360, 25)], &xs, cull);
    }
}
