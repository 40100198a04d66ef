//! The case `translation_and_scale`: a shipped scene translated by 1e6 and scaled by 1e-6 and 1e6, in code and
//! through the loader's `transform`, renders to the same image within 1/255 (analytic
//! shadows), and the buffer's visible intervals agree within 1e-9 of the light.

use glam::DVec3;

use super::intervals::sym_diff;
use super::Checker;
use crate::render::{self, primary};
use crate::rob::{Rob, RobOptions};
use crate::scene::{self, Scene};
use crate::shadows::{Method, Selection, SelectionOptions};
use crate::visibility::{Occluders, QueryCounters};

/// The shipped teapot-grid scene (scenes/teapot-grid.toml).
pub const TEAPOT_GRID: &str = include_str!("../../../scenes/teapot-grid.toml");

/// `scene` mapped by `p -> k p + t`: the origin, lights and camera in f64, the
/// origin-relative f32 vertices scaled (exact for powers of two, rounded otherwise), the
/// intensity multiplied by k so that the irradiance, which scales as I0 / k, is unchanged.
pub fn transformed(s: &Scene, t: DVec3, k: f64) -> Scene {
    let mut o = s.clone();
    for m in &mut o.meshes {
        for p in &mut m.positions {
            *p = p.map(|c| (c as f64 * k) as f32);
        }
    }
    o.origin = s.origin * k + t;
    for l in &mut o.lights {
        l.a = l.a * k + t;
        l.b = l.b * k + t;
        l.intensity *= k;
        // The drawn lamp scales with the scene (its radiance I0 / (2 radius) is then kept).
        l.radius *= k;
    }
    o.camera.eye = s.camera.eye * k + t;
    o.camera.look_at = s.camera.look_at * k + t;
    o
}

/// The scene text with every mesh given `transform = { scale = k, translate = t }` (after
/// its own rotation) and the lights and camera moved to match: the transform done by the
/// loader.
pub fn transformed_text(text: &str, t: DVec3, k: f64) -> String {
    let mut doc: toml::Table = text.parse().expect("shipped scene parses");
    let map = |v: &mut toml::Value| {
        if let Some(a) = v.as_array_mut() {
            let p: Vec<f64> = a
                .iter()
                .map(|x| {
                    x.as_float()
                        .or(x.as_integer().map(|i| i as f64))
                        .unwrap_or(0.0)
                })
                .collect();
            let q = DVec3::new(p[0], p[1], p[2]) * k + t;
            *a = vec![q.x.into(), q.y.into(), q.z.into()];
        }
    };
    if let Some(cam) = doc.get_mut("camera").and_then(|c| c.as_table_mut()) {
        for key in ["eye", "look_at"] {
            if let Some(v) = cam.get_mut(key) {
                map(v);
            }
        }
    }
    for l in doc
        .get_mut("light")
        .and_then(|l| l.as_array_mut())
        .into_iter()
        .flatten()
    {
        if let Some(l) = l.as_table_mut() {
            for key in ["a", "b"] {
                if let Some(v) = l.get_mut(key) {
                    map(v);
                }
            }
            let i = l.get("intensity").and_then(|i| i.as_float()).unwrap_or(1.0);
            l.insert("intensity".into(), (i * k).into());
        }
    }
    for m in doc
        .get_mut("mesh")
        .and_then(|m| m.as_array_mut())
        .into_iter()
        .flatten()
    {
        if let Some(m) = m.as_table_mut() {
            let tr = m
                .entry("transform")
                .or_insert_with(|| toml::Table::new().into());
            if let Some(tr) = tr.as_table_mut() {
                tr.insert("scale".into(), k.into());
                tr.insert("translate".into(), vec![t.x, t.y, t.z].into());
            }
        }
    }
    doc.to_string()
}

fn analytic(s: &Scene) -> Method {
    Method::Analytic {
        selection: Selection::Rob,
        opts: SelectionOptions::for_camera(s, true, crate::limits::DEFAULT_GRID),
    }
}

