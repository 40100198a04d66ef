//! The command line end to end: the README's first command, `--help`, determinism across
//! thread counts, and the probe's output format.

mod common;

use std::path::{Path, PathBuf};

use common::cli::{bin, out_dir};

fn render(args: &[&str], out: &Path) {
    let o = bin()
        .arg("render")
        .args(args)
        .arg("-o")
        .arg(out)
        .arg("--quiet")
        .current_dir(common::repo())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn luminance(p: &Path) -> Vec<f32> {
    let img = image::open(p).unwrap().to_rgb8();
    img.pixels()
        .map(|p| 0.2126 * p[0] as f32 + 0.7152 * p[1] as f32 + 0.0722 * p[2] as f32)
        .collect()
}

/// The README's first command renders the teapot scene with the grid's shadow visible
/// (analytic shadows, the default): compared with the unshadowed render, a good share of the pixels is
/// clearly darker.
#[test]
fn readme_render_shows_the_grid_shadow() {
    let d = out_dir("readme");
    let (shadowed, lit) = (d.join("teapot.png"), d.join("lit.png"));
    render(
        &[
            "scenes/teapot-grid.toml",
            "--width",
            "160",
            "--height",
            "120",
        ],
        &shadowed,
    );
    render(
        &[
            "scenes/teapot-grid.toml",
            "--width",
            "160",
            "--height",
            "120",
            "--shadows",
            "none",
        ],
        &lit,
    );
    let (s, l) = (luminance(&shadowed), luminance(&lit));
    let darker = s.iter().zip(&l).filter(|(s, l)| **s < 0.8 * **l).count();
    // The grid's bars cover roughly a quarter of the base plane's shadow; the teapot's
    // shadow adds more. 10% of the image is a conservative floor.
    assert!(
        darker * 10 > s.len(),
        "only {darker} of {} pixels in shadow",
        s.len()
    );
}

/// A scene without `[render] shadows` renders analytic shadows, and the summary names the
/// method in words (not a Debug dump of its options).
#[test]
fn default_render_is_analytic_and_named_in_words() {
    let d = out_dir("default-method");
    let scene = d.join("s.toml");
    std::fs::write(
        &scene,
        "[camera]\neye = [0, -3, 2]\nlook_at = [0, 0, 0]\nwidth = 16\nheight = 12\n\
         [[light]]\na = [-1, 0, 2]\nb = [1, 0, 2]\n\
         [[mesh]]\ngenerator = \"plane\"\nparams = { size = [4, 4] }\n\
         [[mesh]]\ngenerator = \"box\"\nparams = { min = [-0.2, -0.2, 0.3], max = [0.2, 0.2, 0.6] }\n",
    )
    .unwrap();
    let o = bin()
        .args(["render"])
        .arg(&scene)
        .arg("-o")
        .arg(d.join("s.png"))
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(
            "analytic shadows (exact visible intervals; silhouette events on an edge buffer"
        ),
        "{err}"
    );
    assert!(!err.contains("Analytic {"), "{err}");
}

/// Same scene and flags give the same bytes whatever the thread count.
#[test]
fn output_is_independent_of_thread_count() {
    let d = out_dir("threads");
    for mode in ["sampled", "analytic"] {
        let mut files = vec![];
        for t in ["1", "2", "3"] {
            let f = d.join(format!("{mode}-{t}.png"));
            render(
                &[
                    "scenes/airplane-blocks.toml",
                    "--width",
                    "96",
                    "--height",
                    "72",
                    "--spp",
                    "2",
                    "--shadows",
                    mode,
                    "--threads",
                    t,
                ],
                &f,
            );
            files.push(std::fs::read(&f).unwrap());
        }
        assert!(
            files.windows(2).all(|w| w[0] == w[1]),
            "{mode}: images differ"
        );
    }
}

/// `render --help` documents every option: each option line carries a description.
#[test]
fn render_help_documents_every_option() {
    let o = bin().args(["render", "--help"]).output().unwrap();
    let help = String::from_utf8(o.stdout).unwrap();
    let expected = [
        "--output",
        "--shadows",
        "--samples",
        "--sampling",
        "--method",
        "--grid",
        "--sectors",
        "--bands",
        "--spp",
        "--width",
        "--height",
        "--exposure",
        "--threads",
        "--no-cull",
        "--quiet",
        "--help",
    ];
    for flag in expected {
        assert!(help.contains(flag), "--help lacks {flag}:\n{help}");
    }
    for line in help.lines().filter(|l| l.trim_start().starts_with('-')) {
        // `  -o, --output <OUTPUT>      Output image: ...`: after the flag and its value
        // name there must be words.
        let t = line.trim_start();
        let rest = t.split("  ").skip(1).map(str::trim).find(|s| !s.is_empty());
        assert!(
            rest.is_some_and(|r| r.len() >= 8),
            "undocumented option: {line}"
        );
    }
}

