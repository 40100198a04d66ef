//! The two shadow methods converge: the Embree-sampled result approaches the analytic one
//! as the sample count rises, at the rate docs/light-model.md states for each strategy, on the
//! shipped scenes and on random ones.

mod common;

use common::*;
use glam::DVec3;
use penumbra::light::{Emission, LinearLight};
use penumbra::rng::Rng;
use penumbra::scene::{Camera, Mesh, RenderSettings, Sampling, Scene};
use penumbra::shadows::Method;

const NS: [u32; 6] = [1, 4, 16, 64, 256, 1024];

/// Which receivers an error is measured over.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Class {
    /// Some light partly hidden: the integrand has a visibility discontinuity.
    Penumbra,
    /// Every light fully visible: the integrand is smooth (but for the horizon kink).
    Lit,
}

/// RMS over the receivers of `class` of (Q_N - Q) / Q_unoccluded for each N, Q the
/// quantity that `q` picks (the irradiance E or the glossy term S),
/// normalised per receiver by its unoccluded value (`per_receiver`) or by the RMS of the
/// unoccluded values over the set. The glossy term needs the second: where only the tail
/// of a lobe reaches an end of the light, S is a sliver of the light's worth, and its
/// error relative to itself converges like a narrow spike's (as N^-0.5) and would swamp
/// the RMS, as it does not in an image.
fn errors_of(
    s: &Setup,
    sampling: Sampling,
    class: Class,
    q: impl Fn(&penumbra::shadows::ShadowResult) -> &Vec<f64>,
    per_receiver: bool,
) -> Vec<f64> {
    let exact = s.run(&analytic());
    let lit = s.run(&Method::None);
    let nl = exact.lights;
    let pen = penumbra_receivers(&exact);
    let set: Vec<usize> = match class {
        Class::Penumbra => pen,
        Class::Lit => (0..exact.irradiance.len() / nl)
            .filter(|&i| (0..nl).all(|l| exact.visible_fraction[i * nl + l] == 1.0))
            .collect(),
    };
    assert!(set.len() > 200, "only {} {class:?} receivers", set.len());
    let slots: Vec<usize> = set
        .iter()
        .flat_map(|&i| (0..nl).map(move |l| i * nl + l))
        .filter(|&k| q(&lit)[k] > 0.0)
        .collect();
    let rms_lit =
        (slots.iter().map(|&k| q(&lit)[k].powi(2)).sum::<f64>() / slots.len() as f64).sqrt();
    NS.iter()
        .map(|&n| {
            let r = s.run(&sampled(n, sampling));
            let sum: f64 = slots
                .iter()
                .map(|&k| {
                    let norm = if per_receiver { q(&lit)[k] } else { rms_lit };
                    ((q(&r)[k] - q(&exact)[k]) / norm).powi(2)
                })
                .sum();
            (sum / slots.len() as f64).sqrt()
        })
        .collect()
}

/// Least-squares slope of log(err) against log(N).
fn slope(err: &[f64]) -> f64 {
    let xs: Vec<f64> = NS.iter().map(|&n| (n as f64).ln()).collect();
    let ys: Vec<f64> = err.iter().map(|e| e.ln()).collect();
    let (mx, my) = (xs.iter().sum::<f64>() / 6.0, ys.iter().sum::<f64>() / 6.0);
    let num: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let den: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    num / den
}

/// Asserts the convergence rates.
///
/// Lit receivers (smooth integrand): stratified (jittered) RMS ~ N^-1.5 and random
/// ~ N^-0.5, as docs/light-model.md states; regular (midpoint) ~ N^-2 or better.
/// Penumbra receivers: the visibility step makes the stratum that contains it a
/// Bernoulli trial of weight 1/N, so jittered sampling falls to ~ N^-1 there (the N^-1.5
/// of docs/light-model.md holds only for smooth integrands); regular ~ N^-1; random ~ N^-0.5.
/// The bounds allow about +-0.3 around each exponent: a fit over six points of RMS errors
/// averaged over hundreds of receivers is stable to about +-0.1, and at N = 1 the
/// asymptotic rate has not set in.
fn check_rates(s: &Setup, label: &str) {
    check_rates_of(s, label, |r| &r.irradiance, true)
}

