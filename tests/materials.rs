//! Shading attributes of real meshes: an OBJ's own normals per face corner (hard edges stay
//! hard), generated angle-weighted normals with a crease angle, one warning per mesh, and
//! MTL `map_Kd` textures (PNG and JPEG, sRGB decoded, `vt` coordinates, paths relative to
//! the MTL file). Every file is made by the test in a temporary directory.

use std::path::Path;

use glam::{DVec3, Vec3};
use penumbra::render;
use penumbra::scene::load::load_with_report;
use penumbra::scene::texture::srgb_to_linear;
use penumbra::scene::{Mesh, Scene};

mod common;
use penumbra::shadows::Method;

const CAMERA: &str = "[camera]\neye = [3, -4, 2.5]\nlook_at = [0, 0, 0]\nwidth = 8\nheight = 6\n\
                      [[light]]\na = [-1, 0, 4]\nb = [1, 0, 4]\n";

fn load(dir: &Path, text: &str) -> (Scene, Vec<String>) {
    let p = dir.join("scene.toml");
    std::fs::write(&p, text).unwrap();
    let (s, r) = load_with_report(&p).unwrap();
    (s, r.warnings)
}

fn cube_obj(with_normals: bool) -> String {
    let mut s = String::from("o cube\n");
    for k in 0..8 {
        s += &format!("v {} {} {}\n", k & 1, (k >> 1) & 1, (k >> 2) & 1);
    }
    // Faces as quads, outward by the right-hand rule; normals -x +x -y +y -z +z.
    let faces = [
        ([0, 4, 6, 2], 1),
        ([1, 3, 7, 5], 2),
        ([0, 1, 5, 4], 3),
        ([2, 6, 7, 3], 4),
        ([0, 2, 3, 1], 5),
        ([4, 5, 7, 6], 6),
    ];
    if with_normals {
        s += "vn -1 0 0\nvn 1 0 0\nvn 0 -1 0\nvn 0 1 0\nvn 0 0 -1\nvn 0 0 1\n";
    }
    for (q, n) in faces {
        s += "f";
        for v in q {
            if with_normals {
                s += &format!(" {}//{n}", v + 1);
            } else {
                s += &format!(" {}", v + 1);
            }
        }
        s += "\n";
    }
    s
}

fn geometric_normal(m: &Mesh, t: usize) -> Vec3 {
    let [a, b, c] = m.triangle(t).map(Vec3::from);
    (b - a).cross(c - a).normalize()
}

/// A cube whose file gives each face its own normal (every corner position carries three
/// normals): the normals are kept per corner, equal to each face's, without a warning, and
/// the welded mesh is still closed.
#[test]
fn obj_normals_stay_per_corner_with_hard_edges() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("cube.obj"), cube_obj(true)).unwrap();
    let (s, w) = load(d.path(), &format!("{CAMERA}[[mesh]]\nobj = \"cube.obj\"\n"));
    assert!(w.is_empty(), "{w:?}");
    let m = &s.meshes[0];
    assert!(m.closed);
    assert_eq!(m.positions.len(), 8);
    for t in 0..m.triangle_count() {
        let ng = geometric_normal(m, t);
        for n in m.corner_normals(t).unwrap() {
            assert!(
                (Vec3::from(n) - ng).length() < 1e-6,
                "triangle {t}: {n:?} vs {ng}"
            );
        }
    }
}

