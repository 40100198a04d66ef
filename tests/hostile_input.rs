//! Hostile and careless input: non-regular files, an unbounded
//! thread count, an output path that cannot be written. Each ends in exit 2 with a message
//! naming the cause, within seconds, and no hang.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::cli;
use common::cli::s;

const SCENE: &str = "[camera]\neye = [0, -5, 2]\nlook_at = [0, 0, 0]\nwidth = 32\nheight = 24\n\
                     [[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\n";

/// Runs penumbra with a deadline (a hang fails the test instead of blocking it).
/// `tri.toml` in `dir`: the test scene with one triangle, a valid scene to point hostile
/// arguments at.
fn one_triangle_scene(dir: &Path) -> PathBuf {
    let scene = dir.join("tri.toml");
    std::fs::write(
        &scene,
        format!("{SCENE}[[mesh]]\ntriangles = [[[0, 0, 0], [1, 0, 0], [0, 1, 0]]]\n"),
    )
    .unwrap();
    scene
}

/// Runs penumbra with `args`, killed (and the test failed) after `deadline`.
fn run(args: &[&str], deadline: Duration) -> Output {
    cli::run_within(cli::bin().args(args), deadline)
}

fn fifo(dir: &Path, name: &str) -> PathBuf {
    let p = dir.join(name);
    let ok = Command::new("mkfifo").arg(&p).status().unwrap().success();
    assert!(ok, "mkfifo {}", p.display());
    p
}

#[test]
fn fifos_and_devices_are_refused_at_once() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out.png");
    // The scene itself.
    let f = fifo(d.path(), "scene.toml");
    cli::refused_within(
        &["render", s(&f), "-o", s(&out)],
        10,
        &["scene.toml", "a FIFO, not a regular file"],
    );
    cli::refused_within(
        &["render", "/dev/zero", "-o", s(&out)],
        10,
        &["a character device"],
    );
    // An OBJ.
    fifo(d.path(), "mesh.obj");
    let scene = d.path().join("obj.toml");
    std::fs::write(&scene, format!("{SCENE}[[mesh]]\nobj = \"mesh.obj\"\n")).unwrap();
    cli::refused_within(
        &["render", s(&scene), "-o", s(&out)],
        10,
        &["mesh.obj", "a FIFO"],
    );
    // Probe points.
    let scene = one_triangle_scene(d.path());
    let pts = fifo(d.path(), "points.csv");
    cli::refused_within(
        &["probe", s(&scene), "--points", s(&pts)],
        10,
        &["points.csv", "a FIFO"],
    );
    // An MTL on /dev/zero is a warning, and the render goes on.
    std::fs::write(
        d.path().join("cube.obj"),
        "mtllib /dev/zero\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    let scene = d.path().join("mtl.toml");
    std::fs::write(&scene, format!("{SCENE}[[mesh]]\nobj = \"cube.obj\"\n")).unwrap();
    let o = run(
        &["render", s(&scene), "-q", "-o", s(&out)],
        Duration::from_secs(20),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("a character device"), "{err}");
}

#[test]
fn thread_counts_are_bounded() {
    let d = tempfile::tempdir().unwrap();
    let scene = one_triangle_scene(d.path());
    let out = d.path().join("out.png");
    for cmd in ["render", "probe"] {
        let mut args = vec![cmd, s(&scene), "--threads", "100000"];
        if cmd == "render" {
            args.extend(["-o", s(&out)]);
        } else {
            args.extend(["--points", s(&scene)]);
        }
        cli::refused_within(&args, 10, &["--threads 100000", "from 1 to 1024"]);
    }
    let help = run(&["render", "--help"], Duration::from_secs(10));
    let help = String::from_utf8_lossy(&help.stdout);
    assert!(help.contains("1 to 1024"), "{help}");
    assert!(help.contains("2^20 pixel samples"), "{help}");
}