/// `check_rates` on the quantity that `q` picks.
fn check_rates_of(
    s: &Setup,
    label: &str,
    q: impl Fn(&penumbra::shadows::ShadowResult) -> &Vec<f64> + Copy,
    per_receiver: bool,
) {
    let cases = [
        (Class::Penumbra, Sampling::Stratified, -1.35, -0.8),
        (Class::Penumbra, Sampling::Regular, -1.35, -0.7),
        (Class::Penumbra, Sampling::Random, -0.8, -0.3),
        (Class::Lit, Sampling::Stratified, -1.85, -1.2),
        (Class::Lit, Sampling::Regular, -4.0, -1.7),
        (Class::Lit, Sampling::Random, -0.8, -0.3),
    ];
    let mut failures = vec![];
    for (class, sampling, lo, hi) in cases {
        let e = errors_of(s, sampling, class, q, per_receiver);
        let k = slope(&e);
        eprintln!("{label} {class:?} {sampling:?}: errors {e:.3?} slope {k:.2}");
        // Monotone decrease, allowing 10% statistical wobble.
        let monotone = e.windows(2).all(|w| w[1] < w[0] * 1.1) && e[5] < e[0];
        if !(monotone && lo <= k && k <= hi) {
            failures.push(format!(
                "{class:?} {sampling:?}: slope {k:.2} not in [{lo}, {hi}] or not falling: {e:.3?}"
            ));
        }
    }
    assert!(failures.is_empty(), "{label}: {failures:#?}");
}

/// At N = 1024 stratified, every pixel off the image's silhouettes is within 1/255 of its
/// lit value of the analytic pixel, in every channel, when each pixel averages 4 receivers
/// (spp = 4). With one receiver a pixel the bound holds on all but a few pixels: a receiver
/// that sees only a grazing sliver of a light has a jittered error of up to (integrand at
/// the visibility step / mean integrand) / N, measured at 4.4/1024 on 2 of 2768 pixels of
/// airplane-blocks at 96x72; there the test asks for 99.5% of the pixels within 1/255
/// and all within 2/255.
fn check_1024(s: &Setup, label: &str) {
    let exact = s.image(&s.run(&analytic()));
    let sampled = s.image(&s.run(&sampled(1024, Sampling::Stratified)));
    let mut unshadowed = s.scene.clone();
    unshadowed.render.ambient = [0.0; 3];
    let lit_setup_frame = {
        let lit = s.run(&Method::None);
        penumbra::render::shade(&unshadowed, &s.g, &s.index, &lit)
    };
    let sil = s.silhouette();
    let mut worst: f64 = 0.0;
    let mut over = vec![];
    let mut checked = 0usize;
    for (i, ((a, b), l)) in exact
        .pixels
        .iter()
        .zip(&sampled.pixels)
        .zip(&lit_setup_frame.pixels)
        .enumerate()
    {
        if sil[i] {
            continue;
        }
        for c in 0..3 {
            let lit = l[c] as f64;
            if lit <= 0.0 {
                continue;
            }
            let d = (a[c] as f64 - b[c] as f64).abs() / lit;
            worst = worst.max(d);
            checked += 1;
            if d >= 1.0 / 255.0 {
                over.push((i, c, d));
            }
        }
    }
    eprintln!(
        "{label} (spp {}): worst |sampled(1024) - analytic| / lit = {worst:.2e}; {} of {checked} over 1/255: {over:?}",
        s.g.spp,
        over.len()
    );
    if s.g.spp >= 4 {
        assert!(over.is_empty(), "{label}: {over:?}");
    } else {
        assert!(
            worst < 2.0 / 255.0 && over.len() * 200 <= checked,
            "{label}: {over:?}"
        );
    }
}

#[test]
fn teapot_grid_converges() {
    let s = Setup::new(shipped("teapot-grid.toml", 96, 72), 1);
    check_rates(&s, "teapot-grid");
    check_1024(&s, "teapot-grid");
    check_1024(
        &Setup::new(shipped("teapot-grid.toml", 96, 72), 4),
        "teapot-grid",
    );
}

#[test]
fn airplane_blocks_converges() {
    let s = Setup::new(shipped("airplane-blocks.toml", 96, 72), 1);
    check_rates(&s, "airplane-blocks");
    check_1024(&s, "airplane-blocks");
    check_1024(
        &Setup::new(shipped("airplane-blocks.toml", 96, 72), 4),
        "airplane-blocks",
    );
}

