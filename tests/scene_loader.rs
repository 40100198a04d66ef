//! The scene loader: the documented format, every kind of bad input, cleaning, placement,
//! materials and closedness.

use std::path::{Path, PathBuf};

use penumbra::scene::load::{load_str_with_report, load_with_report, ErrorKind, LoadReport};
use penumbra::scene::{load, load_str, Scene, SceneError};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn data() -> PathBuf {
    repo().join("tests/data")
}

const CAMERA: &str = "[camera]\neye = [0, -5, 2]\nlook_at = [0, 0, 0]\nwidth = 64\nheight = 48\n";
const LIGHT: &str = "[[light]]\na = [-1, 0, 4]\nb = [1, 0, 4]\n";
const TRI: &str = "[[mesh]]\ntriangles = [[[0, 0, 0], [1, 0, 0], [0, 1, 0]]]\n";

fn parse(text: &str) -> Result<(Scene, LoadReport), SceneError> {
    load_str_with_report(text, &data(), Path::new("mem/scene.toml"))
}

fn err(text: &str) -> SceneError {
    match parse(text) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e,
    }
}

/// 1-based line of the first occurrence of `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    let at = text.find(needle).expect("needle in text");
    text[..at].matches('\n').count() + 1
}

/// The message names the file and `line`, and contains every one of `words`.
fn check(e: &SceneError, line: usize, words: &[&str]) {
    let msg = e.to_string();
    assert!(
        msg.starts_with(&format!("mem/scene.toml:{line}:")),
        "wrong file or line (want {line}): {msg}"
    );
    for w in words {
        assert!(msg.contains(w), "`{w}` missing from: {msg}");
    }
}

/// The test scene with one line of its camera replaced.
fn camera_with(line: &str, instead: &str) -> String {
    format!("{}{LIGHT}{TRI}", CAMERA.replace(line, instead))
}

/// `text` is refused with a message naming the line of `at` and every one of `words`.
fn refused(text: &str, at: &str, words: &[&str]) -> SceneError {
    let e = err(text);
    check(&e, line_of(text, at), words);
    e
}

#[test]
fn minimal_scene_loads_with_defaults() {
    let (s, r) = parse(&format!("{CAMERA}{LIGHT}{TRI}")).unwrap();
    assert_eq!(s.camera.fov_deg, 40.0);
    assert_eq!(s.camera.up, glam::DVec3::Z);
    assert_eq!((s.camera.width, s.camera.height), (64, 48));
    assert_eq!(s.lights.len(), 1);
    assert_eq!(s.lights[0].intensity, 1.0);
    assert_eq!(s.lights[0].color, [1.0; 3]);
    assert_eq!(s.render, penumbra::scene::RenderSettings::default());
    assert_eq!(s.meshes.len(), 1);
    assert_eq!(s.meshes[0].name, "triangles");
    assert_eq!(s.meshes[0].albedo, [0.8; 3]);
    assert!(!s.meshes[0].closed);
    assert_eq!(r.skipped_degenerate, 0);
    assert!(r.warnings.is_empty());
}

/// ```toml blocks of the docs (the scene format and the README): complete scenes load
/// without a warning (paths from the repository root); those whose first line starts with
/// `# fragment` must at least be valid TOML. The scene format's complete example is the red
/// cube on a floor, checked key by key.
#[test]
fn documented_scenes_load() {
    for (doc, least) in [("docs/scene-format.md", 1), ("README.md", 0)] {
        let md = std::fs::read_to_string(repo().join(doc)).unwrap();
        let mut complete = 0;
        let mut rest = md.as_str();
        while let Some(start) = rest.find("```toml\n") {
            let body = &rest[start + 8..];
            let end = body.find("```").expect("closed code block");
            let block = &body[..end];
            rest = &body[end + 3..];
            if block.trim_start().starts_with("# fragment") {
                block
                    .parse::<toml::Table>()
                    .unwrap_or_else(|e| panic!("{doc}: fragment is not TOML: {e}\n{block}"));
                continue;
            }
            complete += 1;
            let (s, r) = load_str_with_report(block, &repo(), Path::new(doc))
                .unwrap_or_else(|e| panic!("{e}"));
            assert!(r.warnings.is_empty(), "{doc}: {:?}", r.warnings);
            if block.contains("tests/data/cube.obj") {
                assert_eq!(s.meshes.len(), 2);
                assert!(s.meshes[1].closed);
                assert_eq!(s.meshes[1].albedo, [0.9, 0.1, 0.2]);
            }
        }
        assert!(
            complete >= least,
            "{doc}: {complete} complete example scenes"
        );
    }
}