/// Generated normals on a closed cube: with the default crease angle (30 degrees) its
/// 90-degree edges stay hard; with `smooth_angle_deg = 180` each corner's normal is the
/// angle-weighted mean of its three faces, the diagonal, whatever the triangulation; with
/// 0 the mesh is flat (no normals).
#[test]
fn generated_normals_respect_the_crease_angle() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("cube.obj"), cube_obj(false)).unwrap();
    let (s, w) = load(d.path(), &format!("{CAMERA}[[mesh]]\nobj = \"cube.obj\"\n"));
    assert!(w.is_empty(), "{w:?}");
    let m = &s.meshes[0];
    for t in 0..m.triangle_count() {
        let ng = geometric_normal(m, t);
        for n in m.corner_normals(t).unwrap() {
            assert!((Vec3::from(n) - ng).length() < 1e-6);
        }
    }
    let (s, _) = load(
        d.path(),
        &format!("{CAMERA}[[mesh]]\nobj = \"cube.obj\"\nsmooth_angle_deg = 180\n"),
    );
    let m = &s.meshes[0];
    let centre = m.positions.iter().map(|p| Vec3::from(*p)).sum::<Vec3>() / 8.0;
    for t in 0..m.triangle_count() {
        let [a, b, c] = m.indices[t];
        for (v, n) in [a, b, c].into_iter().zip(m.corner_normals(t).unwrap()) {
            let radial = (Vec3::from(m.positions[v as usize]) - centre).normalize();
            assert!(
                (Vec3::from(n) - radial).length() < 1e-6,
                "{n:?} vs {radial}"
            );
        }
    }
    let (s, _) = load(
        d.path(),
        &format!("{CAMERA}[[mesh]]\nobj = \"cube.obj\"\nsmooth_angle_deg = 0\n"),
    );
    assert!(s.meshes[0].normals.is_none());
}

/// An icosahedron subdivided three times onto the unit sphere (1,280 faces, closed, no
/// normals in the file): the generated normals are the sphere's to within the faces'
/// angular size (about 4 degrees between neighbours; the angle-weighted mean is far closer,
/// 0.5 degrees is the bound asserted).
#[test]
fn generated_normals_on_a_closed_sphere_are_radial() {
    let (v, f) = common::unit_icosphere(3);
    let mut obj = String::new();
    for p in &v {
        obj += &format!("v {:.17} {:.17} {:.17}\n", p.x, p.y, p.z);
    }
    for [a, b, c] in &f {
        obj += &format!("f {} {} {}\n", a + 1, b + 1, c + 1);
    }
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("ico.obj"), obj).unwrap();
    let (s, w) = load(d.path(), &format!("{CAMERA}[[mesh]]\nobj = \"ico.obj\"\n"));
    assert!(w.is_empty(), "{w:?}");
    let m = &s.meshes[0];
    assert_eq!(m.triangle_count(), 1280);
    assert!(m.closed);
    let mut worst: f64 = 0.0;
    for t in 0..m.triangle_count() {
        for (k, n) in m.corner_normals(t).unwrap().into_iter().enumerate() {
            let p = s.world(m.positions[m.indices[t][k] as usize]).normalize();
            let n = DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64);
            worst = worst.max(n.angle_between(p).to_degrees());
        }
    }
    assert!(worst < 0.5, "worst normal {worst} degrees off radial");
}

/// An OBJ of many groups, each with vertices that lack a normal, gives one warning for the
/// whole file, not one per group.
#[test]
fn one_normal_warning_per_mesh() {
    let mut obj = String::from("vn 0 0 1\n");
    for g in 0..5 {
        let b = 4 * g;
        obj += &format!(
            "g part{g}\nv {b} 0 0\nv {} 0 0\nv {b} 1 0\nv {} 1 0\nf {}//1 {}//1 {}//1\nf {} {} {}\n",
            b + 1,
            b + 1,
            b + 1,
            b + 2,
            b + 3,
            b + 2,
            b + 4,
            b + 3
        );
    }
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("parts.obj"), obj).unwrap();
    let (s, w) = load(
        d.path(),
        &format!("{CAMERA}[[mesh]]\nobj = \"parts.obj\"\n"),
    );
    assert_eq!(s.meshes.len(), 5);
    let about_normals = w.iter().filter(|w| w.contains("normal")).count();
    assert_eq!(about_normals, 1, "{w:?}");
}

