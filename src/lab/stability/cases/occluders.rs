//! Occluders in awkward places (cases 7 to 14): polygons pierced by the light's line, edge-on
//! to it, across its frame's theta = 0, touching it or the receiver, grazing, stacked deep,
//! and degenerate triangles.

use std::f64::consts::PI;

use glam::DVec3;

use super::{
    e_of, f32_tris, rect_z, rob_vs_brute, v, visible, vs_sampled, z_light, EMISSIONS, ROB_VS_BRUTE,
};
use crate::lab::stability::Checker;
use crate::light::reference::irradiance;
use crate::light::{Emission, LinearLight};
use crate::rob::{Rob, RobOptions};
use crate::scene;
use crate::visibility::{Brute, Occluders, QueryCounters};

/// The floor-and-plates setting of `polygon_pierced_by_light_line` and
/// `polygon_touching_or_pierced_by_the_light`: receivers on a floor grid at height
/// `eps` with normal +z.
fn floor_grid(half: f64, k: usize, eps: f64) -> Vec<(DVec3, DVec3)> {
    let mut r = Vec::new();
    for i in 0..k {
        for j in 0..k {
            let x = -half + 2.0 * half * (i as f64 + 0.5) / k as f64;
            let y = -half + 2.0 * half * (j as f64 + 0.5) / k as f64;
            r.push((v(x, y, eps), v(0.0, 0.0, 1.0)));
        }
    }
    r
}

/// A vertical light over a floor, which its line pierces; a square plate pierced on
/// its diagonal (a shared edge) and a triangle pierced at a vertex, between light and
/// floor. Against brute force and Embree; on-axis receivers below see nothing.
pub(super) fn polygon_pierced_by_light_line(chk: &mut Checker) {
    for em in EMISSIONS {
        let l = z_light(1.0, 2.0, em);
        let mut tris: Vec<[DVec3; 3]> = Vec::new();
        tris.extend(rect_z(-3.0, 3.0, -3.0, 3.0, 0.0));
        tris.extend(rect_z(-0.25, 0.25, -0.25, 0.25, 0.5));
        // (Its second vertex is kept off the grid's light planes: a receiver whose light
        // plane contains an edge sees that edge hide a whole interval analytically, while
        // Embree's rays along the edge may miss it; a set of measure zero.)
        tris.push([v(0.0, 0.0, 0.75), v(0.3, 0.123, 0.8), v(0.1, 0.35, 0.7)]);
        let tris = f32_tris(tris);
        let occ = Occluders::from_triangles(tris.clone());
        let recv = floor_grid(1.2, 12, 1e-5);
        let xs: Vec<DVec3> = recv.iter().map(|r| r.0).collect();
        let vis = rob_vs_brute(chk, "pierced", &l, &occ, &RobOptions::default(), &xs);
        vs_sampled(chk, &format!("{em:?} pierced"), &l, &tris, &recv, &vis);
        for z in [1e-5, 0.3, 0.6] {
            let x = v(0.0, 0.0, z);
            let vi = visible(&Rob::build(&l, &occ, &RobOptions::default()), x);
            chk.ok(
                &format!("on the axis below the plate at z={z}: {vi:?} expected empty"),
                vi.is_empty(),
            );
        }
    }
}

/// Triangles in planes that contain the axis cast no shadow (convention): off their
/// plane that is also the exact answer; in their plane Embree agrees (its rays in a
/// triangle's plane miss).
pub(super) fn polygon_edge_on_to_the_light(chk: &mut Checker) {
    for em in EMISSIONS {
        let l = z_light(-1.0, 1.0, em);
        let c = (PI / 6.0).cos() as f32 as f64;
        let s = (PI / 6.0).sin() as f32 as f64;
        let tris = vec![
            [v(0.5, 0.0, -0.5), v(1.5, 0.0, 0.5), v(0.5, 0.0, 1.0)],
            // Off the axis: an edge-on triangle containing part of the light would hold light
            // points themselves, which Embree's rays ending there count as hit.
            [
                v(0.5 * c, 0.5 * s, -0.2),
                v(2.0 * c, 2.0 * s, 0.4),
                v(c, s, 0.8),
            ],
        ];
        let occ = Occluders::from_triangles(tris.clone());
        let rob = Rob::build(&l, &occ, &RobOptions::default());
        chk.ok(
            &format!("edge-on count {} expected 2", rob.stats().edge_on),
            rob.stats().edge_on == 2,
        );
        let mut recv = Vec::new();
        for i in 0..16 {
            let z = -1.5 + 0.2 * i as f64;
            // In the plane y = 0 behind the first triangle, and off it.
            recv.push((v(3.0, 0.0, z), v(-1.0, 0.0, 0.0)));
            recv.push((v(3.0, 0.01 * (i as f64 + 1.0), z), v(-1.0, 0.0, 0.0)));
        }
        let xs: Vec<DVec3> = recv.iter().map(|r| r.0).collect();
        let vis = rob_vs_brute(chk, "edge-on", &l, &occ, &RobOptions::default(), &xs);
        for (i, vi) in vis.iter().enumerate() {
            chk.intervals(&format!("edge-on unoccluded {i}"), vi, &[[0.0, 1.0]], 0.0);
        }
        vs_sampled(chk, &format!("{em:?} edge-on"), &l, &tris, &recv, &vis);
    }
}