/// The output is checked before the render: a slow render (4096 samples per pixel) with a
/// bad output path fails in well under its running time.
#[test]
fn a_bad_output_path_fails_before_any_work() {
    let d = tempfile::tempdir().unwrap();
    let scene = one_triangle_scene(d.path());
    let slow = ["--spp", "4096", "--width", "640", "--height", "480"];
    let tiff = d.path().join("out.tiff");
    let mut a = vec!["render", s(&scene), "-o", s(&tiff)];
    a.extend(slow);
    cli::refused_within(
        &a,
        5,
        &["out.tiff", "expected a path ending in .png or .exr"],
    );
    let nodir = d.path().join("no/such/folder/out.png");
    let mut a = vec!["render", s(&scene), "-o", s(&nodir)];
    a.extend(slow);
    cli::refused_within(&a, 5, &["does not exist"]);
    assert!(std::fs::read_dir(d.path())
        .unwrap()
        .all(|e| { !e.unwrap().file_name().to_string_lossy().ends_with(".tmp") }));
}

/// A render whose estimate passes the memory limit is refused up front.
#[test]
fn a_render_beyond_the_memory_limit_is_refused_up_front() {
    let d = tempfile::tempdir().unwrap();
    let scene = one_triangle_scene(d.path());
    let out = d.path().join("out.png");
    cli::refused_within(
        &[
            "render",
            s(&scene),
            "-o",
            s(&out),
            "--width",
            "16384",
            "--height",
            "16384",
            "--max-memory",
            "1",
        ],
        5,
        &["estimated", "frame 6.00 GiB", "1.00 GiB --max-memory"],
    );
}

/// The names of the temporary files penumbra left in `dir`.
fn leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".penumbra-"))
        .collect()
}

/// A scene with a triangle under the light, and an old image at `old` rendered from it.
fn scene_and_old_image(dir: &Path, old: &Path) -> (PathBuf, Vec<u8>) {
    let scene = dir.join("tri.toml");
    std::fs::write(
        &scene,
        format!("{SCENE}[[mesh]]\ntriangles = [[[-3, -3, 0], [3, -3, 0], [0, 3, 0]]]\n"),
    )
    .unwrap();
    let out = run(
        &["render", s(&scene), "-o", s(old), "-q"],
        Duration::from_secs(20),
    );
    assert!(out.status.success(), "{out:?}");
    (scene, std::fs::read(old).unwrap())
}

/// A write past the file-size limit (SIGXFSZ, then EFBIG) fails with exit 2 naming the
/// file and the cause, removes its temporary file and leaves the old image as it was.
#[test]
fn a_write_past_the_file_size_limit_leaves_no_temporary_file() {
    let d = tempfile::tempdir().unwrap();
    for name in ["out.exr", "out.png"] {
        let old = d.path().join(name);
        let (scene, before) = scene_and_old_image(d.path(), &old);
        // 1 block of 512 or 1024 bytes: a 256 x 256 image does not fit in either format.
        let cmd = format!(
            "ulimit -f 1; exec '{}' render '{}' -o '{}' -q --width 256 --height 256",
            env!("CARGO_BIN_EXE_penumbra"),
            s(&scene),
            s(&old)
        );
        let out = Command::new("bash")
            .args(["-c", &cmd])
            .stdin(Stdio::null())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {out:?}");
        for needle in [name, "cannot write the image", "File too large"] {
            assert!(
                err.contains(needle),
                "{name}: stderr lacks `{needle}`:\n{err}"
            );
        }
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(leftovers(d.path()), Vec::<String>::new());
        assert!(std::fs::read(&old).unwrap() == before, "{name} was changed");
    }
}