fn probe(args: &[&str]) -> String {
    let o = bin()
        .arg("probe")
        .args(args)
        .current_dir(common::repo())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

fn points_file() -> PathBuf {
    // A row of points on the base plane of teapot-grid, through the grid's shadow and
    // the teapot's, normal up; and one under the teapot's body (in its shadow).
    let mut s = String::from("x,y,z,nx,ny,nz\n");
    for i in 0..40 {
        let x = -1.5 + 3.0 * i as f64 / 39.0;
        s += &format!("{x},{},0,0,0,1\n", 0.3 * x);
    }
    s += "0.05,0.02,0,0,0,1\n";
    common::temp_file("probe", "points.csv", &s)
}

fn rows(csv: &str) -> Vec<Vec<String>> {
    csv.lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

fn parse_intervals(s: &str) -> Vec<[f64; 2]> {
    if s.is_empty() {
        return vec![];
    }
    s.split(';')
        .map(|iv| {
            let (a, b) = iv.split_once(':').unwrap();
            [a.parse().unwrap(), b.parse().unwrap()]
        })
        .collect()
}

#[test]
fn probe_format_and_methods_agree() {
    let pts = points_file();
    let pts = pts.to_str().unwrap();
    let rob = probe(&["scenes/teapot-grid.toml", "--points", pts]);
    assert!(rob.starts_with("point,light,irradiance,visible_fraction,intervals\n"));
    let rob_rows = rows(&rob);
    assert_eq!(rob_rows.len(), 41);
    let mut partial = 0;
    for r in &rob_rows {
        assert_eq!(r.len(), 5, "{r:?}");
        let e: f64 = r[2].parse().unwrap();
        let f: f64 = r[3].parse().unwrap();
        assert!(e.is_finite() && e >= 0.0 && (0.0..=1.0).contains(&f));
        let iv = parse_intervals(&r[4]);
        let len: f64 = iv.iter().map(|i| i[1] - i[0]).sum();
        // visible_fraction is the measure of the intervals (17 significant digits).
        assert!((len - f).abs() < 1e-15, "{r:?}");
        if f > 0.0 && f < 1.0 {
            partial += 1;
        }
    }
    assert!(partial >= 5, "the row should cross penumbrae: {partial}");
    // The point under the teapot is fully shadowed.
    assert_eq!(rob_rows[40][3].parse::<f64>().unwrap(), 0.0);
    for m in ["brute", "lightbuffer", "grid", "combined"] {
        let other = rows(&probe(&[
            "scenes/teapot-grid.toml",
            "--points",
            pts,
            "--method",
            m,
        ]));
        for (a, b) in rob_rows.iter().zip(&other) {
            let (ia, ib) = (parse_intervals(&a[4]), parse_intervals(&b[4]));
            assert_eq!(ia.len(), ib.len(), "{m}: {a:?} vs {b:?}");
            for (x, y) in ia.iter().zip(&ib) {
                // 1e-9 in the light parameter, the oracle tests' bound.
                assert!(
                    (x[0] - y[0]).abs() < 1e-9 && (x[1] - y[1]).abs() < 1e-9,
                    "{m}: {a:?} vs {b:?}"
                );
            }
        }
    }
    // Sampled at 4096 stratified samples: the irradiance agrees with the analytic one to
    // the jittered-sampling error, ~ (number of visibility steps) / N of the lit value.
    let smp = rows(&probe(&[
        "scenes/teapot-grid.toml",
        "--points",
        pts,
        "--shadows",
        "sampled",
        "--samples",
        "4096",
    ]));
    let lit = rows(&probe(&[
        "scenes/teapot-grid.toml",
        "--points",
        pts,
        "--shadows",
        "none",
    ]));
    for ((a, s), l) in rob_rows.iter().zip(&smp).zip(&lit) {
        let (ea, es, el): (f64, f64, f64) = (
            a[2].parse().unwrap(),
            s[2].parse().unwrap(),
            l[2].parse().unwrap(),
        );
        assert!(s[4].is_empty());
        assert!(
            (ea - es).abs() <= 2e-3 * el + 1e-12,
            "analytic {ea} sampled {es} lit {el}"
        );
    }
}

#[test]
fn probe_offset_moves_the_visibility_point() {
    // A point 0.5 above the floor under the grid, normal up: moved 1.5 up it sits above the
    // grid and sees the whole light; with offset 0 the grid hides part of it.
    let s = "x,y,z,nx,ny,nz\n0.5,0.5,0.5,0,0,1\n";
    let p = common::temp_file("probe-offset", "p.csv", s);
    let p = p.to_str().unwrap();
    let far = rows(&probe(&[
        "scenes/teapot-grid.toml",
        "--points",
        p,
        "--offset",
        "1.5",
    ]));
    assert_eq!(far[0][3].parse::<f64>().unwrap(), 1.0, "{far:?}");
    let zero = rows(&probe(&[
        "scenes/teapot-grid.toml",
        "--points",
        p,
        "--offset",
        "0",
    ]));
    let f0: f64 = zero[0][3].parse().unwrap();
    assert!(f0 < 1.0, "under the grid some light is hidden: {zero:?}");
    // The kernel is evaluated at the point as given, so the unshadowed irradiance is the
    // same for both offsets: E / visible fraction agree within the closed form's rounding
    // where the light is whole.
    let e_far: f64 = far[0][2].parse().unwrap();
    let lit = rows(&probe(&[
        "scenes/teapot-grid.toml",
        "--points",
        p,
        "--shadows",
        "none",
    ]));
    let e_lit: f64 = lit[0][2].parse().unwrap();
    assert!((e_far - e_lit).abs() <= 1e-12 * e_lit, "{e_far} {e_lit}");
}

/// Every shipped scene loads without warnings.
#[test]
fn shipped_scenes_load() {
    let mut n = 0;
    for e in std::fs::read_dir(common::repo().join("scenes")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let (_, report) =
                penumbra::scene::load::load_with_report(&p).unwrap_or_else(|e| panic!("{e}"));
            assert!(
                report.warnings.is_empty(),
                "{}: {:?}",
                p.display(),
                report.warnings
            );
            n += 1;
        }
    }
    assert!(n >= 2);
}

/// Runs penumbra with `args` and stdout piped, reads `lines` lines of it (none: the pipe is
/// closed before the command writes anything) and closes the pipe, as `| head -N` does.
/// Returns the exit status and stderr.
fn with_stdout_closed(args: &[&str], lines: usize) -> (std::process::ExitStatus, String) {
    use std::io::BufRead;
    use std::process::Stdio;
    let mut child = common::cli::bin()
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = child.stderr.take().unwrap();
    let t_err = std::thread::spawn(move || {
        let mut v = Vec::new();
        std::io::Read::read_to_end(&mut err, &mut v).ok();
        String::from_utf8_lossy(&v).into_owned()
    });
    {
        let mut out = std::io::BufReader::new(child.stdout.take().unwrap());
        for _ in 0..lines {
            let mut l = String::new();
            out.read_line(&mut l).unwrap();
            assert!(!l.is_empty(), "{args:?}: stdout ended early");
        }
        // Dropped here: the reader is gone, further writes get EPIPE.
    }
    let t = std::time::Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if t.elapsed() > std::time::Duration::from_secs(120) {
            let _ = child.kill();
            panic!("{args:?}: still running after its stdout closed");
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    };
    (status, t_err.join().unwrap())
}

/// A command whose stdout closes stops quietly with exit 0 (`penumbra probe ... | head -1`):
/// no "Broken pipe" panic, no backtrace, no error message.
fn stops_quietly(args: &[&str], lines: usize) {
    let (status, err) = with_stdout_closed(args, lines);
    assert!(!err.contains("panicked"), "{args:?}:\n{err}");
    assert!(!err.contains("error"), "{args:?}:\n{err}");
    assert_eq!(status.code(), Some(0), "{args:?}: {status:?}\n{err}");
}

/// `probe | head -1`: far more CSV than a pipe holds, so the write meets the closed pipe.
#[test]
fn probe_into_a_closed_pipe_stops_quietly() {
    let mut s = String::from("x,y,z,nx,ny,nz\n");
    for i in 0..5000 {
        let x = -1.5 + 3.0 * i as f64 / 4999.0;
        s += &format!("{x},{},0,0,0,1\n", 0.3 * x);
    }
    let pts = common::temp_file("probe-pipe", "points.csv", &s);
    let pts = pts.to_str().unwrap();
    stops_quietly(
        &[
            "probe",
            "scenes/teapot-grid.toml",
            "--points",
            pts,
            "--shadows",
            "none",
        ],
        1,
    );
}

/// `stability | head`, `stats | head` and `scaling | head`: the pipe is closed before the
/// table is printed.
#[test]
fn tables_into_a_closed_pipe_stop_quietly() {
    stops_quietly(&["stability", "--cases", "1,2"], 0);
    let stats = [
        "stats",
        "scenes/teapot-grid.toml",
        "--width",
        "32",
        "--height",
        "24",
        "--repeat",
        "1",
        "--resolutions",
        "rob:90x10",
    ];
    stops_quietly(&[&stats[..], &["--methods", "rob"]].concat(), 0);
    stops_quietly(&[&stats[..], &["--csv"]].concat(), 0);
    stops_quietly(
        &[
            "scaling",
            "--triangles",
            "12",
            "--width",
            "16",
            "--height",
            "12",
        ],
        0,
    );
}

/// `--samples`, `--spp` and `--sampling` say in `--help` what they default to: the scene's
/// `[render]` value, and the value a scene without one gets.
#[test]
fn help_shows_the_defaults_of_samples_spp_and_sampling() {
    let d = penumbra::RenderSettings::default();
    for cmd in ["render", "probe", "compare"] {
        let o = bin().args([cmd, "--help"]).output().unwrap();
        let help = String::from_utf8(o.stdout).unwrap();
        let line = |flag: &str| {
            help.lines()
                .find(|l| l.trim_start().starts_with(flag))
                .map(str::to_string)
        };
        let mut wanted = vec![("--spp", format!("else {}", d.spp))];
        if cmd != "compare" {
            wanted.push(("--samples", format!("else {}", d.samples)));
            let sampling = format!("{:?}", d.sampling).to_lowercase();
            wanted.push(("--sampling", format!("else {sampling}")));
        }
        for (flag, needle) in wanted {
            let Some(l) = line(flag) else {
                assert!(
                    cmd == "probe" && flag == "--spp",
                    "{cmd} --help lacks {flag}"
                );
                continue;
            };
            assert!(
                l.contains("the scene's") && l.contains(&needle),
                "{cmd} {flag}: expected `{needle}`: {l}"
            );
        }
    }
}

/// Warnings read like errors: `warning: MESSAGE`, with neither a timestamp nor a module path
/// (they used to read `[2026-01-01T00:00:00Z WARN  penumbra::scene::load] MESSAGE`).
#[test]
fn warnings_and_errors_share_one_style() {
    let d = common::cli::out_dir("warning-style");
    let scene = d.join("w.toml");
    std::fs::write(
        &scene,
        "[camera]\neye = [0, -5, 2]\nlook_at = [0, 0, 0]\nwidth = 8\nheight = 6\n\
         [[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\n\
         [[mesh]]\ntriangles = [[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 0], [0, 0, 0], [0, 0, 0]]]\n",
    )
    .unwrap();
    let out = d.join("w.png");
    let (_, err) =
        common::cli::succeeds(&["render", common::cli::s(&scene), "-o", common::cli::s(&out)]);
    let warning = err
        .lines()
        .find(|l| l.contains("degenerate"))
        .unwrap_or_else(|| panic!("no warning:\n{err}"));
    assert!(
        warning.starts_with("warning: ") && warning.contains("w.toml:10"),
        "{warning}"
    );
    assert!(
        !warning.contains("penumbra::") && !warning.contains("WARN"),
        "{warning}"
    );
    let err = common::cli::refused(&["render", "no-such-scene.toml"], &["no-such-scene.toml"]);
    assert!(err.starts_with("error: "), "{err}");
}

/// The README's "As a library" program is the crate-level doctest (less its hidden lines),
/// so that `cargo test` compiles and runs the example a newcomer copies.
#[test]
fn the_readme_library_example_is_the_crate_doctest() {
    let readme = std::fs::read_to_string(common::repo().join("README.md")).unwrap();
    let section = readme
        .split("\n## As a library")
        .nth(1)
        .expect("README has an \"As a library\" section");
    let example: Vec<&str> = section
        .split("```rust\n")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .expect("the section has a rust block")
        .lines()
        .collect();
    let lib = std::fs::read_to_string(common::repo().join("src/lib.rs")).unwrap();
    let doc: Vec<&str> = lib
        .lines()
        .filter_map(|l| l.strip_prefix("//!"))
        .map(|l| l.strip_prefix(' ').unwrap_or(l))
        .skip_while(|l| *l != "```")
        .skip(1)
        .take_while(|l| *l != "```")
        .filter(|l| !l.trim_start().starts_with("# "))
        .collect();
    assert_eq!(example, doc);
}