/// Triangles crossing theta = 0 and with a vertex exactly at theta = 0 or 2 pi;
/// receivers at theta = 0, -0, +-1e-300, +-1e-15, +-1e-8, +-0.1, at 1, 7 and 720 sectors.
pub(super) fn polygon_crossing_theta_zero(chk: &mut Checker) {
    let tris = f32_tris(vec![
        [v(1.0, -0.3, 0.2), v(1.0, 0.3, 0.2), v(1.2, 0.0, 0.6)],
        [v(1.0, 0.0, -0.3), v(0.5, 0.8, 0.3), v(0.2, 0.6, -0.4)],
        [v(1.0, 0.0, 0.5), v(0.6, -0.7, 0.7), v(0.3, -0.5, 0.1)],
        [v(1.1, -1e-30, -0.6), v(0.7, -0.6, -0.5), v(0.9, -0.2, -0.9)],
    ]);
    let occ = Occluders::from_triangles(tris.clone());
    for em in EMISSIONS {
        let l = z_light(-1.0, 1.0, em);
        let mut xs = Vec::new();
        for y in [
            0.0, -0.0, 1e-300, -1e-300, 1e-15, -1e-15, 1e-8, -1e-8, 0.1, -0.1,
        ] {
            for k in 0..9 {
                xs.push(v(2.0, y, -1.2 + 0.3 * k as f64));
            }
        }
        for n in [1, 7, 720] {
            let opts = RobOptions {
                sectors: n,
                bands: 50,
                ..Default::default()
            };
            rob_vs_brute(chk, &format!("theta 0, {n} sectors"), &l, &occ, &opts, &xs);
        }
        let recv: Vec<(DVec3, DVec3)> = xs
            .iter()
            .step_by(3)
            .map(|&x| (x, v(-1.0, 0.0, 0.0)))
            .collect();
        let rx: Vec<DVec3> = recv.iter().map(|r| r.0).collect();
        let vis = rob_vs_brute(chk, "theta 0", &l, &occ, &RobOptions::default(), &rx);
        vs_sampled(chk, &format!("{em:?} theta 0"), &l, &tris, &recv, &vis);
    }
}

/// A triangle with a vertex on the light segment, and a large plate that the segment
/// passes through at its middle (through the plate's diagonal): receivers above see
/// exactly the upper half, whose irradiance is `[(z - z0) / (d r)]` from 0 to 1.
pub(super) fn polygon_touching_or_pierced_by_the_light(chk: &mut Checker) {
    for em in EMISSIONS {
        let l = z_light(-1.0, 1.0, em);
        let tris = f32_tris(vec![[
            v(0.0, 0.0, 0.3),
            v(1.0, 0.2, 0.5),
            v(1.0, -0.2, 0.8),
        ]]);
        let occ = Occluders::from_triangles(tris.clone());
        let mut recv = Vec::new();
        for i in 0..24 {
            let a = 0.4 * (i as f64 / 24.0 - 0.5);
            recv.push((
                v(2.0 * a.cos(), 2.0 * a.sin(), -0.5 + 0.1 * i as f64),
                v(-a.cos(), -a.sin(), 0.0),
            ));
        }
        let xs: Vec<DVec3> = recv.iter().map(|r| r.0).collect();
        let vis = rob_vs_brute(
            chk,
            "vertex on the light",
            &l,
            &occ,
            &RobOptions::default(),
            &xs,
        );
        vs_sampled(
            chk,
            &format!("{em:?} vertex on the light"),
            &l,
            &tris,
            &recv,
            &vis,
        );

        let plate: Vec<_> = rect_z(-10.0, 10.0, -10.0, 10.0, 0.0).into();
        let occ = Occluders::from_triangles(plate);
        let rob = Rob::build(&l, &occ, &RobOptions::default());
        for (dist, z0) in [(0.5, 0.5), (2.0, 0.1), (1e-3, 1.5), (0.0, 1.5), (3.0, 7.0)] {
            let x = v(dist, 0.0, z0);
            let vi = visible(&rob, x);
            // The plate at z = 0 is exact; the projection of its section is too: 1e-15.
            chk.intervals(
                &format!("upper half at d={dist} z0={z0}"),
                &vi,
                &[[0.5, 1.0]],
                1e-15,
            );
            if dist > 0.0 {
                let n = v(-1.0, 0.0, 0.0);
                let e = e_of(&l, x, n, &vi);
                let want = irradiance(&l, x, n, &[[0.5, 1.0]]);
                // Closed form vs quadrature (`receiver_near_the_light_line`'s argument): 1e-12.
                chk.rel(
                    &format!("{em:?} upper half d={dist} z0={z0}"),
                    e,
                    want,
                    want,
                    1e-12,
                );
            }
        }
    }
}