/// A floor under random triangles, one random light above.
fn random_scene(seed: u64, emission: Emission) -> Scene {
    let mut rng = Rng::new(seed);
    let mut positions = vec![
        [-3.0f32, -3.0, 0.0],
        [3.0, -3.0, 0.0],
        [3.0, 3.0, 0.0],
        [-3.0, 3.0, 0.0],
    ];
    let mut indices = vec![[0u32, 1, 2], [0, 2, 3]];
    for _ in 0..40 {
        let c = DVec3::new(
            rng.range(-1.5, 1.5),
            rng.range(-1.5, 1.5),
            rng.range(0.3, 1.5),
        );
        let base = positions.len() as u32;
        for _ in 0..3 {
            let p = c + DVec3::new(
                rng.range(-0.4, 0.4),
                rng.range(-0.4, 0.4),
                rng.range(-0.2, 0.2),
            );
            positions.push(p.as_vec3().to_array());
        }
        indices.push([base, base + 1, base + 2]);
    }
    let a = DVec3::new(
        rng.range(-1.0, 0.0),
        rng.range(-1.0, 0.0),
        rng.range(2.5, 3.0),
    );
    let b = a + DVec3::new(
        rng.range(0.5, 1.5),
        rng.range(0.5, 1.5),
        rng.range(-0.3, 0.3),
    );
    Scene {
        camera: Camera {
            eye: DVec3::new(0.0, -4.0, 5.0),
            look_at: DVec3::ZERO,
            up: DVec3::Z,
            fov_deg: 45.0,
            width: 96,
            height: 72,
        },
        lights: vec![LinearLight::new(a, b, [1.0; 3], 5.0, emission).unwrap()],
        meshes: vec![Mesh {
            name: "random".into(),
            positions,
            normals: None,
            indices,
            albedo: [0.8; 3],
            closed: false,
            ..Default::default()
        }],
        render: RenderSettings::default(),
        origin: DVec3::ZERO,
    }
}

#[test]
fn random_scenes_converge() {
    for (seed, emission) in [(1, Emission::Isotropic), (2, Emission::Tube)] {
        let s = Setup::new(random_scene(seed, emission), 1);
        check_rates(&s, &format!("random {seed} {emission:?}"));
        check_1024(&s, &format!("random {seed} {emission:?}"));
        check_1024(
            &Setup::new(random_scene(seed, emission), 4),
            &format!("random {seed} {emission:?}"),
        );
    }
}

/// With nothing to occlude, the sampled estimate converges to the unoccluded closed form.
#[test]
fn sampled_converges_to_closed_form_without_occluders() {
    let mut scene = random_scene(3, Emission::Tube);
    scene.meshes[0].indices.truncate(2); // the floor alone: it cannot shadow itself
    let s = Setup::new(scene, 1);
    let exact = s.run(&Method::None);
    let mut prev = f64::INFINITY;
    for n in [4, 64, 1024] {
        let r = s.run(&sampled(n, Sampling::Stratified));
        let worst = r
            .irradiance
            .iter()
            .zip(&exact.irradiance)
            .map(|(a, b)| (a - b).abs() / b.max(1e-300))
            .fold(0.0, f64::max);
        eprintln!("no occluder, N = {n}: worst relative error {worst:.2e}");
        assert!(worst < prev);
        prev = worst;
    }
    // Smooth integrand: stratified sampling error ~ N^-1.5 or better; at N = 1024 the worst
    // receiver is far below 1e-3.
    assert!(prev < 1e-3, "{prev}");
}

/// The glossy term S_N of the sampled side (the same normalised Phong BRDF at each light
/// sample) converges to the analytic S (the lobe integrated over the exact visible
/// intervals) at each strategy's rate, on a random scene whose floor and occluders are
/// glossy with a lobe the samples resolve (m = 20): the bounds of `check_rates`.
#[test]
fn glossy_random_scenes_converge() {
    for (seed, emission) in [(4, Emission::Isotropic), (5, Emission::Tube)] {
        let mut scene = random_scene(seed, emission);
        scene.meshes[0].specular = [0.5; 3];
        scene.meshes[0].shininess = 20.0;
        let s = Setup::new(scene, 1);
        check_rates_of(
            &s,
            &format!("glossy random {seed} {emission:?}"),
            |r| &r.specular,
            false,
        );
    }
}

