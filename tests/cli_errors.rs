//! Every error a user can reach from the command line ends in a clear message on stderr
//! and exit code 2, without a panic, and a failed render leaves no partial image and never
//! overwrites an existing one.

mod common;

use std::path::{Path, PathBuf};

use common::cli::{out_dir, refused, s};

const SCENE: &str = "[camera]\neye = [0, -5, 2]\nlook_at = [0, 0, 0]\nwidth = 8\nheight = 8\n\
                     [[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\n";

fn scene_with(d: &Path, mesh: &str) -> PathBuf {
    let p = d.join("scene.toml");
    std::fs::write(&p, format!("{SCENE}[[mesh]]\n{mesh}\n")).unwrap();
    p
}

#[test]
fn missing_scene_file() {
    let d = out_dir("missing");
    let p = d.join("absent.toml");
    refused(
        &["render", s(&p)],
        &[s(&p), "cannot read the scene file", "expected"],
    );
    refused(&["probe", s(&p), "--points", s(&p)], &[s(&p)]);
}

#[test]
fn directory_as_scene() {
    let d = out_dir("directory");
    refused(
        &["render", s(&d)],
        &[s(&d), "not a regular file", "expected"],
    );
}

#[test]
fn truncated_obj() {
    let d = out_dir("truncated");
    std::fs::write(d.join("t.obj"), "v 0 0 0\nv 1 0 0\nv 0 1").unwrap();
    let p = scene_with(&d, "obj = \"t.obj\"");
    refused(
        &["render", s(&p), "-o", s(&d.join("o.png"))],
        &["scene.toml", "t.obj", "expected"],
    );
    assert!(!d.join("o.png").exists());
}