/// A closed box standing on a tessellated floor; receivers on the floor right against
/// the box, on its top and on its sides, all moved off their surface by 1e-5 of the scene
/// size: the floor must not shadow them (no acne), so the answer is the box alone.
pub(super) fn occluder_in_contact_with_the_receiver(chk: &mut Checker) {
    let mut floor = Vec::new();
    for i in 0..16 {
        for j in 0..16 {
            let (x0, y0) = (-2.0 + 0.25 * i as f64, -2.0 + 0.25 * j as f64);
            floor.extend(rect_z(x0, x0 + 0.25, y0, y0 + 0.25, 0.0));
        }
    }
    let bx = scene::generators::generate(
        "box",
        &toml::from_str("min = [-0.25, -0.25, 0.0]\nmax = [0.25, 0.25, 0.5]").unwrap(),
    )
    .unwrap();
    let box_tris: Vec<[DVec3; 3]> = (0..bx.triangle_count())
        .map(|i| {
            bx.triangle(i)
                .map(|p| v(p[0] as f64, p[1] as f64, p[2] as f64))
        })
        .collect();
    let all: Vec<[DVec3; 3]> = f32_tris(floor.into_iter().chain(box_tris.clone()).collect());
    let eps = 1e-5 * 4.0 * 2f64.sqrt();
    for em in EMISSIONS {
        let l = LinearLight::new(v(-0.5, -0.3, 2.0), v(0.6, 0.4, 2.2), [1.0; 3], 1.0, em).unwrap();
        let mut recv = Vec::new();
        for k in 0..20 {
            let t = -0.3 + 0.03 * k as f64;
            recv.push((v(0.25 + 1e-4, t, eps), v(0.0, 0.0, 1.0)));
            recv.push((v(t, -0.25 - 1e-4, eps), v(0.0, 0.0, 1.0)));
            recv.push((v(t * 0.8, 0.2, 0.5 + eps), v(0.0, 0.0, 1.0)));
            recv.push((v(0.25 + eps, t * 0.8, 0.25), v(1.0, 0.0, 0.0)));
            recv.push((v(-1.0 + 0.1 * k as f64, 1.0, eps), v(0.0, 0.0, 1.0)));
        }
        let occ = Occluders::from_triangles(all.clone());
        let box_only = Brute::new(&l, &Occluders::from_triangles(f32_tris(box_tris.clone())));
        let rob = Rob::build(&l, &occ, &RobOptions::default());
        let mut vis = Vec::new();
        for &(x, _) in &recv {
            let r = visible(&rob, x);
            let b = visible(&box_only, x);
            chk.intervals(&format!("no acne at {x}"), &r, &b, ROB_VS_BRUTE);
            vis.push(r);
        }
        vs_sampled(chk, &format!("{em:?} contact"), &l, &all, &recv, &vis);
    }
}