/// A unit quad in z = 0 with `vt` = (x, y), seen from straight above, with a camera whose
/// image is the quad's square: ambient 1 and a dark light make each pixel's radiance its
/// albedo exactly.
fn quad_scene(dir: &Path, mtl: &str) -> (Scene, Vec<String>) {
    std::fs::create_dir_all(dir.join("models/maps")).unwrap();
    std::fs::write(
        dir.join("models/quad.obj"),
        "mtllib quad.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
         vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\nusemtl tex\nf 1/1/1 2/2/1 3/3/1 4/4/1\n",
    )
    .unwrap();
    std::fs::write(dir.join("models/quad.mtl"), mtl).unwrap();
    load(
        dir,
        "[camera]\neye = [0.5, 0.5, 3]\nlook_at = [0.5, 0.5, 0]\nup = [0, 1, 0]\nfov_deg = 15\n\
         width = 32\nheight = 32\n[[light]]\na = [0, 0, 5]\nb = [1, 0, 5]\nintensity = 0\n\
         [[mesh]]\nobj = \"models/quad.obj\"\n[render]\nambient = [1, 1, 1]\nshadows = \"none\"\n",
    )
}

fn radiance_at(s: &Scene, x: f64, y: f64) -> [f32; 3] {
    let (f, _) = render::render(s, &Method::None, 1, &|_| {}).unwrap();
    // The camera sees [0.5 - r, 0.5 + r]^2 with r = 3 tan(7.5 deg).
    let r = 3.0 * 7.5f64.to_radians().tan();
    let px = ((x - 0.5 + r) / (2.0 * r) * f.width as f64) as usize;
    let py = ((0.5 + r - y) / (2.0 * r) * f.height as f64) as usize;
    f.pixels[py * f.width as usize + px]
}

/// 4 x 4 texels, one colour per 2 x 2 quadrant, so that bilinear filtering is exact over
/// the middle of each quadrant: top left (188, 0, 0), top right (0, 188, 0), bottom left
/// (0, 0, 188), bottom right (255, 255, 255).
fn quadrant_image() -> image::RgbImage {
    image::RgbImage::from_fn(4, 4, |x, y| match (x < 2, y < 2) {
        (true, true) => image::Rgb([188, 0, 0]),
        (false, true) => image::Rgb([0, 188, 0]),
        (true, false) => image::Rgb([0, 0, 188]),
        (false, false) => image::Rgb([255, 255, 255]),
    })
}

#[test]
fn png_texture_renders_through_vt_in_linear_rgb() {
    let d = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(d.path().join("models/maps")).unwrap();
    quadrant_image()
        .save(d.path().join("models/maps/quadrants.png"))
        .unwrap();
    // The path is relative to the MTL file (models/), not to the scene.
    let (s, w) = quad_scene(
        d.path(),
        "newmtl tex\nKd 0.1 0.2 0.3\nmap_Kd maps/quadrants.png\n",
    );
    assert!(w.is_empty(), "{w:?}");
    assert!(s.meshes[0].texture.is_some());
    let l = srgb_to_linear(188);
    // OBJ v points up the image: world y = 0.75 is the image's top half.
    assert_eq!(radiance_at(&s, 0.25, 0.75), [l, 0.0, 0.0]);
    assert_eq!(radiance_at(&s, 0.75, 0.75), [0.0, l, 0.0]);
    assert_eq!(radiance_at(&s, 0.25, 0.25), [0.0, 0.0, l]);
    assert_eq!(radiance_at(&s, 0.75, 0.25), [1.0, 1.0, 1.0]);
}

#[test]
fn jpeg_texture_is_decoded() {
    let d = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(d.path().join("models/maps")).unwrap();
    image::RgbImage::from_pixel(16, 16, image::Rgb([200, 100, 50]))
        .save(d.path().join("models/maps/flat.jpg"))
        .unwrap();
    let (s, w) = quad_scene(d.path(), "newmtl tex\nmap_Kd maps/flat.jpg\n");
    assert!(w.is_empty(), "{w:?}");
    let got = radiance_at(&s, 0.4, 0.6);
    // JPEG is lossy: a flat colour comes back within a few codes.
    for (g, c) in got.iter().zip([200u8, 100, 50]) {
        let (lo, hi) = (srgb_to_linear(c - 4), srgb_to_linear(c + 4));
        assert!((lo..=hi).contains(g), "{got:?}");
    }
}