#[test]
fn missing_file() {
    let path = data().join("no_such_scene.toml");
    let e = load(&path).unwrap_err();
    assert!(matches!(*e.kind, ErrorKind::Io(_)), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.contains("no_such_scene.toml") && msg.contains("expected"),
        "{msg}"
    );
}

#[test]
fn directory_as_scene() {
    let e = load(&data()).unwrap_err();
    assert!(matches!(*e.kind, ErrorKind::NotAFile), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.contains("tests/data") && msg.contains("expected"),
        "{msg}"
    );
}

#[test]
fn empty_file_lacks_camera() {
    let e = err("");
    assert!(matches!(*e.kind, ErrorKind::Schema(_)), "{e:?}");
    let msg = e.to_string();
    assert!(msg.starts_with("mem/scene.toml"), "{msg}");
    assert!(
        msg.contains("`camera`") && msg.contains("expected"),
        "{msg}"
    );
}

#[test]
fn syntax_error_has_its_line() {
    let text = format!("{CAMERA}{LIGHT}[[mesh]]\ntriangles = [[[0, 0, 0], [1, 0 0], [0, 1, 0]]]\n");
    let e = refused(&text, "triangles", &["syntax", "expected"]);
    assert!(matches!(*e.kind, ErrorKind::Syntax(_)), "{e:?}");
    assert!(!e.to_string().contains('\n'), "one line: {e}");
    let text = format!("{CAMERA}{LIGHT}{TRI}[render\nspp = 4\n");
    refused(&text, "[render", &["syntax"]);
}

#[test]
fn unknown_key() {
    let text =
        format!("{CAMERA}{LIGHT}[[light]]\na = [0, 0, 4]\nb = [0, 1, 4]\nintensty = 2\n{TRI}");
    let e = refused(&text, "intensty", &["light 2", "intensty", "expected"]);
    assert!(matches!(*e.kind, ErrorKind::Schema(_)), "{e:?}");
}

#[test]
fn wrong_type() {
    let text = format!(
        "{}{LIGHT}{TRI}",
        CAMERA.replace("width = 64", "width = \"640\"")
    );
    let e = refused(&text, "width", &["camera", "expected"]);
    assert!(matches!(*e.kind, ErrorKind::Schema(_)), "{e:?}");
}

#[test]
fn missing_key() {
    let text = format!("{CAMERA}[[light]]\na = [0, 0, 4]\n{TRI}");
    let e = err(&text);
    assert!(matches!(*e.kind, ErrorKind::Schema(_)), "{e:?}");
    let msg = e.to_string();
    assert!(msg.contains("`b`"), "{msg}");
}

#[test]
fn zero_length_light() {
    let text = format!("{CAMERA}{LIGHT}[[light]]\na = [0, 0, 3]\nb = [0, 0, 3]\n{TRI}");
    let e = refused(
        &text,
        "b = [0, 0, 3]",
        &["light 2", "zero length", "expected"],
    );
    assert!(matches!(*e.kind, ErrorKind::Light(_)), "{e:?}");
}

#[test]
fn non_finite_light() {
    for bad in ["nan", "inf", "-inf"] {
        let text = format!("{CAMERA}[[light]]\na = [0, {bad}, 3]\nb = [0, 0, 4]\n{TRI}");
        let e = refused(&text, bad, &["light 1", "non-finite", "expected"]);
        assert!(matches!(*e.kind, ErrorKind::Light(_)), "{e:?}");
    }
    let text = format!("{CAMERA}[[light]]\na = [0, 0, 3]\nb = [0, 0, 4]\nintensity = nan\n{TRI}");
    refused(&text, "intensity", &["light 1", "intensity"]);
    let text =
        format!("{CAMERA}[[light]]\na = [0, 0, 3]\nb = [0, 0, 4]\ncolor = [1, -1, 1]\n{TRI}");
    refused(&text, "color", &["light 1", "negative color"]);
}

#[test]
fn no_light_and_no_mesh() {
    let e = err(&format!("{CAMERA}{TRI}"));
    assert!(
        e.to_string().contains("expected at least one [[light]]"),
        "{e}"
    );
    let e = err(&format!("{CAMERA}{LIGHT}"));
    assert!(
        e.to_string().contains("expected at least one [[mesh]]"),
        "{e}"
    );
}

