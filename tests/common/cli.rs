//! Running the `penumbra` binary from a test: one way to spawn it (with a deadline, so that a
//! hang fails the test instead of blocking the suite) and one way to say "this input is
//! refused": exit code 2, no panic, and a message that names the cause (the file, its line,
//! the value expected).

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The binary under test, run from the repository root with backtraces off (a panic's
/// message is still printed, and the helpers below look for it).
pub fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_penumbra"));
    c.current_dir(super::repo()).env("RUST_BACKTRACE", "0");
    c
}

/// A fresh, empty temporary folder for one test, unique to this test process.
pub fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("penumbra-t-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A path as the `&str` a command line takes.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Runs `c` with no standard input and piped output; kills it and fails the test after
/// `deadline`.
pub fn run_within(c: &mut Command, deadline: Duration) -> Output {
    let mut child = c
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Drain both pipes while waiting, so that a chatty child never blocks on a full pipe.
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let t_out = std::thread::spawn(move || {
        let mut v = Vec::new();
        std::io::Read::read_to_end(&mut out, &mut v).ok();
        v
    });
    let t_err = std::thread::spawn(move || {
        let mut v = Vec::new();
        std::io::Read::read_to_end(&mut err, &mut v).ok();
        v
    });
    let t = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if t.elapsed() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{c:?}: still running after {deadline:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    Output {
        status,
        stdout: t_out.join().unwrap(),
        stderr: t_err.join().unwrap(),
    }
}

/// Runs penumbra with `args` (two minutes at most).
pub fn run(args: &[&str]) -> Output {
    run_within(bin().args(args), Duration::from_secs(120))
}

/// Runs penumbra with `args`, expecting success; returns its stdout and stderr.
pub fn succeeds(args: &[&str]) -> (String, String) {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{args:?}: {:?}\n{err}", o.status);
    assert!(!err.contains("panicked"), "{args:?}:\n{err}");
    (String::from_utf8_lossy(&o.stdout).into_owned(), err)
}

/// The refusal of a user's input: exit code 2 within `secs` seconds, no panic, and every
/// `needle` (the file, the line, the expected value) on stderr. Returns stderr.
pub fn refused_within(args: &[&str], secs: u64, needles: &[&str]) -> String {
    let o = run_within(bin().args(args), Duration::from_secs(secs));
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{args:?}: {:?}\n{err}", o.status);
    assert!(!err.contains("panicked"), "{args:?} panicked:\n{err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: stderr lacks `{n}`:\n{err}");
    }
    err
}

/// [`refused_within`] two minutes.
pub fn refused(args: &[&str], needles: &[&str]) -> String {
    refused_within(args, 120, needles)
}