#[test]
fn missing_texture_is_one_warning_and_kd() {
    let d = tempfile::tempdir().unwrap();
    let (s, w) = quad_scene(
        d.path(),
        "newmtl tex\nKd 0.25 0.5 0.75\nmap_Kd maps/nothere.png\n",
    );
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains("nothere.png"), "{w:?}");
    assert!(s.meshes[0].texture.is_none());
    assert_eq!(radiance_at(&s, 0.3, 0.3), [0.25, 0.5, 0.75]);
}

/// Cornell-style emission (Ke) in an MTL is not silently dropped: one warning that names
/// the mesh (the OBJ group) and its material.
#[test]
fn mtl_emission_is_a_warning_naming_the_mesh() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(
        d.path().join("box.obj"),
        "mtllib box.mtl\no ceilingLight\nv 0 0 1\nv 1 0 1\nv 1 1 1\nusemtl light\nf 1 2 3\n\
         o floor\nv 0 0 0\nv 1 0 0\nv 1 1 0\nusemtl white\nf 4 5 6\n",
    )
    .unwrap();
    std::fs::write(
        d.path().join("box.mtl"),
        "newmtl light\nKd 0.78 0.78 0.78\nKe 17 12 4\nnewmtl white\nKd 0.7 0.7 0.7\n",
    )
    .unwrap();
    let (_, w) = load(d.path(), &format!("{CAMERA}[[mesh]]\nobj = \"box.obj\"\n"));
    let ke: Vec<&String> = w.iter().filter(|w| w.contains("Ke")).collect();
    assert_eq!(ke.len(), 1, "{w:?}");
    assert!(
        ke[0].contains("ceilingLight") && ke[0].contains("light"),
        "{ke:?}"
    );
    assert!(!ke[0].contains("floor"), "{ke:?}");
}

/// One triangle whose material `m` comes from `tri.mtl` with the text `mtl`.
fn mtl_triangle(dir: &Path, mtl: &str) -> (Scene, Vec<String>) {
    std::fs::write(
        dir.join("tri.obj"),
        "mtllib tri.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m\nf 1 2 3\n",
    )
    .unwrap();
    std::fs::write(dir.join("tri.mtl"), mtl).unwrap();
    load(dir, &format!("{CAMERA}[[mesh]]\nobj = \"tri.obj\"\n"))
}

/// Colour lines short of numbers (which once panicked inside the MTL parser): one number is
/// the MTL format's grey (g = b = r), two or none a warning naming the MTL file and line,
/// the field then unset; never a panic.
#[test]
fn mtl_colour_lines_short_of_numbers_are_read_or_warned_never_a_panic() {
    let d = tempfile::tempdir().unwrap();
    // One number: r = g = b, as the MTL format says.
    let (s, w) = mtl_triangle(d.path(), "newmtl m\nKd 0.5\nKs 0.25\nNs 8\nKa 1\n");
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(s.meshes[0].albedo, [0.5; 3]);
    assert_eq!(s.meshes[0].specular, [0.25; 3]);
    let (_, w) = mtl_triangle(d.path(), "newmtl m\nKe 1\n");
    assert!(w.iter().any(|w| w.contains("Ke")), "{w:?}");
    // Ka is not read (the ambient term is the scene's): whatever follows it is no matter.
    let (_, w) = mtl_triangle(d.path(), "newmtl m\nKa 1 1\nKa\n");
    assert!(w.is_empty(), "{w:?}");
    // Two numbers, or none: a warning at the line, the field unset.
    for (text, line, key) in [
        ("newmtl m\nKd 0.5 0.5\n", 2, "Kd"),
        ("newmtl m\nKd 0.2 0.3 0.4\nKs 0.5 0.5\n", 3, "Ks"),
        ("newmtl m\n\nKe 1 x 1\n", 3, "Ke"),
        ("newmtl m\nKs\n", 2, "Ks"),
        ("newmtl m\nKd\n", 2, "Kd"),
    ] {
        let (s, w) = mtl_triangle(d.path(), text);
        let at = format!("tri.mtl:{line}");
        assert!(
            w.iter()
                .any(|w| w.contains(&at) && w.contains(key) && w.contains("expected")),
            "{text:?}: {w:?}"
        );
        assert_eq!(s.meshes[0].specular, [0.0; 3], "{text:?}");
        if key == "Kd" {
            assert_eq!(s.meshes[0].albedo, [0.8; 3], "{text:?}");
        }
    }
}

