//! The light and its receivers (cases 1 to 6): receivers near, on and beyond the light's
//! line, a light crossing a receiver's horizon, extreme lengths, and lights that are refused.

use std::f64::consts::TAU;

use glam::DVec3;

use super::{e_of, rect_z, rob_vs_brute, v, visible, vs_sampled, z_light, EMISSIONS};
use crate::lab::stability::Checker;
use crate::light::reference::irradiance;
use crate::light::{Emission, LightError, LinearLight};
use crate::rob::{Rob, RobOptions};
use crate::scene;
use crate::visibility::Occluders;

/// h/L from 1 to 1e-12 (twelve decades): the closed forms against the quadrature of
/// `light::reference`, and (isotropic, symmetric) against `L / (h sqrt(h^2 + L^2/4))`.
pub(super) fn receiver_near_the_light_line(chk: &mut Checker) {
    let far = Occluders::from_triangles(vec![[
        v(5.0, 5.0, -3.0),
        v(6.0, 5.0, -3.0),
        v(5.0, 6.0, -3.0),
    ]]);
    let normals = [
        v(-1.0, 0.0, 0.0),
        v(-1.0, 0.0, 0.3).normalize(),
        v(-1.0, 0.2, -0.5).normalize(),
    ];
    for em in EMISSIONS {
        let l = z_light(-0.5, 0.5, em);
        let rob = Rob::build(&l, &far, &RobOptions::default());
        for k in 0..=12 {
            for m in [1.0, 3.7] {
                let h = m * 10f64.powi(-k);
                for z in [0.0, 0.25, -0.49] {
                    let x = v(h, 0.0, z);
                    let vis = visible(&rob, x);
                    chk.intervals("unoccluded", &vis, &[[0.0, 1.0]], 0.0);
                    for n in normals {
                        let e = e_of(&l, x, n, &vis);
                        let want = irradiance(&l, x, n, &[[0.0, 1.0]]);
                        // Closed forms: sums of non-negative terms, ~30 flops (<1e-14);
                        // quadrature: positive terms, ~1e-15. 1e-12 leaves margin.
                        chk.rel(&format!("{em:?} h={h:e} z={z} n={n}"), e, want, want, 1e-12);
                    }
                    if em == Emission::Isotropic && z == 0.0 {
                        let e = e_of(&l, x, normals[0], &vis);
                        let want = 1.0 / (h * (h * h + 0.25).sqrt());
                        // Exact symmetric form, a few roundings: 1e-14.
                        chk.rel(&format!("symmetric h={h:e}"), e, want, want, 1e-14);
                    }
                }
            }
        }
    }
}

/// h = 0 exactly, beyond either end at distance d from 1e-12 to 1e6: isotropic
/// `1/d - 1/(d + L) = L / (d (d + L))`, tube 0 (a tube emits nothing along its axis);
/// an occluder crossing the axis between receiver and light hides everything, one beyond
/// the receiver nothing.
pub(super) fn receiver_on_the_line_extension(chk: &mut Checker) {
    for em in EMISSIONS {
        let l = z_light(-0.5, 0.5, em);
        for k in -12..=6 {
            for side in [1.0, -1.0] {
                let x = v(0.0, 0.0, side * (0.5 + 10f64.powi(k)));
                let d = x.z.abs() - 0.5; // exact (Sterbenz)
                let n = v(0.0, 0.0, -side);
                let want = match em {
                    Emission::Isotropic => 1.0 / (d * (d + 1.0)),
                    Emission::Tube => 0.0,
                };
                let zc_between = side * (0.5 + 0.5 * d);
                let zc_beyond = side * (0.5 + 2.0 * d);
                for (zc, hides) in [(zc_between, true), (zc_beyond, false)] {
                    let tri = [v(1.0, 0.0, zc), v(-1.0, 1.0, zc), v(-1.0, -1.0, zc)];
                    let occ = Occluders::from_triangles(vec![tri]);
                    let vis = rob_vs_brute(chk, "end-on", &l, &occ, &RobOptions::default(), &[x]);
                    let e = e_of(&l, x, n, &vis[0]);
                    let w = if hides { 0.0 } else { want };
                    // A few roundings of exact inputs: 1e-13.
                    chk.rel(
                        &format!("{em:?} end-on d={d:e} hides={hides}"),
                        e,
                        w,
                        want.max(f64::MIN_POSITIVE),
                        1e-13,
                    );
                }
            }
        }
    }
}