fn image(s: &Scene) -> Vec<u8> {
    let (f, _) = render::render(s, &analytic(s), 1, &|_| {}).expect("render");
    f.to_srgb8(0.0)
}

/// Rounds to a multiple of 2^-32, so that adding a translation of up to 2^20 is exact.
fn snap(v: DVec3) -> DVec3 {
    let k = (1u64 << 32) as f64;
    (v * k).round() / k
}

/// The visible sets of `rob` at `xs`.
fn query(rob: &Rob, xs: impl Iterator<Item = DVec3>) -> Vec<Vec<[f64; 2]>> {
    let mut c = QueryCounters::default();
    xs.map(|x| {
        let mut out = Vec::new();
        rob.visible(x, &mut out, &mut c);
        out
    })
    .collect()
}

/// Runs the comparisons of `translation_and_scale` at a `w` x `h` image.
///
/// The untransformed scene's origin, light, camera and receivers are first rounded to
/// multiples of 2^-32, so that the translation by 1e6 (an integer below 2^20) is exact and
/// every difference measured is the library's, not the input's. Two interval comparisons:
/// - raw, for the exact transforms (translation by 1e6, scales 2^-20 and 2^20): the moved
///   scene's buffer against the original's, at the moved receivers;
/// - mapped back, for every transform (scales 1e-6 and 1e6 round the f32 vertices, 6e-8
///   relative, and the loader places and rounds them itself): the moved scene's buffer
///   against a buffer of the same rounded geometry mapped back to the original place and
///   size in f64. Both within 1e-9 of the light.
///
/// Not tested: translation by 1e6 combined with the scale 1e-6. The light is then 1.3e-6
/// long at 1e6, where f64 world coordinates resolve 1.2e-10, 1e-4 of its length: no
/// world-space f64 representation can hold that scene to 1e-9.
pub fn check(chk: &mut Checker, w: u32, h: u32) {
    let mut base = shipped(TEAPOT_GRID, "teapot-grid.toml", w, h);
    base.origin = snap(base.origin);
    for l in &mut base.lights {
        l.a = snap(l.a);
        l.b = snap(l.b);
    }
    base.camera.eye = snap(base.camera.eye);
    base.camera.look_at = snap(base.camera.look_at);
    let img0 = image(&base);
    let prepared = render::prepare(&base).expect("embree");
    let g = primary::trace(&base, &prepared.embree, &prepared.geom_mesh, 1, &|_| {});
    let xs: Vec<DVec3> = g.receivers().0.iter().map(|r| snap(r.x)).collect();
    let rob0 = Rob::build(
        &base.lights[0],
        &Occluders::from_scene(&base),
        &RobOptions::default(),
    );
    let vis0 = query(&rob0, xs.iter().copied());
    for v in variants() {
        let s = if v.loader {
            shipped(&transformed_text(TEAPOT_GRID, v.t, v.k), "moved.toml", w, h)
        } else {
            transformed(&base, v.t, v.k)
        };
        let img = image(&s);
        // The loader's scene is not snapped: compare with the unsnapped original.
        let img_ref = if v.loader {
            image(&shipped(TEAPOT_GRID, "teapot-grid.toml", w, h))
        } else {
            img0.clone()
        };
        // 1/255: one step of the 8-bit encoding.
        let worst = img
            .iter()
            .zip(&img_ref)
            .map(|(a, b)| (*a as i32 - *b as i32).abs())
            .max()
            .unwrap_or(0);
        chk.err(
            &format!("{} ({}): image", v.what, v.how()),
            worst as f64 / 255.0,
            1.0 / 255.0,
        );
        intervals(chk, &v, &s, &xs, &vis0);
    }
}

/// One transform of the scene: its name, translation `t` and scale `k`, whether it goes
/// through the loader (the scene text rewritten) or through code ([`transformed`]), and
/// whether it is exact (changes no input, so the raw intervals must agree too).
struct Variant {
    what: &'static str,
    t: DVec3,
    k: f64,
    loader: bool,
    exact: bool,
}

impl Variant {
    fn how(&self) -> &'static str {
        if self.loader {
            "loader"
        } else {
            "code"
        }
    }
}

