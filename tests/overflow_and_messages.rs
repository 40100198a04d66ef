//! Issue 13, item 9 (finite inputs whose products overflow: refused before any work, and no
//! non-finite pixel ever written) and the misleading messages (each names the real cause).

use std::path::Path;
use std::process::Command;

const SCENE: &str = "[camera]\neye = [0, -5, 2]\nlook_at = [0, 0, 0]\nwidth = 16\nheight = 12\n";
const TRI: &str = "[[mesh]]\ntriangles = [[[-2, -2, 0], [2, -2, 0], [0, 2, 0]]]\n";

fn penumbra(args: &[&str]) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .args(args)
        .env("RUST_BACKTRACE", "0")
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn fails(args: &[&str], needles: &[&str]) {
    let (code, _, err) = penumbra(args);
    assert_eq!(code, Some(2), "{args:?}:\n{err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: stderr lacks `{n}`:\n{err}");
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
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
    fails(
        &["render", s(&plain), "-o", s(&exr), "--exposure", "1024"],
        &["--exposure 1024", "from -64 to 64"],
    );
    let hot = write(
        "hot.toml",
        format!("{SCENE}[[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\nintensity = 1e308\n{TRI}"),
    );
    fails(
        &["render", s(&hot), "-o", s(&exr)],
        &["light 1", "intensity", "finite"],
    );
    let amb = write(
        "amb.toml",
        format!("{SCENE}[[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\n{TRI}[render]\nambient = [1e308, 0, 0]\n"),
    );
    fails(&["render", s(&amb), "-o", s(&exr)], &["ambient", "finite"]);
    // Large but finite: the products overflow f32 in the frame; refused at the write.
    let big = write(
        "big.toml",
        format!("{SCENE}[[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\nintensity = 1e37\n{TRI}"),
    );
    fails(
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
    fails(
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
    fails(
        &["render", s(&scene), "-o", s(&out)],
        &["m.obj:5", "vertex 9"],
    );
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/1 3/1\n").unwrap();
    fails(
        &["render", s(&scene), "-o", s(&out)],
        &["m.obj:4", "texture coordinate 1, but the file defines none"],
    );
}

/// Item 10: extra array elements are an error at their line, not silently dropped.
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
    ] {
        let p = d.path().join("scene.toml");
        std::fs::write(&p, text).unwrap();
        fails(&["render", s(&p), "-o", s(&out)], &needles);
    }
}