#[test]
fn absurd_resolution() {
    let text = format!(
        "{}{LIGHT}{TRI}",
        CAMERA
            .replace("width = 64", "width = 100000")
            .replace("height = 48", "height = 100000")
    );
    let e = refused(
        &text,
        "width",
        &["camera", "width = 100000", "at most 65536"],
    );
    assert!(matches!(*e.kind, ErrorKind::Invalid(_)), "{e:?}");
    // Each side fine, too many pixels.
    let text = format!(
        "{}{LIGHT}{TRI}",
        CAMERA
            .replace("width = 64", "width = 65536")
            .replace("height = 48", "height = 8192")
    );
    refused(&text, "width", &["2^28"]);
    let text = camera_with("height = 48", "height = 0");
    refused(&text, "height", &["height = 0", "expected"]);
    let text = camera_with("height = 48", "height = -3");
    refused(&text, "height", &["expected"]);
}

#[test]
fn bad_camera_values() {
    let text = format!("{CAMERA}fov_deg = 180\n{LIGHT}{TRI}");
    refused(&text, "fov_deg", &["fov_deg = 180", "(0, 180)"]);
    let text = format!("{CAMERA}up = [0, 10, -4]\n{LIGHT}{TRI}");
    refused(&text, "up =", &["parallel"]);
    let text = camera_with("look_at = [0, 0, 0]", "look_at = [0, -5, 2]");
    refused(&text, "look_at", &["look_at equals eye"]);
}

#[test]
fn bad_render_values() {
    let base = format!("{CAMERA}{LIGHT}{TRI}[render]\n");
    for (line, words) in [
        ("samples = 0", vec!["samples = 0", "1..=1048576"]),
        ("samples = 1048577", vec!["samples"]),
        ("spp = 5000", vec!["spp = 5000", "1..=4096"]),
        ("sectors = 0", vec!["sectors"]),
        ("bands = 70000", vec!["bands", "65536"]),
        ("sectors = 65536\nbands = 65536", vec!["2^26"]),
        ("ambient = [0, nan, 0]", vec!["ambient", "finite"]),
        ("background = [-1, 0, 0]", vec!["background", ">= 0"]),
    ] {
        let text = format!("{base}{line}\n");
        let first = line.lines().last().unwrap();
        let e = err(&text);
        check(&e, line_of(&text, first), &words);
        check(&e, line_of(&text, first), &["render", "expected"]);
    }
    let text = format!("{base}shadows = \"exact\"\n");
    refused(&text, "shadows", &["exact", "expected"]);
}

#[test]
fn mesh_with_no_or_two_sources() {
    let text = format!("{CAMERA}{LIGHT}[[mesh]]\nobj = \"cube.obj\"\ntriangles = [[[0, 0, 0], [1, 0, 0], [0, 1, 0]]]\n");
    let e = refused(
        &text,
        "triangles",
        &["mesh 1", "`obj`", "`triangles`", "expected exactly one"],
    );
    assert!(matches!(*e.kind, ErrorKind::Invalid(_)), "{e:?}");
    let text = format!("{CAMERA}{LIGHT}{TRI}[[mesh]]\nmaterial = {{ albedo = [1, 1, 1] }}\n");
    let e = err(&text);
    let header = text.rfind("[[mesh]]").unwrap();
    let header_line = text[..header].matches('\n').count() + 1;
    check(&e, header_line, &["mesh 2", "expected exactly one"]);
}

#[test]
fn bad_material_and_transform() {
    for (entry, key, words) in [
        (
            "material = { albedo = [0.5, -0.1, 0.5] }",
            "material",
            &["mesh 1", "albedo", "[0, 1]"][..],
        ),
        (
            "material = { albedo = [0.5, nan, 0.5] }",
            "material",
            &["albedo", "finite"],
        ),
        (
            "transform = { scale = [1, 0, 1] }",
            "transform",
            &["scale", "nonzero"],
        ),
        (
            "transform = { scale = \"big\" }",
            "transform",
            &["a number or an array of 3 numbers"],
        ),
        (
            "transform = { rotate = [0, 0, 90] }",
            "transform",
            &["rotate", "expected"],
        ),
    ] {
        let text = format!("{CAMERA}{LIGHT}{TRI}{entry}\n");
        refused(&text, key, words);
    }
}

#[test]
fn missing_obj() {
    let text = format!("{CAMERA}{LIGHT}[[mesh]]\nobj = \"nowhere/missing.obj\"\n");
    let e = refused(
        &text,
        "obj =",
        &["mesh 1", "nowhere/missing.obj", "expected"],
    );
    assert!(matches!(*e.kind, ErrorKind::Obj { .. }), "{e:?}");
}

