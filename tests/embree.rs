//! Integration tests of the safe Embree wrapper (`penumbra::embree`).

use penumbra::embree::{
    BuildQuality, Device, EmbreeError, Hit, Ray, Scene, SceneBuilder, ShadowRay,
};

/// Tiny deterministic LCG (Knuth's MMIX constants); the tests need no better randomness.
struct Lcg(u64);

impl Lcg {
    fn next_f32(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        // Top 24 bits: uniform in [0, 1).
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next_f32()
    }
    fn vec(&mut self, lo: f32, hi: f32) -> [f32; 3] {
        [self.range(lo, hi), self.range(lo, hi), self.range(lo, hi)]
    }
}

/// Two meshes: mesh 0 is a far-away decoy, mesh 1 holds the target triangle as primitive 1,
/// the plane z = 2 with corners (0,0), (1,0), (0,1).
fn known_scene(device: &Device) -> (Scene, u32) {
    let mut b = SceneBuilder::new(device).unwrap();
    let decoy = b
        .add_triangles(
            &[[10.0, 10.0, 10.0], [11.0, 10.0, 10.0], [10.0, 11.0, 10.0]],
            &[[0, 1, 2]],
        )
        .unwrap();
    assert_eq!(decoy, 0);
    let target = b
        .add_triangles(
            &[
                [5.0, 5.0, 5.0],
                [6.0, 5.0, 5.0],
                [5.0, 6.0, 5.0],
                [0.0, 0.0, 2.0],
                [1.0, 0.0, 2.0],
                [0.0, 1.0, 2.0],
            ],
            &[[0, 1, 2], [3, 4, 5]],
        )
        .unwrap();
    (b.commit().unwrap(), target)
}

fn down_z(x: f32, y: f32, tnear: f32, tfar: f32) -> Ray {
    Ray::new([x, y, 0.0], [0.0, 0.0, 1.0], tnear, tfar)
}

#[test]
fn known_ray_hits_known_triangle() {
    let device = Device::new().unwrap();
    let (scene, target) = known_scene(&device);
    assert_eq!(target, 1);
    let hit = scene
        .intersect1(&down_z(0.25, 0.5, 0.0, f32::INFINITY))
        .expect("hit");
    assert_eq!(hit.geom_id, 1);
    assert_eq!(hit.prim_id, 1);
    // The hit point is (0.25, 0.5, 2) = (1-u-v) p0 + u p1 + v p2, so u = 0.25, v = 0.5, t = 2.
    // Embree computes u, v, t as quotients of f32 cross/dot products of small exact values;
    // allow a few ulps (1e-6 is ~8 ulps at 0.5, ~4 ulps at 2).
    assert!((hit.t - 2.0).abs() < 1e-6, "{hit:?}");
    assert!((hit.u - 0.25).abs() < 1e-6, "{hit:?}");
    assert!((hit.v - 0.5).abs() < 1e-6, "{hit:?}");
    // Unnormalised Ng = (p1 - p0) x (p2 - p0) = (1, 0, 0) x (0, 1, 0) = (0, 0, 1): exact
    // (Embree may return -0.0 for a zero component, which `==` accepts).
    assert_eq!(hit.ng, [0.0, 0.0, 1.0]);
    assert!(scene.occluded1(&down_z(0.25, 0.5, 0.0, f32::INFINITY)));
}

#[test]
fn misses_and_segment_limits() {
    let device = Device::new().unwrap();
    let (scene, _) = known_scene(&device);
    // Outside the triangle (x + y > 1).
    let miss = down_z(0.8, 0.8, 0.0, f32::INFINITY);
    assert_eq!(scene.intersect1(&miss), None);
    assert!(!scene.occluded1(&miss));
    // Pointing away.
    let away = Ray::new([0.25, 0.5, 0.0], [0.0, 0.0, -1.0], 0.0, f32::INFINITY);
    assert_eq!(scene.intersect1(&away), None);
    // tfar stops short of the triangle at t = 2.
    let short = down_z(0.25, 0.5, 0.0, 1.9);
    assert_eq!(scene.intersect1(&short), None);
    assert!(!scene.occluded1(&short));
    // tnear beyond the triangle.
    let beyond = down_z(0.25, 0.5, 2.1, f32::INFINITY);
    assert_eq!(scene.intersect1(&beyond), None);
    assert!(!scene.occluded1(&beyond));
    // Segment just straddling it.
    assert!(scene.occluded1(&down_z(0.25, 0.5, 1.9, 2.1)));
    // The same answers from the stream.
    let mut rays: Vec<ShadowRay> = [miss, short, beyond, down_z(0.25, 0.5, 1.9, 2.1)]
        .iter()
        .map(|r| ShadowRay::new(r.org, r.dir, r.tnear, r.tfar))
        .collect();
    scene.occluded_stream(&mut rays, true);
    let got: Vec<bool> = rays.iter().map(ShadowRay::is_occluded).collect();
    assert_eq!(got, [false, false, false, true]);
}