/// The transforms compared, exact ones (integer translations, powers of two) and rounded
/// ones.
fn variants() -> [Variant; 12] {
    let t6 = DVec3::splat(1e6);
    let p20 = (1u64 << 20) as f64;
    let v = |what, t, k, loader, exact| Variant {
        what,
        t,
        k,
        loader,
        exact,
    };
    [
        v("translate 1e3", DVec3::splat(1e3), 1.0, false, true),
        v("translate 1e6", t6, 1.0, false, true),
        v("scale 1e-3", DVec3::ZERO, 1e-3, false, false),
        v("scale 1e3", DVec3::ZERO, 1e3, false, false),
        v("scale 2^-20", DVec3::ZERO, 1.0 / p20, false, true),
        v("scale 2^20", DVec3::ZERO, p20, false, true),
        v("scale 1e-6", DVec3::ZERO, 1e-6, false, false),
        v("scale 1e6", DVec3::ZERO, 1e6, false, false),
        v("translate 1e6", t6, 1.0, true, false),
        v("scale 1e-6", DVec3::ZERO, 1e-6, true, false),
        v("scale 1e6", DVec3::ZERO, 1e6, true, false),
        v("translate 1e6, scale 2^20", t6, p20, false, true),
    ]
}

/// A scene from its text (paths relative to the working folder, named `name` in errors)
/// at a `w` x `h` image.
fn shipped(text: &str, name: &str, w: u32, h: u32) -> Scene {
    let mut s = scene::load_str(text, std::path::Path::new("."), std::path::Path::new(name))
        .expect("scene loads");
    s.camera.width = w;
    s.camera.height = h;
    s
}

/// The interval comparisons of one variant: the moved scene `s`'s buffer at the moved
/// receivers `xs`, finite; for an exact variant against the original's `vis0`; and for
/// every variant against a buffer of the same rounded geometry mapped back to the
/// original place and size in f64. Both within 1e-9 of the light.
fn intervals(chk: &mut Checker, v: &Variant, s: &Scene, xs: &[DVec3], vis0: &[Vec<[f64; 2]>]) {
    let (what, how, t, k) = (v.what, v.how(), v.t, v.k);
    let rob = Rob::build(
        &s.lights[0],
        &Occluders::from_scene(s),
        &RobOptions::default(),
    );
    let moved: Vec<DVec3> = xs.iter().map(|&x| x * k + t).collect();
    let vis = query(&rob, moved.iter().copied());
    for vi in &vis {
        for iv in vi {
            chk.finite(what, iv[0]);
            chk.finite(what, iv[1]);
        }
    }
    let worst_of = |a: &[Vec<[f64; 2]>], b: &[Vec<[f64; 2]>]| {
        a.iter()
            .zip(b)
            .map(|(a, b)| sym_diff(a, b))
            .fold(0.0, f64::max)
    };
    if v.exact {
        // The exact transforms change no input: only the library's own rounding is
        // left (frame coordinates ~1e-15 relative, amplified by the projection).
        chk.err(
            &format!(
                "{what} ({how}): raw visible intervals, {} receivers",
                xs.len()
            ),
            worst_of(&vis, vis0),
            1e-9,
        );
    }
    // Mapped back: the same (rounded) geometry at the original place and size, in f64.
    let back = |p: DVec3| (p - t) / k;
    let d0 = (s.origin - t) / k;
    let tris: Vec<[DVec3; 3]> = Occluders::from_scene(s)
        .tris
        .iter()
        .map(|tr| tr.map(|p| d0 + p / k))
        .collect();
    let mut l = s.lights[0].clone();
    l.a = back(l.a);
    l.b = back(l.b);
    let rob_ref = Rob::build(&l, &Occluders::from_triangles(tris), &RobOptions::default());
    let vis_ref = query(&rob_ref, moved.iter().map(|&x| back(x)));
    chk.err(
        &format!(
            "{what} ({how}): visible intervals against the same geometry mapped back, {} receivers",
            xs.len()
        ),
        worst_of(&vis, &vis_ref),
        1e-9,
    );
}