/// The shipped glossy scene (a floor lobe of m = 2000, narrower than the light's sample
/// spacing below N ~ 1000): the sampled glossy term's RMS error falls with N for every
/// strategy toward the analytic one, by a factor of at least 10 from N = 1 to N = 1024
/// (measured: 25 to 30 for random, 800 to 2,000 for stratified).
#[test]
fn glossy_tubes_sampled_falls_toward_analytic() {
    let s = Setup::new(shipped("glossy-tubes.toml", 96, 72), 1);
    let mut failures = vec![];
    for class in [Class::Penumbra, Class::Lit] {
        for sampling in [Sampling::Stratified, Sampling::Random] {
            let e = errors_of(&s, sampling, class, |r| &r.specular, false);
            eprintln!(
                "glossy-tubes specular {class:?} {sampling:?}: errors {e:.3?} slope {:.2}",
                slope(&e)
            );
            let monotone = e.windows(2).all(|w| w[1] < w[0] * 1.1);
            if !(monotone && e[5] * 10.0 < e[0]) {
                failures.push(format!("{class:?} {sampling:?}: {e:.3?}"));
            }
        }
    }
    assert!(failures.is_empty(), "glossy-tubes: {failures:#?}");
}

/// A receiver at a crease where two meshes cross (a face leaning over a floor, as a
/// scanned statue's base stands sunk in one) lies in free space above the floor, and
/// both methods test it from there: the lift off its own surface must not carry it
/// through the other one. The face's visible side looks down toward the camera, so a lift
/// along its normal from a point within the lift's size (4e-7 here) of the floor ends
/// under the floor, where the analytic side sees the light hidden and Embree's f32 rays,
/// starting a hair under a plane, see through it part of the time. The camera looks at the
/// crease with a 2e-5-degree field of view (2e-6 across), so that every sample hits within 1e-6 of it.
/// Every face receiver above the floor sees the whole light (nothing lies between it and
/// the tube), on both sides: visible fraction 1 analytic, and regular sampling at N = 16
/// within 1e-6 of it (every ray reaches the light).
///
/// The floor, stored in f32 relative to the scene's centre (z = 0.9 here), lies at
/// z = 2.38e-8; a lift along the face's down-facing normal, rounded to the f32 grid (6e-8
/// apart at 0.9), put a face receiver whose surface point is 5.8e-8 above it onto the
/// floor's plane, where the clipper saw the floor hide all but 7e-7 of the light and
/// Embree's ray saw it all. The lift goes back along the camera ray instead
/// (`render::primary::lift`).
#[test]
fn receivers_at_a_crease_between_two_meshes_stay_above_both() {
    let text = "[camera]\neye = [0, -5, 2]\nlook_at = [0.0, 0.0, 0.0]\nfov_deg = 0.00002\n\
                width = 64\nheight = 64\n\
                [[light]]\na = [-1, -3, 3]\nb = [1, -3, 3]\nradius = 0\n\
                [[mesh]]\ntriangles = [[[-9, -9, 0], [9, -9, 0], [9, 9, 0]], [[-9, -9, 0], [9, 9, 0], [-9, 9, 0]]]\n\
                [[mesh]]\ntriangles = [[[-2, 0.1, -0.9], [2, 0.1, -0.9], [0, -0.3, 2.7]]]\n";
    let scene = penumbra::scene::load_str(
        text,
        std::path::Path::new("."),
        std::path::Path::new("crease.toml"),
    )
    .unwrap();
    let s = Setup::new(scene, 4);
    let a = s.run(&analytic());
    let b = s.run(&sampled(16, Sampling::Regular));
    let (mut face, mut near) = (0, 0);
    for (k, &i) in s.index.iter().enumerate() {
        let surf = s.g.samples[i as usize].as_ref().unwrap();
        // The leaning face is mesh 2 (geometry 1); its surface points above the floor.
        if surf.receiver.geom != 1 || surf.point.z <= 0.0 {
            continue;
        }
        face += 1;
        near += (surf.point.z < 1e-5) as usize;
        let (fa, fb) = (a.visible_fraction[k], b.visible_fraction[k]);
        assert!(
            (fa - 1.0).abs() < 1e-9 && (fb - 1.0).abs() < 1e-6,
            "face point {:?} (receiver {:?}): analytic {fa}, sampled {fb}",
            surf.point,
            surf.receiver.x
        );
    }
    assert!(
        face > 1000 && near > 50,
        "{face} face receivers, {near} near the crease"
    );
}