#[test]
fn bounds_cover_all_meshes() {
    let device = Device::new().unwrap();
    let (scene, _) = known_scene(&device);
    let b = scene.bounds();
    // The vertices span [0, 11] x [0, 11] x [2, 10]; Embree may pad the box slightly.
    let (lo, hi) = ([0.0, 0.0, 2.0], [11.0, 11.0, 10.0]);
    for k in 0..3 {
        assert!(b.lower[k] <= lo[k] && b.lower[k] >= lo[k] - 0.01, "{b:?}");
        assert!(b.upper[k] >= hi[k] && b.upper[k] <= hi[k] + 0.01, "{b:?}");
    }
}

/// A soup of random triangles in [-1, 1]^3 and rays from [-2, 2]^3 towards [-1, 1]^3 with
/// random segments, some short enough to miss.
fn soup(device: &Device, seed: u64, quality: BuildQuality) -> (Scene, Vec<Ray>) {
    let mut rng = Lcg(seed);
    let mut positions = Vec::new();
    let mut indices = Vec::new();
    for t in 0..200u32 {
        let c = rng.vec(-1.0, 1.0);
        for _ in 0..3 {
            let d = rng.vec(-0.3, 0.3);
            positions.push([c[0] + d[0], c[1] + d[1], c[2] + d[2]]);
        }
        indices.push([3 * t, 3 * t + 1, 3 * t + 2]);
    }
    let mut b = SceneBuilder::new(device).unwrap();
    b.set_build_quality(quality);
    // Split in two meshes so that geom_id matters too.
    b.add_triangles(&positions[..300], &indices[..100]).unwrap();
    let second: Vec<[u32; 3]> = indices[100..]
        .iter()
        .map(|t| [t[0] - 300, t[1] - 300, t[2] - 300])
        .collect();
    b.add_triangles(&positions[300..], &second).unwrap();
    let scene = b.commit().unwrap();

    let rays = (0..400)
        .map(|_| {
            let org = rng.vec(-2.0, 2.0);
            let to = rng.vec(-1.0, 1.0);
            let dir = [to[0] - org[0], to[1] - org[1], to[2] - org[2]];
            let tnear = rng.range(0.0, 0.3);
            let tfar = if rng.next_f32() < 0.2 {
                f32::INFINITY
            } else {
                rng.range(tnear, 2.0)
            };
            Ray::new(org, dir, tnear, tfar)
        })
        .collect();
    (scene, rays)
}

/// Packet and single-ray traversals run different SIMD code, so t, u, v may differ in the
/// last bits; the IDs must agree.
fn same_hit(a: Option<Hit>, b: Option<Hit>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(a), Some(b)) => {
            let close = |x: f32, y: f32| (x - y).abs() <= 1e-5 * (1.0 + x.abs());
            a.geom_id == b.geom_id
                && a.prim_id == b.prim_id
                && close(a.t, b.t)
                && close(a.u, b.u)
                && close(a.v, b.v)
                && (0..3).all(|k| close(a.ng[k], b.ng[k]))
        }
        _ => false,
    }
}

#[test]
fn packets_agree_with_single_rays() {
    let device = Device::new().unwrap();
    let (scene, rays) = soup(&device, 1, BuildQuality::High);
    let singles: Vec<Option<Hit>> = rays.iter().map(|r| scene.intersect1(r)).collect();
    let occl: Vec<bool> = rays.iter().map(|r| scene.occluded1(r)).collect();
    let hits = singles.iter().filter(|h| h.is_some()).count();
    let blocked = occl.iter().filter(|&&o| o).count();
    // The soup must exercise both outcomes.
    assert!(hits > 50 && hits < 350, "{hits} hits");
    assert_eq!(hits, blocked);
    for (h, &o) in singles.iter().zip(&occl) {
        assert_eq!(h.is_some(), o);
    }

    // Full packets, then partial ones (chunk sizes that leave inactive lanes).
    for width in [8usize, 16] {
        for chunk in [width, 5, 1, width - 1] {
            let mut start = 0;
            for rs in rays.chunks(chunk) {
                let mut out = [false; 16];
                let packet: Vec<Option<Hit>> = if width == 8 {
                    scene.occluded8(rs, &mut out);
                    scene.intersect8(rs).to_vec()
                } else {
                    scene.occluded16(rs, &mut out);
                    scene.intersect16(rs).to_vec()
                };
                for (i, got) in packet.iter().enumerate() {
                    if i < rs.len() {
                        let j = start + i;
                        assert!(
                            same_hit(*got, singles[j]),
                            "width {width} chunk {chunk} ray {j}: {got:?} vs {:?}",
                            singles[j]
                        );
                        assert_eq!(out[i], occl[j], "width {width} chunk {chunk} ray {j}");
                    } else {
                        assert_eq!(*got, None, "inactive lane {i} reported a hit");
                        assert!(!out[i], "inactive lane {i} written");
                    }
                }
                start += rs.len();
            }
        }
    }
}