/// An OBJ file that is cut off, refers to a vertex it lacks or holds a non-finite vertex:
/// the error names the OBJ file and its line, at the scene's `obj` line.
#[test]
fn obj_errors_name_the_obj_line() {
    for (file, line, words) in [
        ("truncated.obj", 4, &["truncated.obj:4", "expected 3"][..]),
        (
            "bad_index.obj",
            6,
            &["bad_index.obj:6", "vertex 9", "expected"],
        ),
        ("nan.obj", 3, &["nan.obj:3", "finite"]),
    ] {
        let text = format!("{CAMERA}{LIGHT}[[mesh]]\nobj = \"{file}\"\n");
        let e = refused(&text, "obj =", words);
        assert!(
            matches!(*e.kind, ErrorKind::Obj { line: Some(l), .. } if l == line),
            "{e:?}"
        );
    }
}

#[test]
fn missing_mtl_is_a_warning() {
    let text = format!("{CAMERA}{LIGHT}[[mesh]]\nobj = \"missing_mtl.obj\"\n");
    let (s, r) = parse(&text).unwrap();
    assert_eq!(s.meshes[0].albedo, [0.8; 3]);
    assert_eq!(s.meshes[0].name, "tri");
    assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
    assert!(
        r.warnings[0].contains("does_not_exist.mtl"),
        "{:?}",
        r.warnings
    );
}

#[test]
fn unknown_generator() {
    let text = format!(
        "{CAMERA}{LIGHT}[[mesh]]\ngenerator = \"no-such-thing\"\nparams = {{ size = 1 }}\n"
    );
    let e = refused(&text, "params", &["mesh 1", "no-such-thing"]);
    assert!(matches!(*e.kind, ErrorKind::Generator(_)), "{e:?}");
    let text = format!("{CAMERA}{LIGHT}[[mesh]]\ngenerator = \"no-such-thing\"\n");
    refused(&text, "generator", &["mesh 1", "no-such-thing"]);
    let text = format!("{CAMERA}{LIGHT}{TRI}params = {{ size = 1 }}\n");
    refused(&text, "params", &["`params` without `generator`"]);
}

#[test]
fn degenerate_triangles_are_skipped_and_counted() {
    let text = format!(
        "{CAMERA}{LIGHT}[[mesh]]\ntriangles = [\n\
         [[0, 0, 0], [1, 0, 0], [0, 1, 0]],\n\
         [[0, 0, 0], [0, 0, 0], [0, 1, 0]],\n\
         [[0, 0, 0], [1, 2, 3], [2, 4, 6]],\n\
         [[1, 1, 1], [1, 1, 1.00000000001], [1, 1, 1]],\n\
         [[0, 0, 0], [1, nan, 0], [0, 1, 0]],\n\
         [[0, 0, 0], [1, 0, 0], [0, 0, inf]],\n\
         ]\n{TRI}"
    );
    let (s, r) = parse(&text).unwrap();
    assert_eq!(r.skipped_degenerate, 5);
    assert_eq!(
        r.per_mesh,
        vec![("triangles".to_string(), 5), ("triangles".to_string(), 0)]
    );
    assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
    let line = line_of(&text, "triangles");
    assert!(
        r.warnings[0].starts_with(&format!("mem/scene.toml:{line}: mesh 1")),
        "{:?}",
        r.warnings
    );
    assert!(
        r.warnings[0].contains("skipped 5 degenerate"),
        "{:?}",
        r.warnings
    );
    assert_eq!(s.meshes[0].triangle_count(), 1);
    assert_eq!(s.meshes[0].positions.len(), 3, "unused vertices dropped");

    let text =
        format!("{CAMERA}{LIGHT}[[mesh]]\ntriangles = [[[0, 0, 0], [0, 0, 0], [0, 1, 0]]]\n");
    refused(&text, "triangles", &["mesh 1", "degenerate", "expected"]);
}