#[test]
fn obj_faces_index_missing_vertices() {
    let d = out_dir("badindex");
    std::fs::write(d.join("b.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap();
    let p = scene_with(&d, "obj = \"b.obj\"");
    refused(
        &["render", s(&p), "-o", s(&d.join("o.png"))],
        &["b.obj:4", "expected"],
    );
}

#[test]
fn toml_type_error_names_line_and_column() {
    let d = out_dir("type");
    let p = d.join("scene.toml");
    std::fs::write(
        &p,
        SCENE.replace("width = 8", "width = \"eight\"") + "[[mesh]]\ngenerator = \"plane\"\n",
    )
    .unwrap();
    refused(
        &["render", s(&p)],
        &["scene.toml:4:9", "invalid type", "expected u32"],
    );
}

#[test]
fn output_in_a_missing_folder() {
    let d = out_dir("outmissing");
    let p = scene_with(&d, "generator = \"plane\"");
    let o = d.join("nowhere").join("o.png");
    refused(
        &["render", s(&p), "-q", "-o", s(&o)],
        &[
            "nowhere",
            "does not exist",
            "expected an existing, writable folder",
        ],
    );
    assert!(!o.exists() && !d.join("nowhere").exists());
}

#[test]
fn failed_render_leaves_existing_image_alone() {
    let d = out_dir("keep");
    let o = d.join("o.png");
    std::fs::write(&o, b"previous image").unwrap();
    // A scene error, a bad value, and an encoder refusal (unknown format, also existing).
    let bad = d.join("bad.toml");
    std::fs::write(&bad, "[camera\n").unwrap();
    refused(&["render", s(&bad), "-o", s(&o)], &["bad.toml:1:"]);
    let p = scene_with(&d, "generator = \"plane\"");
    refused(&["render", s(&p), "-o", s(&o), "--spp", "0"], &["--spp 0"]);
    let j = d.join("o.jpg");
    std::fs::write(&j, b"previous jpg").unwrap();
    refused(
        &["render", s(&p), "-q", "-o", s(&j)],
        &[
            "unknown image format",
            "expected a path ending in .png or .exr",
        ],
    );
    assert_eq!(std::fs::read(&o).unwrap(), b"previous image");
    assert_eq!(std::fs::read(&j).unwrap(), b"previous jpg");
    // No temporary file left behind.
    let names: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(
        names.iter().all(|n| !n.to_string_lossy().ends_with(".tmp")),
        "{names:?}"
    );
}

#[test]
fn resolution_too_large_names_the_limit() {
    let d = out_dir("huge");
    let p = scene_with(&d, "generator = \"plane\"");
    refused(
        &["render", s(&p), "--width", "65536", "--height", "65536"],
        &["268435456"],
    );
    refused(
        &["render", s(&p), "--width", "70000"],
        &["--width 70000", "65536"],
    );
    // And in the file: 40000 x 40000 (1.6e9 pixels).
    let f = d.join("big.toml");
    std::fs::write(
        &f,
        SCENE.replace("width = 8\nheight = 8", "width = 40000\nheight = 40000")
            + "[[mesh]]\ngenerator = \"plane\"\n",
    )
    .unwrap();
    refused(&["render", s(&f)], &["big.toml:", "268435456"]);
}

#[test]
fn bad_cli_values() {
    let d = out_dir("values");
    let p = scene_with(&d, "generator = \"plane\"");
    let o = d.join("o.png");
    let (p, o) = (s(&p), s(&o));
    refused(
        &["render", p, "-o", o, "--samples", "0"],
        &["--samples 0", "expected"],
    );
    refused(
        &["render", p, "-o", o, "--spp", "0"],
        &["--spp 0", "expected"],
    );
    refused(
        &["render", p, "-o", o, "--threads", "0"],
        &["--threads 0", "expected"],
    );
    refused(
        &["render", p, "-o", o, "--method", "fast"],
        &["fast", "rob"],
    );
    refused(
        &["render", p, "-o", o, "--shadows", "soft"],
        &["soft", "analytic"],
    );
    refused(
        &["render", p, "-o", o, "--sampling", "sobol"],
        &["sobol", "stratified"],
    );
    refused(&["render", p, "-o", o, "--samples", "-3"], &["-3"]);
    refused(
        &["render", p, "-o", o, "--exposure", "nan"],
        &["--exposure", "finite"],
    );
    refused(&["stability", "--cases", "99"], &["--cases 99", "expected"]);
    assert!(!Path::new(o).exists());
}

fn mode(p: &Path) -> u32 {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(p).unwrap().permissions().mode() & 0o7777
}

fn set_mode(p: &Path, m: u32) {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(p, std::fs::Permissions::from_mode(m)).unwrap();
}

/// A read-only output (no write bit, mode 444) is refused before any work, as `cp` refuses
/// it, even when the user is root (who could write it): exit 2 naming the file, the file and
/// its mode as they were, no temporary file.
#[test]
fn a_read_only_output_is_refused() {
    let d = out_dir("readonly");
    let p = scene_with(&d, "generator = \"plane\"");
    for name in ["o.png", "o.exr"] {
        let o = d.join(name);
        std::fs::write(&o, b"previous image").unwrap();
        set_mode(&o, 0o444);
        refused(
            &["render", s(&p), "-q", "-o", s(&o)],
            &[name, "read-only", "expected a writable file or a new name"],
        );
        assert_eq!(std::fs::read(&o).unwrap(), b"previous image");
        assert_eq!(mode(&o), 0o444);
    }
    let names: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(names.is_empty(), "{names:?}");
}

/// A writable output that is replaced keeps its mode (600 stays 600, 664 stays 664), as an
/// overwrite by `cp` keeps it; a new one gets 0666 less the umask.
#[test]
fn a_replaced_output_keeps_its_mode() {
    let d = out_dir("keepmode");
    let p = scene_with(&d, "generator = \"plane\"");
    for m in [0o600, 0o664, 0o640] {
        let o = d.join("o.png");
        std::fs::write(&o, b"previous image").unwrap();
        set_mode(&o, m);
        common::cli::succeeds(&["render", s(&p), "-q", "-o", s(&o)]);
        assert_ne!(std::fs::read(&o).unwrap(), b"previous image");
        assert_eq!(mode(&o), m, "mode {m:o} not kept");
    }
}