/// Ns, like every MTL number, is checked by one policy: not finite or negative is a warning
/// naming the line and the default 32; above 10,000 (infinity included) a warning and
/// 10,000; in range, taken without a word.
#[test]
fn mtl_ns_out_of_range_is_a_warning_and_a_stated_value() {
    let d = tempfile::tempdir().unwrap();
    for (ns, want, warned) in [
        ("50", 50.0, false),
        ("0", 0.0, false),
        ("inf", 10_000.0, true),
        ("1e30", 10_000.0, true),
        ("1e39", 10_000.0, true),
        ("-5", 32.0, true),
        ("nan", 32.0, true),
        ("-inf", 32.0, true),
    ] {
        let (s, w) = mtl_triangle(d.path(), &format!("newmtl m\nKs 0.5 0.5 0.5\nNs {ns}\n"));
        assert_eq!(s.meshes[0].shininess, want, "Ns {ns}");
        if warned {
            assert!(
                w.iter()
                    .any(|w| w.contains("tri.mtl:3") && w.contains("Ns") && w.contains("expected")),
                "Ns {ns}: {w:?}"
            );
        } else {
            assert!(w.is_empty(), "Ns {ns}: {w:?}");
        }
    }
    // Kd and Ks out of range name their line too.
    let (s, w) = mtl_triangle(d.path(), "newmtl m\nKd 1.5 0 0\nKs nan 0 0\n");
    assert_eq!(s.meshes[0].albedo, [0.8; 3]);
    assert_eq!(s.meshes[0].specular, [0.0; 3]);
    assert!(
        w.iter()
            .any(|w| w.contains("tri.mtl:2") && w.contains("Kd")),
        "{w:?}"
    );
    assert!(
        w.iter()
            .any(|w| w.contains("tri.mtl:3") && w.contains("Ks")),
        "{w:?}"
    );
}

/// A texture whose header is sound but whose data is cut off opens at load (its size is
/// known for the memory estimate) and fails when the render decodes it: the mesh then
/// renders its Kd colour, as for a missing texture.
#[test]
fn a_texture_cut_off_after_its_header_renders_the_kd_colour() {
    let d = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(d.path().join("models/maps")).unwrap();
    let img = image::RgbImage::from_fn(64, 64, |x, y| image::Rgb([x as u8, y as u8, 3]));
    let mut png = Vec::new();
    image::DynamicImage::ImageRgb8(img)
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    std::fs::write(d.path().join("models/maps/cut.png"), &png[..png.len() / 2]).unwrap();
    let (s, w) = quad_scene(
        d.path(),
        "newmtl tex\nKd 0.25 0.5 0.75\nmap_Kd maps/cut.png\n",
    );
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(s.meshes[0].texture.as_ref().unwrap().size(), (64, 64));
    assert_eq!(radiance_at(&s, 0.3, 0.3), [0.25, 0.5, 0.75]);
    let warnings = s.decode_textures();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(
        warnings[0].contains("cut.png") && warnings[0].contains("quad.mtl:3"),
        "{warnings:?}"
    );
}
