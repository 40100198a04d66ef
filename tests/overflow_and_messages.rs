//! Finite inputs whose products overflow (refused before any work, and no non-finite pixel
//! ever written) and the misleading messages (each names the real cause).

mod common;

use std::path::Path;

use common::cli::{refused, s};

const SCENE: &str = "[camera]\neye = [0, -5, 2]\nlook_at = [0, 0, 0]\nwidth = 16\nheight = 12\n";
const TRI: &str = "[[mesh]]\ntriangles = [[[-2, -2, 0], [2, -2, 0], [0, 2, 0]]]\n";

/// Exit code, stdout and stderr of penumbra run with `args`.
fn penumbra(args: &[&str]) -> (Option<i32>, String, String) {
    let out = common::cli::run(args);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn overflowing_values_are_refused_and_no_image_is_written() {
    let d = tempfile::tempdir().unwrap();
    let exr = d.path().join("out.exr");
    let write = |name: &str, text: String| {
        let p = d.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let plain = write(
        "plain.toml",
        format!("{SCENE}[[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\n{TRI}"),
    );
    refused(
        &["render", s(&plain), "-o", s(&exr), "--exposure", "1024"],
        &["--exposure 1024", "from -64 to 64"],
    );
    let hot = write(
        "hot.toml",
        format!("{SCENE}[[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\nintensity = 1e308\n{TRI}"),
    );
    refused(
        &["render", s(&hot), "-o", s(&exr)],
        // Refused by the loader, at the intensity's line.
        &["hot.toml:", "light 1", "intensity", "finite"],
    );
    let amb = write(
        "amb.toml",
        format!("{SCENE}[[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\n{TRI}[render]\nambient = [1e308, 0, 0]\n"),
    );
    refused(&["render", s(&amb), "-o", s(&exr)], &["ambient", "finite"]);
    // Large but finite: the products overflow f32 in the frame; refused at the write.
    let big = write(
        "big.toml",
        format!("{SCENE}[[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\nintensity = 1e37\n{TRI}"),
    );
    refused(
        &["render", s(&big), "-o", s(&exr), "--exposure", "60"],
        &["pixels are not finite", "out.exr"],
    );
    assert!(!exr.exists());
}

#[test]
fn messages_name_the_real_cause() {
    let d = tempfile::tempdir().unwrap();
    let scene = d.path().join("scene.toml");
    std::fs::write(
        &scene,
        format!("{SCENE}[[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\n{TRI}"),
    )
    .unwrap();
    // A UTF-8 BOM before the points' header is accepted.
    let pts = d.path().join("p.csv");
    std::fs::write(&pts, "\u{feff}x,y,z,nx,ny,nz\n0,0,0,0,0,1\n").unwrap();
    let (code, out, err) = penumbra(&["probe", s(&scene), "--points", s(&pts)]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.lines().count() == 2, "{out}");
    // A huge normal is not "zero".
    std::fs::write(
        &pts,
        "x,y,z,nx,ny,nz\n0,0,0,0,0,1e308\n0,0,0,1e308,1e308,0\n",
    )
    .unwrap();
    refused(
        &["probe", s(&scene), "--points", s(&pts)],
        &["p.csv:2", "too large"],
    );
    // scaling with counts that round to one scene prints no NaN slope.
    let (code, out, err) = penumbra(&[
        "scaling",
        "--triangles",
        "12,13",
        "--width",
        "16",
        "--height",
        "12",
    ]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        !out.contains("NaN") && out.contains("needs two distinct scene sizes"),
        "{out}"
    );
}

#[test]
fn obj_index_errors_name_their_line() {
    let d = tempfile::tempdir().unwrap();
    let scene = d.path().join("scene.toml");
    std::fs::write(
        &scene,
        format!("{SCENE}[[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\n[[mesh]]\nobj = \"m.obj\"\n"),
    )
    .unwrap();
    let out = d.path().join("out.png");
    let obj = d.path().join("m.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nl 1 9\n").unwrap();
    refused(
        &["render", s(&scene), "-o", s(&out)],
        &["m.obj:5", "vertex 9"],
    );
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/1 3/1\n").unwrap();
    refused(
        &["render", s(&scene), "-o", s(&out)],
        &["m.obj:4", "texture coordinate 1, but the file defines none"],
    );
}

/// Extra array elements are an error at their line, not silently dropped.
#[test]
fn extra_array_elements_are_errors_at_their_line() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out.png");
    let light = "[[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\n";
    for (text, needles) in [
        (
            format!("[camera]\neye = [0, -5, 2, \"x\"]\nlook_at = [0, 0, 0]\nwidth = 16\nheight = 12\n{light}{TRI}"),
            vec!["scene.toml:2", "eye has 4 elements: expected exactly 3"],
        ),
        (
            format!("{SCENE}[[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\ncolor = [1, 1, 1, -5]\n{TRI}"),
            vec!["scene.toml:9", "color has 4 elements"],
        ),
        (
            format!("{SCENE}{light}[[mesh]]\ntriangles = [[[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]]\n"),
            vec!["scene.toml:10", "triangle 1 has 4 elements"],
        ),
        (
            format!("{SCENE}{light}{TRI}material = {{ specular = [0.1, 0.1, 0.1, 0.5] }}\n"),
            vec!["scene.toml:11", "material specular has 4 elements"],
        ),
    ] {
        let p = d.path().join("scene.toml");
        std::fs::write(&p, text).unwrap();
        refused(&["render", s(&p), "-o", s(&out)], &needles);
    }
}

/// Writes `text` to `name` in `d` and expects exit 2 with every needle, and none of `not`.
fn scene_fails(d: &Path, name: &str, text: &str, needles: &[&str], not: &[&str]) {
    let scene = d.join(name);
    std::fs::write(&scene, text).unwrap();
    let out = d.join("out.png");
    let (code, _, err) = penumbra(&["render", s(&scene), "-o", s(&out), "-q"]);
    assert_eq!(code, Some(2), "{name}:\n{err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "{name}: stderr lacks `{n}`:\n{err}");
    }
    for n in not {
        assert!(
            !err.contains(n),
            "{name}: stderr has the misleading `{n}`:\n{err}"
        );
    }
    assert!(!out.exists());
}

/// A light too short for its distance from the origin is not "zero length", and one whose
/// length overflows says so; both at the light's line.
#[test]
fn lights_too_short_or_too_long_say_so() {
    let d = tempfile::tempdir().unwrap();
    let light = |a: &str, b: &str| format!("{SCENE}[[light]]\na = {a}\nb = {b}\n{TRI}");
    scene_fails(
        d.path(),
        "short.toml",
        &light("[1e10, 0, 3]", "[1.00000000000001e10, 0, 3]"),
        &[
            "short.toml:8",
            "too short to be represented at its distance from the origin",
            "a = [10000000000.0, 0.0, 3.0]",
            "length 9.9",
            "distance 1.00000000000001e10",
        ],
        &["zero length"],
    );
    // a == b is still "zero length".
    scene_fails(
        d.path(),
        "zero.toml",
        &light("[1e10, 0, 3]", "[1e10, 0, 3]"),
        &["zero.toml:8", "zero length (a = b"],
        &["too short"],
    );
    // The difference of two finite endpoints overflows.
    scene_fails(
        d.path(),
        "long.toml",
        &light("[-1e308, 0, 3]", "[1e308, 0, 3]"),
        &["long.toml:8", "too long to be represented", "length inf"],
        &["zero length"],
    );
}

/// An eye or look_at beyond what f32 Embree can trace is reported as such at its key, not
/// as a default `up` parallel to the view.
#[test]
fn a_camera_too_far_away_says_so() {
    let d = tempfile::tempdir().unwrap();
    let cam = |eye: &str, look: &str| {
        format!(
            "[camera]\nwidth = 16\nheight = 12\neye = {eye}\nlook_at = {look}\n\
             [[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\n{TRI}"
        )
    };
    scene_fails(
        d.path(),
        "eye.toml",
        &cam("[0, -5, 1e308]", "[0, 0, 0]"),
        &["eye.toml:4", "eye = [0.0, -5.0, 1e308] is too far", "1e18"],
        &["parallel"],
    );
    // eye - look_at would overflow: the key that is too far is named.
    scene_fails(
        d.path(),
        "look.toml",
        &cam("[0, -5, 2]", "[-1e308, 0, 1e308]"),
        &["look.toml:5", "look_at = ", "too far"],
        &["parallel", "equals eye"],
    );
}

/// A mesh moved beyond f32's range is named itself (not the mesh its far-away vertices
/// collapse), and a mesh collapsed by another far one is told why.
#[test]
fn far_meshes_name_the_real_cause() {
    let d = tempfile::tempdir().unwrap();
    let two = |translate: &str| {
        format!(
            "{SCENE}[[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\n{TRI}[[mesh]]\n\
             triangles = [[[-2, -2, 0], [2, -2, 0], [0, 2, 0]], [[-2, -2, 1], [2, -2, 1], [0, 2, 1]]]\n\
             transform = {{ translate = {translate} }}\n"
        )
    };
    scene_fails(
        d.path(),
        "far.toml",
        &two("[1e30, 0, 0]"),
        &[
            "far.toml:12",
            "mesh 2",
            "vertices reach 1e30 after the transform",
        ],
        &["mesh 1", "degenerate"],
    );
    // Within range, but so far that mesh 1 collapses in f32 around the scene's centre.
    scene_fails(
        d.path(),
        "apart.toml",
        &two("[1e17, 0, 0]"),
        &[
            "apart.toml:10",
            "mesh 1",
            "collapse when stored in f32",
            "4e0 across at 5e16",
        ],
        &["degenerate"],
    );
}

/// A light that reaches too far against the meshes' size is refused at its line, in the
/// render and the probe alike; within the accepted range the irradiance holds: a light
/// 4e7 long (7e6 times the 5.7-unit floor) lights the floor as one 4e3 long does, to the
/// finite-length factor (1 - 1e-6 at h = 3) and the receiver offset (1.1e-13 of 4e7 = 4.4e-6
/// against h = 3: 1.5e-6), where a light 4e12 long lifted every receiver by 0.4 and was
/// 5-8% too bright.
#[test]
fn lights_reaching_beyond_the_geometry_are_refused_and_within_it_are_right() {
    use common::cli::{out_dir, s as p, succeeds};
    let d = out_dir("reach");
    let scene = |half: &str| {
        let f = d.join(format!("l{half}.toml"));
        std::fs::write(
            &f,
            format!("{SCENE}[[light]]\na = [-{half}, 0, 3]\nb = [{half}, 0, 3]\nradius = 0\n{TRI}"),
        )
        .unwrap();
        f
    };
    let far = scene("2e12");
    let pts = d.join("pts.csv");
    std::fs::write(&pts, "x,y,z,nx,ny,nz\n0,0,0,0,0,1\n").unwrap();
    let needles = [
        "l2e12.toml:8",
        "light 1",
        "reaches 7.071e11 times",
        "expected lights within 1e7",
    ];
    refused(&["render", p(&far), "-o", p(&d.join("far.png"))], &needles);
    refused(&["probe", p(&far), "--points", p(&pts)], &needles);
    assert!(!d.join("far.png").exists());

    let render = |half: &str| -> Vec<f32> {
        let out = d.join(format!("l{half}.exr"));
        succeeds(&[
            "render",
            p(&scene(half)),
            "--shadows",
            "none",
            "-o",
            p(&out),
            "-q",
        ]);
        image::open(&out).unwrap().to_rgb32f().into_raw()
    };
    let (near, long) = (render("2e3"), render("2e7"));
    let mut lit = 0;
    for (a, b) in near.iter().zip(&long) {
        if *a > 0.0 {
            lit += 1;
            assert!(((b - a) / a).abs() < 1e-5, "{a} vs {b}");
        }
    }
    assert!(lit > 100, "{lit} lit channels");
}

/// `scaling --triangles` takes its whole advertised range, 12 to 20 000 000: every count
/// sizes a blocks scene within the generator's limit (20 000 000 used to round up to
/// 20 000 172 and fail in the generator), checked on the sizing alone, without building
/// 20 million triangles; outside the range the CLI names it.
#[test]
fn scaling_takes_its_advertised_range() {
    use penumbra::lab::report::scaling::{blocks_triangles, check_triangles, MAX_TRIANGLES};
    assert_eq!(MAX_TRIANGLES, 20_000_000);
    let limit = penumbra::scene::generators::MAX_TRIANGLES as usize;
    for t in [12, 13, 10_000, 1_000_000, 19_999_999, 20_000_000]
        .into_iter()
        .chain((0..1000).map(|i| 19_900_000 + 100 * i))
    {
        let made = check_triangles(t).unwrap_or_else(|e| panic!("{t}: {e}"));
        assert_eq!(made, blocks_triangles(t));
        assert!(made <= limit, "--triangles {t} makes {made} triangles");
    }
    // Counts that already were exact stay as they were.
    assert_eq!(blocks_triangles(12), 12);
    assert_eq!(blocks_triangles(1_080_000), 1_080_000);
    for t in ["11", "20000001"] {
        refused(
            &["scaling", "--triangles", t],
            &[
                &format!("--triangles {t}"),
                "expected counts from 12 to 20000000",
            ],
        );
    }
}