/// Grazing. (a) A rectangle whose plane makes an angle eps (1e-1 .. 1e-300) with the
/// receiver's light plane: its section is the segment x = 0.5, z in [-0.2, 0.1], hiding
/// `2 z - z_P` exactly. (b) A receiver a depth delta below a horizontal occluder whose edge
/// is delta/1.5 away: the light above `t_c = delta / w - 2 - delta` (w = 1 - x_e) is hidden.
pub(super) fn grazing_occluder(chk: &mut Checker) {
    let l = z_light(-1.0, 1.0, Emission::Isotropic);
    let mut k = -1;
    while k >= -300 {
        let e = 10f64.powi(k);
        let tris = vec![
            [
                v(0.4, -0.1 * e, -0.2),
                v(0.6, 0.1 * e, -0.2),
                v(0.6, 0.1 * e, 0.1),
            ],
            [
                v(0.4, -0.1 * e, -0.2),
                v(0.6, 0.1 * e, 0.1),
                v(0.4, -0.1 * e, 0.1),
            ],
        ];
        let occ = Occluders::from_triangles(tris);
        for zp in [0.0, 0.3] {
            let x = v(1.0, 0.0, zp);
            let vis = rob_vs_brute(
                chk,
                &format!("grazing eps={e:e}"),
                &l,
                &occ,
                &RobOptions::default(),
                &[x],
            );
            let (lo, hi) = (2.0 * -0.2 - zp, 2.0 * 0.1 - zp);
            let want = [[0.0, 0.5 * (lo + 1.0)], [0.5 * (hi + 1.0), 1.0]];
            // The section point x = 0.5 comes from t = 0.5 on an edge of length 0.2: a few
            // ulps (1e-16); the projection doubles it. 1e-14 of the light.
            chk.intervals(&format!("grazing eps={e:e} zp={zp}"), &vis[0], &want, 1e-14);
        }
        k -= if k > -20 { 1 } else { 40 };
    }
    for k in 1..=12 {
        let delta_req = 10f64.powi(-k);
        let x = v(1.0, 0.0, -2.0 - delta_req);
        let delta = -2.0 - x.z; // exact
        let x_e = 1.0 - delta / 1.5;
        let w = 1.0 - x_e; // exact
        let t_c = delta / w - 2.0 - delta;
        let occ = Occluders::from_triangles(rect_z(x_e, 10.0, -10.0, 10.0, -2.0).into());
        let vis = rob_vs_brute(
            chk,
            &format!("under an edge delta={delta:e}"),
            &l,
            &occ,
            &RobOptions::default(),
            &[x],
        );
        let want = [[0.0, 0.5 * (t_c + 1.0)]];
        // Ill-conditioned by 1/delta: the crossing point's rounding (a few ulps of 1) moves
        // t_c by ~(1.5^2 / delta) ulps; 64 ulps / delta.
        chk.intervals(
            &format!("under an edge delta={delta:e}"),
            &vis[0],
            &want,
            64.0 * f64::EPSILON / delta,
        );
    }
}

/// 4000 plates stacked over one receiver (each hides all: E = 0, and the early exit
/// stops the query after a handful of spans), and 2000 overlapping slats whose union hides
/// exactly the first half of the light.
pub(super) fn deep_stacks(chk: &mut Checker) {
    let l = LinearLight::new(
        v(-0.5, 0.0, 10.0),
        v(0.5, 0.0, 10.0),
        [1.0; 3],
        1.0,
        Emission::Isotropic,
    )
    .unwrap();
    let x = v(0.0, 0.0, 0.0);
    let n = v(0.0, 0.0, 1.0);
    let mut tris = Vec::new();
    for k in 0..4000 {
        tris.extend(rect_z(-2.0, 2.0, -2.0, 2.0, 1.0 + 0.002 * k as f64));
    }
    let rob = Rob::build(&l, &Occluders::from_triangles(tris), &RobOptions::default());
    let mut c = QueryCounters::default();
    let mut vis = Vec::new();
    rob.visible(x, &mut vis, &mut c);
    chk.ok(
        &format!("stack hides all: {vis:?}"),
        vis.is_empty() && e_of(&l, x, n, &vis) == 0.0,
    );
    chk.ok(
        &format!("early exit: {} spans tested of 8000 triangles", c.tested),
        c.tested <= 16,
    );
    let mut tris = Vec::new();
    for k in 0..2000 {
        let z = 1.0 + 0.004 * k as f64;
        let s_lo = 0.5 * k as f64 / 2000.0;
        let s_hi = (0.5 * (k as f64 + 1.5) / 2000.0).min(0.5);
        let (x0, x1) = (
            (-0.5 + s_lo - if k == 0 { 0.1 } else { 0.0 }) * z / 10.0,
            (-0.5 + s_hi) * z / 10.0,
        );
        tris.extend(rect_z(x0, x1, -1.0, 1.0, z));
    }
    let occ = Occluders::from_triangles(tris);
    let vis = rob_vs_brute(chk, "slats", &l, &occ, &RobOptions::default(), &[x]);
    // Slat ends are exact to a few ulps of O(1) values after projection: 1e-14.
    chk.intervals("slats hide the first half", &vis[0], &[[0.5, 1.0]], 1e-14);
    let e = e_of(&l, x, n, &vis[0]);
    let want = irradiance(&l, x, n, &[[0.5, 1.0]]);
    // Endpoint error 1e-14 of L times the integrand (~E/L): 1e-12 relative.
    chk.rel("slats irradiance", e, want, want, 1e-12);
}

