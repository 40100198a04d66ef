//! The cases. Each function states the right answer and the tolerance of every comparison.
//!
//! Common setting unless said otherwise: a light on the world z axis, centred on the
//! origin, whose frame (frame.rs) is then the world scaled by a power of two, so that the
//! receivers' distances to the light are exact and the stated answers are exact numbers.
//!
//! The cases live by family: `light` (1 to 6), `occluders` (7 to 14) and `scenes` (15 to
//! 19); this module holds the list and the helpers they share (the exact comparisons
//! with the brute-force clipper and with Embree sampling).

use glam::DVec3;

use super::reference::{integrand_max, jumps, sampled_bound};
use super::{Case, Checker};
use crate::embree;
use crate::light::{Emission, Kernel, LinearLight};
use crate::rob::{Rob, RobOptions};
use crate::scene::Sampling;
use crate::shadows::{sampled, Receiver};
use crate::visibility::{Brute, Occluders, QueryCounters};

mod light;
mod occluders;
mod scenes;

use light::{
    invalid_lights, light_crossing_the_horizon, receiver_near_the_light_line,
    receiver_on_the_light_segment, receiver_on_the_line_extension, very_long_and_very_short_lights,
};
use occluders::{
    deep_stacks, degenerate_triangles, grazing_occluder, occluder_in_contact_with_the_receiver,
    polygon_crossing_theta_zero, polygon_edge_on_to_the_light, polygon_pierced_by_light_line,
    polygon_touching_or_pierced_by_the_light,
};
use scenes::{
    bad_input_files, buffer_resolutions, light_inside_a_closed_mesh,
    receivers_on_sector_and_band_boundaries, translation_and_scale,
};

/// `Case`s from `number => function`: a case's name is its function's.
macro_rules! cases {
    ($($number:literal => $run:ident),* $(,)?) => {
        [$(Case { number: $number, name: stringify!($run), run: $run }),*]
    };
}

/// The list, in order: each case's number and its function, whose name is the case's (and
/// whose comment states the case).
pub const CASES: &[Case] = &cases![
    1 => receiver_near_the_light_line,
    2 => receiver_on_the_line_extension,
    3 => receiver_on_the_light_segment,
    4 => light_crossing_the_horizon,
    5 => very_long_and_very_short_lights,
    6 => invalid_lights,
    7 => polygon_pierced_by_light_line,
    8 => polygon_edge_on_to_the_light,
    9 => polygon_crossing_theta_zero,
    10 => polygon_touching_or_pierced_by_the_light,
    11 => occluder_in_contact_with_the_receiver,
    12 => grazing_occluder,
    13 => deep_stacks,
    14 => degenerate_triangles,
    15 => translation_and_scale,
    16 => buffer_resolutions,
    17 => receivers_on_sector_and_band_boundaries,
    18 => light_inside_a_closed_mesh,
    19 => bad_input_files,
];

pub(super) const EMISSIONS: [Emission; 2] = [Emission::Isotropic, Emission::Tube];

/// Rob vs brute: both run the same exact clipper in f64 on the same triangles, the buffer
/// on trapezia cut from them; their endpoints differ by rounding of O(1) frame values
/// (~1e-15) amplified by the projection. 1e-9 of the light is the project's bound.
pub(super) const ROB_VS_BRUTE: f64 = 1e-9;

/// Samples for Embree comparisons: the bound of `sampled_bound` is ~1e-4 of E at 2^16.
pub(super) const N_SAMPLED: u32 = 1 << 16;

pub(super) fn v(x: f64, y: f64, z: f64) -> DVec3 {
    DVec3::new(x, y, z)
}

pub(super) fn z_light(z0: f64, z1: f64, emission: Emission) -> LinearLight {
    LinearLight::new(v(0.0, 0.0, z0), v(0.0, 0.0, z1), [1.0; 3], 1.0, emission).unwrap()
}