#[test]
fn stream_agrees_with_occluded1() {
    let device = Device::new().unwrap();
    for quality in [BuildQuality::High, BuildQuality::Low] {
        let (scene, rays) = soup(&device, 7, quality);
        let expected: Vec<bool> = rays.iter().map(|r| scene.occluded1(r)).collect();
        let mut stream: Vec<ShadowRay> = Vec::with_capacity(rays.len());
        for coherent in [true, false] {
            stream.clear();
            stream.extend(
                rays.iter()
                    .map(|r| ShadowRay::new(r.org, r.dir, r.tnear, r.tfar)),
            );
            scene.occluded_stream(&mut stream, coherent);
            let got: Vec<bool> = stream.iter().map(ShadowRay::is_occluded).collect();
            assert_eq!(got, expected, "coherent = {coherent}, {quality:?}");
        }
        // An empty stream is fine.
        scene.occluded_stream(&mut [], true);
    }
}

#[test]
fn queries_from_many_threads() {
    let device = Device::new().unwrap();
    let (scene, rays) = soup(&device, 3, BuildQuality::Medium);
    let expected: Vec<bool> = rays.iter().map(|r| scene.occluded1(r)).collect();
    std::thread::scope(|s| {
        for _ in 0..4 {
            s.spawn(|| {
                let got: Vec<bool> = rays.iter().map(|r| scene.occluded1(r)).collect();
                assert_eq!(got, expected);
            });
        }
    });
}

#[test]
fn robust_scene_gives_the_same_known_hit() {
    let device = Device::new().unwrap();
    let mut b = device.scene_builder().unwrap();
    b.set_robust(true).set_build_quality(BuildQuality::Low);
    b.add_triangles(
        &[[0.0, 0.0, 2.0], [1.0, 0.0, 2.0], [0.0, 1.0, 2.0]],
        &[[0, 1, 2]],
    )
    .unwrap();
    let scene = b.commit().unwrap();
    let hit = scene.intersect1(&down_z(0.25, 0.5, 0.0, 10.0)).unwrap();
    assert_eq!((hit.geom_id, hit.prim_id), (0, 0));
    assert!((hit.t - 2.0).abs() < 1e-6);
}

#[test]
fn invalid_meshes_are_errors() {
    let device = Device::new().unwrap();
    let mut b = SceneBuilder::new(&device).unwrap();
    let tri = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let mut bad = tri;
    bad[1][2] = f32::NAN;
    assert!(matches!(
        b.add_triangles(&bad, &[[0, 1, 2]]),
        Err(EmbreeError::NonFiniteVertex { index: 1, .. })
    ));
    bad[1][2] = f32::INFINITY;
    assert!(matches!(
        b.add_triangles(&bad, &[[0, 1, 2]]),
        Err(EmbreeError::NonFiniteVertex { index: 1, .. })
    ));
    assert_eq!(
        b.add_triangles(&tri, &[[0, 1, 2], [0, 3, 2]]),
        Err(EmbreeError::IndexOutOfRange {
            triangle: 1,
            index: 3,
            vertex_count: 3
        })
    );
    assert!(matches!(
        b.add_triangles(&tri, &[]),
        Err(EmbreeError::InvalidInput(_))
    ));
    // The builder is still usable after the errors, and the rejected meshes took no ID.
    assert_eq!(b.add_triangles(&tri, &[[0, 1, 2]]), Ok(0));
    let scene = b.commit().unwrap();
    assert!(scene.occluded1(&Ray::new([0.2, 0.2, -1.0], [0.0, 0.0, 1.0], 0.0, 5.0)));
    // Config strings with NUL bytes are refused before reaching Embree.
    assert!(matches!(
        Device::with_config("threads=1\0"),
        Err(EmbreeError::InvalidInput(_))
    ));
}