#[test]
fn transform_maps_points_and_normals() {
    // Scale 2, rotate 90 degrees about z, translate (10, 0, 0): (1, 0, 0) -> (2, 0, 0)
    // -> (0, 2, 0) -> (10, 2, 0). The quad's normal +z stays +z.
    let text = format!(
        "{CAMERA}{LIGHT}[[mesh]]\nobj = \"quad.obj\"\n\
         transform = {{ scale = 2, rotate_deg = [0, 0, 90], translate = [10, 0, 0] }}\n"
    );
    let (s, _) = parse(&text).unwrap();
    let m = &s.meshes[0];
    let world: Vec<[f32; 3]> = m
        .positions
        .iter()
        .map(|&p| s.world(p).as_vec3().to_array())
        .collect();
    assert!(world.contains(&[10.0, 2.0, 0.0]), "{:?}", world);
    assert!(world.contains(&[10.0, 0.0, 0.0]), "{:?}", world);
    assert!(world.contains(&[8.0, 2.0, 0.0]), "{:?}", world);
    assert_eq!(m.normals.as_ref().unwrap(), &vec![[0.0, 0.0, 1.0]; 4]);

    // Rotate 90 degrees about x: the +z normal becomes -y, and the winding follows.
    let text = format!(
        "{CAMERA}{LIGHT}[[mesh]]\nobj = \"quad.obj\"\ntransform = {{ rotate_deg = [90, 0, 0] }}\n"
    );
    let (s, _) = parse(&text).unwrap();
    let m = &s.meshes[0];
    let world: Vec<[f32; 3]> = m
        .positions
        .iter()
        .map(|&p| s.world(p).as_vec3().to_array())
        .collect();
    assert!(world.contains(&[1.0, 0.0, 1.0]), "{:?}", world);
    assert_eq!(m.normals.as_ref().unwrap()[0], [0.0, -1.0, 0.0]);
    for t in 0..m.triangle_count() {
        let [a, b, c] = m.triangle(t).map(glam::Vec3::from); // relative: differences are the same
        let n = (b - a).cross(c - a).normalize();
        assert!(
            (n - glam::Vec3::NEG_Y).length() < 1e-6,
            "winding follows normals"
        );
    }

    // Order: x first, then z. (1,0,0): x-rotation keeps it, z-rotation -> (0,1,0).
    // A z-first order would give (0,1,0) -> x-rotation -> (0,0,1).
    let text = format!(
        "{CAMERA}{LIGHT}[[mesh]]\ntriangles = [[[1, 0, 0], [0, 0, 5], [0, 5, 0]]]\n\
         transform = {{ rotate_deg = [90, 0, 90] }}\n"
    );
    let (s, _) = parse(&text).unwrap();
    assert_eq!(
        s.world(s.meshes[0].positions[0]).as_vec3().to_array(),
        [0.0, 1.0, 0.0]
    );

    // A non-uniform scale tilts normals by the inverse transpose: the plane x + z = 0
    // (normal (1, 0, 1)) scaled by 2 along x is x + 2z = 0, normal (1, 0, 2)/sqrt5.
    let text = format!(
        "{CAMERA}{LIGHT}[[mesh]]\nobj = \"tilted.obj\"\ntransform = {{ scale = [2, 1, 1] }}\n"
    );
    let (s, _) = parse(&text).unwrap();
    let n = glam::Vec3::from(s.meshes[0].normals.as_ref().unwrap()[0]);
    assert!(
        (n - glam::Vec3::new(1.0, 0.0, 2.0).normalize()).length() < 1e-6,
        "{n}"
    );
    let [a, b, c] = s.meshes[0].triangle(0).map(glam::Vec3::from);
    assert!(((b - a).cross(c - a).normalize() - n).length() < 1e-6);
}

#[test]
fn mirroring_keeps_the_cube_outward() {
    let text = format!(
        "{CAMERA}{LIGHT}[[mesh]]\nobj = \"cube.obj\"\ntransform = {{ scale = [-1, 1, 1] }}\n"
    );
    let (s, _) = parse(&text).unwrap();
    assert!(s.meshes[0].closed);
    assert!(s.meshes[0].signed_volume() > 0.0);
}

#[test]
fn mtl_kd_and_override() {
    let text = format!("{CAMERA}{LIGHT}[[mesh]]\nobj = \"cube.obj\"\n");
    let (s, r) = parse(&text).unwrap();
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    assert_eq!(s.meshes.len(), 1);
    assert_eq!(s.meshes[0].name, "cube");
    assert_eq!(s.meshes[0].albedo, [0.9, 0.1, 0.2]);
    let text = format!(
        "{CAMERA}{LIGHT}[[mesh]]\nobj = \"cube.obj\"\nmaterial = {{ albedo = [0.25, 0.5, 1.0] }}\n"
    );
    let (s, _) = parse(&text).unwrap();
    assert_eq!(s.meshes[0].albedo, [0.25, 0.5, 1.0]);
}