/// Triangles exactly representable in f32 (as Embree holds them).
pub(super) fn f32_tris(t: Vec<[DVec3; 3]>) -> Vec<[DVec3; 3]> {
    t.into_iter()
        .map(|t| t.map(|p| p.as_vec3().as_dvec3()))
        .collect()
}

/// An axis-aligned rectangle at height z as two triangles.
pub(super) fn rect_z(x0: f64, x1: f64, y0: f64, y1: f64, z: f64) -> [[DVec3; 3]; 2] {
    [
        [v(x0, y0, z), v(x1, y0, z), v(x1, y1, z)],
        [v(x0, y0, z), v(x1, y1, z), v(x0, y1, z)],
    ]
}

pub(super) fn visible(vs: &dyn crate::visibility::VisibleSet, x: DVec3) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    vs.visible(x, &mut out, &mut QueryCounters::default());
    out
}

pub(super) fn e_of(light: &LinearLight, x: DVec3, n: DVec3, vis: &[[f64; 2]]) -> f64 {
    light.intensity * Kernel::new(light, x, n).integral_over(vis)
}

/// Compares the buffer with the brute-force clipper at every receiver; returns the
/// buffer's visible sets.
pub(super) fn rob_vs_brute(
    chk: &mut Checker,
    what: &str,
    light: &LinearLight,
    occ: &Occluders,
    opts: &RobOptions,
    xs: &[DVec3],
) -> Vec<Vec<[f64; 2]>> {
    let rob = Rob::build(light, occ, opts);
    let brute = Brute::new(light, occ);
    xs.iter()
        .map(|&x| {
            let r = visible(&rob, x);
            let b = visible(&brute, x);
            chk.intervals(
                &format!("{what}: rob vs brute at {x}"),
                &r,
                &b,
                ROB_VS_BRUTE,
            );
            r
        })
        .collect()
}

/// Compares analytic irradiance with Embree stratified sampling at N_SAMPLED, relative
/// to the unoccluded irradiance, within `sampled_bound`.
pub(super) fn vs_sampled(
    chk: &mut Checker,
    what: &str,
    light: &LinearLight,
    tris: &[[DVec3; 3]],
    recv: &[(DVec3, DVec3)],
    vis: &[Vec<[f64; 2]>],
) {
    let device = embree::Device::new().expect("embree device");
    let mut b = device.scene_builder().expect("embree scene");
    let mut pos: Vec<[f32; 3]> = tris
        .iter()
        .flat_map(|t| t.map(|p| p.as_vec3().to_array()))
        .collect();
    let mut idx: Vec<[u32; 3]> = (0..tris.len() as u32)
        .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
        .collect();
    if idx.is_empty() {
        // Embree needs a triangle: one far behind everything.
        pos = vec![
            [1e4, 1e4, -1e4],
            [1e4 + 1.0, 1e4, -1e4],
            [1e4, 1e4 + 1.0, -1e4],
        ];
        idx = vec![[0, 1, 2]];
    }
    b.add_triangles(&pos, &idx).expect("embree triangles");
    let scene = b.commit().expect("embree commit");
    let receivers: Vec<Receiver> = recv
        .iter()
        .enumerate()
        .map(|(i, &(x, n))| Receiver::free(x, n, i as u64))
        .collect();
    let lights = [light.clone()];
    let res = sampled::irradiance(
        &scene,
        DVec3::ZERO,
        &lights,
        &receivers,
        N_SAMPLED,
        Sampling::Stratified,
    );
    for (i, &(x, n)) in recv.iter().enumerate() {
        let e0 = e_of(light, x, n, &[[0.0, 1.0]]);
        if !(e0 > 0.0) {
            continue;
        }
        let ea = e_of(light, x, n, &vis[i]);
        let bound = sampled_bound(
            integrand_max(light, x, n),
            light.length(),
            N_SAMPLED,
            jumps(&vis[i]),
        );
        let en = res.irradiance[i];
        chk.finite(what, en);
        chk.rel(
            &format!("{what}: analytic vs Embree N={N_SAMPLED} at {x}"),
            ea,
            en,
            e0,
            bound / e0,
        );
    }
}