#[test]
fn invalid_rays_are_errors_or_panics() {
    let device = Device::new().unwrap();
    let (scene, _) = known_scene(&device);
    let bad = Ray::new([f32::NAN, 0.0, 0.0], [0.0, 0.0, 1.0], 0.0, 1.0);
    assert!(matches!(
        scene.try_intersect1(&bad),
        Err(EmbreeError::InvalidRay(_))
    ));
    assert!(matches!(
        scene.try_occluded1(&bad),
        Err(EmbreeError::InvalidRay(_))
    ));
    let inverted = down_z(0.25, 0.5, 3.0, 1.0);
    assert!(scene.try_occluded1(&inverted).is_err());
    let mut out = [false; 16];
    assert!(scene.try_occluded8(&[bad], &mut out).is_err());
    assert!(scene
        .try_intersect16(&[down_z(0.1, 0.1, 0.0, 9.0), bad])
        .is_err());
    // Empty packets are no-ops.
    assert_eq!(scene.intersect8(&[]), [None; 8]);
    scene.occluded16(&[], &mut []);
    // Too many rays or too few outputs.
    let nine = [down_z(0.1, 0.1, 0.0, 9.0); 9];
    assert!(scene.try_intersect8(&nine).is_err());
    assert!(scene.try_occluded8(&nine[..8], &mut out[..4]).is_err());
    assert!(ShadowRay::try_new([0.0; 3], [0.0, 0.0, f32::INFINITY], 0.0, 1.0).is_err());
    let panicked = std::panic::catch_unwind(|| scene.occluded1(&bad));
    assert!(panicked.is_err());
}

#[test]
fn scene_keeps_device_alive() {
    let device = Device::new().unwrap();
    let (scene, _) = known_scene(&device);
    drop(device);
    assert!(scene.intersect1(&down_z(0.25, 0.5, 0.0, 9.0)).is_some());
    let builder = {
        let d = Device::new().unwrap();
        SceneBuilder::new(&d).unwrap()
    };
    // An uncommitted builder whose device handle is gone is released cleanly too.
    drop(builder);
    drop(scene);
}

/// The receiver-exclusion filter: a shadow ray made `excluding` a
/// triangle never hits that one, and still hits every other; the plain stream excludes
/// nothing; keys number triangles across geometries.
#[test]
fn excluding_stream_skips_only_the_named_triangle() {
    let device = Device::new().unwrap();
    let mut b = device.scene_builder().unwrap();
    b.set_context_filter(true);
    // Geometry 0: a decoy. Geometry 1: two stacked squares' worth of triangles at z = 1, 2.
    b.add_triangles(
        &[[10.0, 10.0, 0.0], [11.0, 10.0, 0.0], [10.0, 11.0, 0.0]],
        &[[0, 1, 2]],
    )
    .unwrap();
    let g = b
        .add_triangles(
            &[
                [-1.0, -1.0, 1.0],
                [1.0, -1.0, 1.0],
                [0.0, 1.0, 1.0],
                [-1.0, -1.0, 2.0],
                [1.0, -1.0, 2.0],
                [0.0, 1.0, 2.0],
            ],
            &[[0, 1, 2], [3, 4, 5]],
        )
        .unwrap();
    let scene = b.commit().unwrap();
    let (k0, k1) = (scene.triangle_key(g, 0), scene.triangle_key(g, 1));
    assert_eq!((k0, k1), (1, 2));
    assert_eq!(scene.triangle_key(g, 2), penumbra::embree::NO_EXCLUSION);
    assert_eq!(scene.triangle_key(7, 0), penumbra::embree::NO_EXCLUSION);
    // Up from z = 0.5 through both; up from 1.5 through the upper one only.
    let up = |z: f32, tfar: f32| ShadowRay::new([0.0, 0.0, z], [0.0, 0.0, 1.0], 0.0, tfar);
    let mut rays = vec![
        up(0.5, 1.0),               // the lower triangle alone, not excluded
        up(0.5, 1.0).excluding(k0), // the lower triangle alone, excluded: clear
        up(0.5, 2.0).excluding(k0), // both, the lower excluded: the upper stops it
        up(1.5, 1.0).excluding(k1), // the upper alone, excluded: clear
        up(1.5, 1.0).excluding(k0), // the upper, another excluded: stopped
    ];
    let mut plain = rays.clone();
    scene.occluded_stream_excluding(&mut rays, true);
    let got: Vec<bool> = rays.iter().map(ShadowRay::is_occluded).collect();
    assert_eq!(got, [true, false, true, false, true]);
    scene.occluded_stream(&mut plain, true);
    assert!(plain.iter().all(ShadowRay::is_occluded));
}