#[test]
fn closed_cube_and_open_quad() {
    let text =
        format!("{CAMERA}{LIGHT}[[mesh]]\nobj = \"cube.obj\"\n[[mesh]]\nobj = \"quad.obj\"\n");
    let (s, _) = parse(&text).unwrap();
    let cube = &s.meshes[0];
    assert_eq!(cube.triangle_count(), 12);
    assert_eq!(cube.positions.len(), 8);
    assert!(cube.closed);
    assert!((cube.signed_volume() - 1.0).abs() < 1e-12);
    let quad = &s.meshes[1];
    assert_eq!(quad.triangle_count(), 2);
    assert!(!quad.closed);
    assert!(quad.normals.is_some());

    // An inline tetrahedron is closed too: equal positions are shared.
    let text = format!(
        "{CAMERA}{LIGHT}[[mesh]]\ntriangles = [\n\
         [[0, 0, 0], [0, 1, 0], [1, 0, 0]],\n\
         [[0, 0, 0], [1, 0, 0], [0, 0, 1]],\n\
         [[0, 0, 0], [0, 0, 1], [0, 1, 0]],\n\
         [[1, 0, 0], [0, 1, 0], [0, 0, 1]],\n]\n"
    );
    let (s, _) = parse(&text).unwrap();
    assert!(s.meshes[0].closed);
    assert!(s.meshes[0].signed_volume() > 0.0);
}

#[test]
fn load_from_disk_resolves_relative_paths() {
    let dir = std::env::temp_dir().join(format!("penumbra-scene-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(data().join("cube.obj"), dir.join("cube.obj")).unwrap();
    let path = dir.join("s.toml");
    std::fs::write(
        &path,
        format!("{CAMERA}{LIGHT}[[mesh]]\nobj = \"cube.obj\"\n"),
    )
    .unwrap();
    let (s, r) = load_with_report(&path).unwrap();
    // The MTL was not copied: a warning, grey.
    assert_eq!(s.meshes[0].albedo, [0.8; 3]);
    assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
    std::fs::write(
        &path,
        format!("{CAMERA}{LIGHT}[[mesh]]\nobj = \"gone.obj\"\n"),
    )
    .unwrap();
    let e = load(&path).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.starts_with(&format!("{}:10:7:", path.display())),
        "{msg}"
    );
    assert!(msg.contains("gone.obj"), "{msg}");
    let _ = load_str("", &dir, Path::new("x.toml")).unwrap_err();
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn context_survives_multi_line_arrays() {
    let text = format!(
        "{CAMERA}{LIGHT}[[mesh]]\ntriangles = [\n  [[0, 0, 0], [1, 0, 0], [0, 1, 0]],\n]\n\
         [[mesh]]\nobj = \"cube.obj\"\nmaterial = {{ albedo = [1, 1, 1], shiny = true }}\n"
    );
    refused(&text, "material", &["mesh 2", "shiny", "expected"]);
}

/// Texture coordinates and normals are held to the rule of vertices: a coordinate that is
/// not finite in f32 (`nan`, `inf`, `1e39`) is an error naming the OBJ file and its line,
/// not a face rendered black or a normal quietly replaced.
#[test]
fn obj_non_finite_texture_coordinate_or_normal() {
    let d = tempfile::tempdir().unwrap();
    for (line, what) in [
        ("vt nan nan", "texture coordinate"),
        ("vt inf inf", "texture coordinate"),
        ("vt 1e39 1e39", "texture coordinate"),
        ("vt 0 -inf", "texture coordinate"),
        ("vn nan 0 1", "normal"),
        ("vn 0 0 1e39", "normal"),
    ] {
        std::fs::write(
            d.path().join("m.obj"),
            format!("v 0 0 0\nv 1 0 0\nv 0 1 0\n{line}\nvt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1\n"),
        )
        .unwrap();
        let text = format!("{CAMERA}{LIGHT}[[mesh]]\nobj = \"m.obj\"\n");
        let e = match load_str_with_report(&text, d.path(), Path::new("mem/scene.toml")) {
            Ok(_) => panic!("{line}: accepted"),
            Err(e) => e,
        };
        assert!(
            matches!(*e.kind, ErrorKind::Obj { line: Some(4), .. }),
            "{line}: {e:?}"
        );
        check(
            &e,
            line_of(&text, "obj ="),
            &["m.obj:4", what, "not finite", "expected finite"],
        );
    }
}