/// A signal `sig` (number `num`) sent while the image is being written removes the
/// temporary file; the process dies of the signal (the shell's 128 + num) and the old image is
/// as it was. SIGPIPE (`num` 13), which the process ignores, lets the write finish: the new
/// image replaces the old one and exit is 0. The render runs under `ulimit -c 0` so that
/// SIGQUIT leaves no core file.
fn signal_during_the_write(sig: &str, num: i32) {
    use std::os::unix::process::ExitStatusExt;
    let d = tempfile::tempdir().unwrap();
    let old = d.path().join("big.exr");
    let (scene, before) = scene_and_old_image(d.path(), &old);
    // The write of a 2048 x 1024 EXR takes about 0.1 s: the poll below, every millisecond,
    // sees its temporary file with data in it. A machine so fast that it does not gets
    // three tries before the test fails.
    for _ in 0..3 {
        let cmd = format!(
            "ulimit -c 0; exec '{}' render '{}' -o '{}' -q --width 2048 --height 1024",
            env!("CARGO_BIN_EXE_penumbra"),
            s(&scene),
            s(&old)
        );
        let mut child = Command::new("bash")
            .args(["-c", &cmd])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // The temporary file: `.big.exr.penumbra-PID.RANDOM.tmp` (bash execs penumbra, so
        // the PID is the child's).
        let prefix = format!(".big.exr.penumbra-{}.", child.id());
        let writing = || {
            std::fs::read_dir(d.path()).unwrap().any(|e| {
                let e = e.unwrap();
                let n = e.file_name().to_string_lossy().into_owned();
                n.starts_with(&prefix)
                    && n.ends_with(".tmp")
                    && e.metadata().is_ok_and(|m| m.len() > 0)
            })
        };
        let t = Instant::now();
        let mut sent = false;
        while child.try_wait().unwrap().is_none() {
            assert!(t.elapsed() < Duration::from_secs(60), "render hangs");
            if writing() {
                let ok = Command::new("kill")
                    .args(["-s", sig, &child.id().to_string()])
                    .status()
                    .unwrap()
                    .success();
                assert!(ok, "kill -s {sig}");
                sent = true;
                break;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        let out = child.wait_with_output().unwrap();
        if !sent {
            // Finished before the poll saw the write: put the old image back and try again.
            assert!(out.status.success(), "{out:?}");
            std::fs::write(&old, &before).unwrap();
            continue;
        }
        let status = out.status;
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(leftovers(d.path()), Vec::<String>::new(), "SIG{sig}");
        if num == 13 {
            assert_eq!(status.code(), Some(0), "SIGPIPE: {status:?} {err}");
            assert!(
                std::fs::read(&old).unwrap() != before,
                "big.exr not written"
            );
            return;
        }
        assert!(
            status.signal() == Some(num) || status.code() == Some(128 + num),
            "expected death by SIG{sig}: {status:?} {err}"
        );
        assert!(
            std::fs::read(&old).unwrap() == before,
            "SIG{sig}: big.exr was changed"
        );
        return;
    }
    panic!("three renders finished before their write was seen");
}

/// SIGTERM while the image is being written removes the temporary file; the process dies of
/// the signal (the shell's 143) and the old image is as it was.
#[test]
fn sigterm_during_the_write_leaves_no_temporary_file() {
    signal_during_the_write("TERM", 15);
}

/// Every other signal whose default action ends the process (hangup, interrupt, quit, the
/// alarms, the CPU-time limit, the user signals) removes the temporary file as SIGTERM
/// does; SIGPIPE is ignored and the image is written.
#[test]
fn every_fatal_signal_during_the_write_leaves_no_temporary_file() {
    for (sig, num) in [
        ("HUP", 1),
        ("INT", 2),
        ("QUIT", 3),
        ("USR1", 10),
        ("USR2", 12),
        ("ALRM", 14),
        ("XCPU", 24),
        ("VTALRM", 26),
        ("PROF", 27),
        ("PIPE", 13),
    ] {
        signal_during_the_write(sig, num);
    }
}

/// `quad.toml` in `dir`: a quad per texture of `textures` (file names under `dir/maps`),
/// each through its own material in `quad.mtl`, whose `map_Kd` lines are lines 2, 4, 6, ...
fn textured_scene(dir: &Path, textures: &[&str]) -> PathBuf {
    let (mut obj, mut mtl) = (String::from("mtllib quad.mtl\n"), String::new());
    for (k, t) in textures.iter().enumerate() {
        let x = 2 * k;
        obj += &format!(
            "v {x} 0 0\nv {} 0 0\nv {} 1 0\nv {x} 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
             usemtl m{k}\nf -4/-4 -3/-3 -2/-2 -1/-1\n",
            x + 1,
            x + 1
        );
        mtl += &format!("newmtl m{k}\nmap_Kd maps/{t}\n");
    }
    std::fs::create_dir_all(dir.join("maps")).unwrap();
    std::fs::write(dir.join("quad.obj"), obj).unwrap();
    std::fs::write(dir.join("quad.mtl"), mtl).unwrap();
    let scene = dir.join("quad.toml");
    std::fs::write(&scene, format!("{SCENE}[[mesh]]\nobj = \"quad.obj\"\n")).unwrap();
    scene
}

/// A texture that is a FIFO is refused at once by the same gate as the scene, OBJ and MTL
/// files (never opened, so never blocking): one warning naming it, and the Kd colour.
#[test]
fn a_texture_fifo_is_refused_at_once() {
    let d = tempfile::tempdir().unwrap();
    let scene = textured_scene(d.path(), &["pipe.png"]);
    fifo(&d.path().join("maps"), "pipe.png");
    let out = d.path().join("out.png");
    let o = cli::run_within(
        cli::bin().args(["render", s(&scene), "-q", "-o", s(&out)]),
        Duration::from_secs(20),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains("pipe.png") && err.contains("a FIFO, not a regular file"),
        "{err}"
    );
}

/// A single-colour PNG of `side` x `side` texels (it compresses to a small file).
fn flat_png(path: &Path, side: u32) {
    image::GrayImage::from_pixel(side, side, image::Luma([128]))
        .save(path)
        .unwrap();
}

/// Decoded textures count in the memory estimate, from their headers, before any is
/// decoded: a small file of 4096^2 texels (48 MiB decoded) under `--max-memory 0.01` is
/// refused, naming the texture and the MTL line that names it.
#[test]
fn a_texture_beyond_the_memory_limit_is_refused_up_front() {
    let d = tempfile::tempdir().unwrap();
    let scene = textured_scene(d.path(), &["small.png", "big.png"]);
    flat_png(&d.path().join("maps/small.png"), 4);
    flat_png(&d.path().join("maps/big.png"), 4096);
    assert!(
        std::fs::metadata(d.path().join("maps/big.png"))
            .unwrap()
            .len()
            < 1 << 20
    );
    let out = d.path().join("out.png");
    let args = ["render", s(&scene), "-o", s(&out), "--max-memory", "0.01"];
    cli::refused_within(
        &args,
        10,
        &[
            "textures",
            "big.png",
            "4096 x 4096",
            "quad.mtl:4",
            "--max-memory",
        ],
    );
    // Within the limit it renders.
    cli::succeeds(&[
        "render",
        s(&scene),
        "-q",
        "-o",
        s(&out),
        "--max-memory",
        "1",
    ]);
}

/// Twelve small PNGs of 12000^2 texels (5 GiB decoded) under a 3 GiB address-space limit
/// (`ulimit -v`): refused up front against the address space left, not an abort when an
/// allocation fails.
#[test]
fn large_textures_under_an_address_space_limit_are_refused_not_an_abort() {
    let d = tempfile::tempdir().unwrap();
    let names: Vec<String> = (0..12).map(|k| format!("t{k}.png")).collect();
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    let scene = textured_scene(d.path(), &refs);
    let first = d.path().join("maps/t0.png");
    flat_png(&first, 12000);
    for n in &names[1..] {
        std::fs::copy(&first, d.path().join("maps").join(n)).unwrap();
    }
    let out = d.path().join("out.png");
    let cmd = format!(
        "ulimit -v 3000000; exec '{}' render '{}' -q -o '{}'",
        env!("CARGO_BIN_EXE_penumbra"),
        s(&scene),
        s(&out)
    );
    let o = cli::run_within(
        Command::new("bash").args(["-c", &cmd]),
        Duration::from_secs(60),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in ["textures", "12000 x 12000", "address space"] {
        assert!(err.contains(n), "stderr lacks `{n}`:\n{err}");
    }
}