/// On the segment (ends included): irradiance 0 by convention, finite. Approaching it,
/// h from 1e-13 down to the smallest subnormal: finite and non-negative, and where 2/h is
/// representable, equal to the quadrature.
pub(super) fn receiver_on_the_light_segment(chk: &mut Checker) {
    let far = Occluders::from_triangles(vec![[
        v(5.0, 5.0, -3.0),
        v(6.0, 5.0, -3.0),
        v(5.0, 6.0, -3.0),
    ]]);
    for em in EMISSIONS {
        let l = z_light(-0.5, 0.5, em);
        let rob = Rob::build(&l, &far, &RobOptions::default());
        for z in [-0.5, -0.25, 0.0, 0.3, 0.5] {
            for n in [v(1.0, 0.0, 0.0), v(0.0, 0.0, 1.0), v(0.6, 0.0, 0.8)] {
                let x = v(0.0, 0.0, z);
                let vis = visible(&rob, x);
                let e = e_of(&l, x, n, &vis);
                chk.ok(
                    &format!("{em:?} on the light z={z}: E = {e}, expected 0"),
                    e == 0.0,
                );
            }
        }
        let mut h = 1e-13;
        while h > 0.0 {
            let x = v(h, 0.0, 0.1);
            let n = v(-1.0, 0.0, 0.0);
            let vis = visible(&rob, x);
            let e = e_of(&l, x, n, &vis);
            if chk.finite(&format!("{em:?} h={h:e}"), e) {
                chk.ok(&format!("{em:?} h={h:e}: E = {e} >= 0"), e >= 0.0);
                if h > 1e-300 {
                    // The tube profile counts h < 2^-300 of the light as on the line (0).
                    let on_line = em == Emission::Tube && h < crate::light::TUBE_H_MIN * 0.6;
                    let want = if on_line {
                        0.0
                    } else {
                        irradiance(&l, x, n, &[[0.0, 1.0]])
                    };
                    chk.rel(
                        &format!("{em:?} h={h:e}"),
                        e,
                        want,
                        want.max(f64::MIN_POSITIVE),
                        1e-12,
                    );
                }
            }
            h *= 1e-7;
            if h < 1e-320 && h > 0.0 {
                chk.finite("subnormal", e_of(&l, v(5e-324, 0.0, 0.1), n, &[[0.0, 1.0]]));
                break;
            }
        }
    }
}

/// Light crossing the receiver's tangent plane: the closed forms `1 - 1/sqrt(10)`
/// (isotropic) and `9/20` (tube) for a unit-distance vertical light from z = -1 to 3 over a
/// floor point; a sweep of tilted normals against the quadrature and Embree; and a light in
/// the plane (irradiance 0).
pub(super) fn light_crossing_the_horizon(chk: &mut Checker) {
    for em in EMISSIONS {
        let l = LinearLight::new(v(1.0, 0.0, -1.0), v(1.0, 0.0, 3.0), [1.0; 3], 1.0, em).unwrap();
        let x = v(0.0, 0.0, 0.0);
        let n = v(0.0, 0.0, 1.0);
        let want = match em {
            Emission::Isotropic => 1.0 - 1.0 / 10f64.sqrt(),
            Emission::Tube => 0.45,
        };
        let e = e_of(&l, x, n, &[[0.0, 1.0]]);
        chk.rel(&format!("{em:?} exact horizon"), e, want, want, 1e-14);
        let mut recv = Vec::new();
        for i in 0..24 {
            let a = i as f64 / 24.0 * TAU;
            let tilt = 0.05 + 1.4 * (i as f64 / 24.0);
            let n = v(tilt.sin() * a.cos(), tilt.sin() * a.sin(), tilt.cos());
            let x = v(0.3 * a.sin(), 0.5 * a.cos(), 0.1 * i as f64 - 1.0);
            let e = e_of(&l, x, n, &[[0.0, 1.0]]);
            let want = irradiance(&l, x, n, &[[0.0, 1.0]]);
            // Closed form vs quadrature (see `receiver_near_the_light_line`): 1e-12 of the unclipped value.
            let e0 = irradiance(
                &l,
                x,
                DVec3::new(1.0 - x.x, -x.y, 0.0).normalize(),
                &[[0.0, 1.0]],
            );
            chk.rel(&format!("{em:?} tilted {i}"), e, want, e0, 1e-12);
            recv.push((x, n));
        }
        let vis = vec![vec![[0.0, 1.0]]; recv.len()];
        vs_sampled(chk, &format!("{em:?} horizon"), &l, &[], &recv, &vis);
        // Lying in the tangent plane z = 0, and just below it.
        for z in [0.0, -1e-300, -1e-9] {
            let l = LinearLight::new(v(-1.0, 2.0, z), v(1.0, 2.0, z), [1.0; 3], 1.0, em).unwrap();
            let e = e_of(&l, x, n, &[[0.0, 1.0]]);
            chk.ok(
                &format!("{em:?} light in/below the plane z={z}: E = {e}"),
                e == 0.0,
            );
        }
    }
}