/// Degenerate triangles (zero area, repeated, collinear, NaN, infinite) through the
/// loader: skipped, counted in one warning, and the remaining scene's shadows are those of
/// the scene without them. Given directly to the buffer (no loader): finite, and the same
/// visible sets as without them.
pub(super) fn degenerate_triangles(chk: &mut Checker) {
    let head = "[camera]\neye = [0, -5, 1]\nlook_at = [0, 0, 0]\nwidth = 8\nheight = 8\n\
                [[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\n[[mesh]]\ntriangles = [\n\
                [[-1, -1, 1], [1, -1, 1], [0, 1, 1]],\n";
    let bad = "[[0, 0, 0], [0, 0, 0], [1, 1, 1]],\n[[0, 0, 0], [1, 1, 1], [2, 2, 2]],\n\
               [[0, 0, nan], [1, 0, 0], [0, 1, 0]],\n[[0, 0, inf], [1, 0, 0], [0, 1, 0]],\n\
               [[1, 2, 3], [1, 2, 3], [1, 2, 3]],\n";
    let p = std::path::Path::new("degenerate.toml");
    let dot = std::path::Path::new(".");
    let with = scene::load::load_str_with_report(&format!("{head}{bad}]\n"), dot, p);
    let without = scene::load::load_str_with_report(&format!("{head}]\n"), dot, p);
    match (with, without) {
        (Ok((s1, rep)), Ok((s0, _))) => {
            chk.ok(
                &format!("5 skipped, got {}", rep.skipped_degenerate),
                rep.skipped_degenerate == 5,
            );
            let w: Vec<_> = rep
                .warnings
                .iter()
                .filter(|w| w.contains("degenerate"))
                .collect();
            chk.ok(
                &format!("one warning that counts them: {w:?}"),
                w.len() == 1 && w[0].contains("skipped 5"),
            );
            let (o1, o0) = (Occluders::from_scene(&s1), Occluders::from_scene(&s0));
            let r1 = Rob::build(&s1.lights[0], &o1, &RobOptions::default());
            let r0 = Rob::build(&s0.lights[0], &o0, &RobOptions::default());
            for k in 0..25 {
                let x = v(-1.2 + 0.1 * k as f64, 0.1, 0.0);
                chk.intervals(
                    "loader: same as without",
                    &visible(&r1, x),
                    &visible(&r0, x),
                    0.0,
                );
            }
        }
        (a, b) => chk.ok(
            &format!(
                "loads: {:?} {:?}",
                a.err().map(|e| e.to_string()),
                b.err().map(|e| e.to_string())
            ),
            false,
        ),
    }
    let good = [v(-1.0, -1.0, 1.0), v(1.0, -1.0, 1.0), v(0.0, 1.0, 1.0)];
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    let junk = vec![
        [v(0.0, 0.0, 0.0), v(0.0, 0.0, 0.0), v(1.0, 1.0, 1.0)],
        [v(0.0, 0.0, 0.0), v(1.0, 1.0, 1.0), v(2.0, 2.0, 2.0)],
        [v(nan, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0)],
        [v(0.0, inf, 0.0), v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0)],
        [v(-inf, 0.0, 1.0), v(inf, 0.0, 1.0), v(0.0, 1.0, 1.0)],
        [v(nan, nan, nan), v(nan, nan, nan), v(nan, nan, nan)],
        [v(0.0, 0.0, 1e308), v(1e308, 0.0, 0.0), v(0.0, -1e308, 0.0)],
    ];
    let l = LinearLight::new(
        v(-1.0, 0.0, 3.0),
        v(1.0, 0.0, 3.0),
        [1.0; 3],
        1.0,
        Emission::Isotropic,
    )
    .unwrap();
    let mut all = vec![good];
    all.extend(junk);
    let (oj, og) = (
        Occluders::from_triangles(all),
        Occluders::from_triangles(vec![good]),
    );
    for opts in [
        RobOptions::default(),
        RobOptions {
            sectors: 1,
            bands: 1,
            ..Default::default()
        },
    ] {
        let (rj, rg) = (Rob::build(&l, &oj, &opts), Rob::build(&l, &og, &opts));
        let bj = Brute::new(&l, &oj);
        for k in 0..25 {
            let x = v(-1.2 + 0.1 * k as f64, 0.1, 0.0);
            let g = visible(&rg, x);
            chk.intervals("direct junk: rob", &visible(&rj, x), &g, ROB_VS_BRUTE);
            chk.intervals("direct junk: brute", &visible(&bj, x), &g, ROB_VS_BRUTE);
        }
    }
}