/// L/h = 1e6 (the infinite-line limit, symmetric closed form and quadrature, and an
/// occluder against brute force), and L/h = 1e-6: the point light's hard shadow and its
/// irradiance `I0 L cos / d^2` (tube: times sin alpha), to O((L/d)^2) = 1e-13.
pub(super) fn very_long_and_very_short_lights(chk: &mut Checker) {
    for em in EMISSIONS {
        let l = z_light(-5e5, 5e5, em);
        for z in [0.0, 1e3, 4.9e5] {
            let x = v(1.0, 0.0, z);
            let n = v(-1.0, 0.0, 0.0);
            let e = e_of(&l, x, n, &[[0.0, 1.0]]);
            let want = irradiance(&l, x, n, &[[0.0, 1.0]]);
            chk.rel(&format!("{em:?} long z={z}"), e, want, want, 1e-12);
            if em == Emission::Isotropic && z == 0.0 {
                let exact = 1e6 / (1.0 * (1.0 + 0.25e12f64).sqrt());
                chk.rel("long symmetric", e, exact, exact, 1e-14);
            }
        }
        let occ = Occluders::from_triangles(vec![[
            v(0.5, -1.0, -10.0),
            v(0.5, 1.0, -10.0),
            v(0.5, 0.0, 30.0),
        ]]);
        let xs: Vec<DVec3> = (0..20)
            .map(|i| v(1.0, 0.01 * i as f64 - 0.1, 3.0 * i as f64))
            .collect();
        rob_vs_brute(chk, "long light", &l, &occ, &RobOptions::default(), &xs);

        // Short: 1e-6 long at height 2 above a floor, a unit square occluder at height 1.
        let l = z_light(2.0 - 5e-7, 2.0 + 5e-7, em);
        let tris: Vec<_> = rect_z(-0.5, 0.5, -0.5, 0.5, 1.0).into();
        let occ = Occluders::from_triangles(tris);
        let rob = Rob::build(&l, &occ, &RobOptions::default());
        let n = v(0.0, 0.0, 1.0);
        for i in 0..31 {
            for j in 0..31 {
                let (px, py) = (-1.5 + 0.1 * i as f64, -1.5 + 0.1 * j as f64);
                // The penumbra is ~1e-6 wide around |x| = 1 or |y| = 1: stay 1e-3 away.
                if (px.abs() - 1.0).abs() < 1e-3 || (py.abs() - 1.0).abs() < 1e-3 {
                    continue;
                }
                let x = v(px, py, 0.0);
                let vis = visible(&rob, x);
                let frac: f64 = vis.iter().map(|iv| iv[1] - iv[0]).sum();
                let lit = !(px.abs() < 1.0 && py.abs() < 1.0);
                chk.ok(
                    &format!("short light hard shadow at {x}: fraction {frac}"),
                    frac == if lit { 1.0 } else { 0.0 },
                );
                let d2 = px * px + py * py + 4.0;
                let d = d2.sqrt();
                let f = match em {
                    Emission::Isotropic => 1.0,
                    Emission::Tube => (px * px + py * py).sqrt() / d,
                };
                let point = if lit { 1e-6 * f * (2.0 / d) / d2 } else { 0.0 };
                let e = e_of(&l, x, n, &vis);
                let scale = 1e-6 * f * (2.0 / d) / d2;
                if scale > 0.0 {
                    // O((L/d)^2) ~ 6e-14 plus rounding of the difference: 1e-9 is generous.
                    chk.rel(
                        &format!("{em:?} point-light limit at {x}"),
                        e,
                        point,
                        scale,
                        1e-9,
                    );
                }
            }
        }
    }
}

/// Zero-length, a == b, too short for an axis, non-finite: refused with an error that
/// names what is wrong; through the loader, the message also names the light.
pub(super) fn invalid_lights(chk: &mut Checker) {
    let p = v(1.0, 2.0, 3.0);
    let e = Emission::Isotropic;
    let nan = f64::NAN;
    let bad: [(DVec3, DVec3, f64); 6] = [
        (p, p, 1.0),
        (v(1e6, 0.0, 0.0), v(1e6 + 1e-10, 0.0, 0.0), 1.0),
        (p, v(nan, 0.0, 0.0), 1.0),
        (p, v(0.0, f64::INFINITY, 0.0), 1.0),
        (p, DVec3::ZERO, nan),
        (p, DVec3::ZERO, f64::NEG_INFINITY),
    ];
    for (a, b, i) in bad {
        let r = LinearLight::new(a, b, [1.0; 3], i, e);
        chk.ok(&format!("light {a} {b} {i} refused"), r.is_err());
    }
    chk.ok(
        "a == b is ZeroLength",
        matches!(
            LinearLight::new(p, p, [1.0; 3], 1.0, e),
            Err(LightError::ZeroLength { .. })
        ),
    );
    for (a, b, what) in [
        ("[0, 0, 3]", "[0, 0, 3]", "zero length"),
        ("[0, 0, nan]", "[0, 0, 3]", "non-finite"),
        ("[0, 0, 3]", "[inf, 0, 3]", "non-finite"),
    ] {
        let text = format!(
            "[camera]\neye = [0, -5, 1]\nlook_at = [0, 0, 0]\nwidth = 8\nheight = 8\n\
             [[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\n[[light]]\na = {a}\nb = {b}\n\
             [[mesh]]\ngenerator = \"plane\"\n"
        );
        let r = scene::load_str(
            &text,
            std::path::Path::new("."),
            std::path::Path::new("bad-light.toml"),
        );
        let msg = r.err().map(|e| e.to_string()).unwrap_or_default();
        chk.ok(
            &format!("loader names light 2 ({what}): `{msg}`"),
            msg.starts_with("bad-light.toml:") && msg.contains("light 2") && msg.contains(what),
        );
    }
}
