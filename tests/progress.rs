//! Progress over the whole render: the primary rays, the shadow pass (in receiver-light
//! pairs, analytic builds included) and the shading each report, in order, and batching
//! the sampled pass for its progress changes no result.

mod common;

use common::*;
use penumbra::render::{self, Stage};
use penumbra::scene::Sampling;
use penumbra::shadows::{sampled, Method};
use std::sync::Mutex;

#[test]
fn every_stage_reports_and_batching_changes_nothing() {
    let s = Setup::new(shipped("teapot-grid.toml", 120, 90), 1);
    for m in [
        analytic(),
        Method::Sampled {
            samples: 4,
            sampling: Sampling::Stratified,
        },
    ] {
        // The pass as every command runs it (sampled: in batches of receivers) against
        // one unbatched call over all of them.
        let batched = s.run(&m);
        if let Method::Sampled { samples, sampling } = m {
            let plain = sampled::irradiance(
                s.prepared.shadow_scene(),
                s.scene.origin,
                &s.scene.lights,
                &s.receivers,
                samples,
                sampling,
            );
            assert_eq!(plain.irradiance, batched.irradiance, "{m:?}");
            assert_eq!(plain.specular, batched.specular, "{m:?}");
            assert_eq!(plain.visible_fraction, batched.visible_fraction, "{m:?}");
        }

        let log = Mutex::new(Vec::new());
        render::render_staged(&s.scene, &m, 1, &|stage, done, total| {
            log.lock().unwrap().push((stage, done, total));
        })
        .unwrap();
        let log = log.into_inner().unwrap();
        let mut order: Vec<Stage> = log.iter().map(|e| e.0).collect();
        order.dedup();
        // Analytic lights are streamed (built and queried in turn), so their builds are part
        // of the shadow stage, which then counts receiver-light pairs.
        let want = vec![Stage::Primary, Stage::Shadows, Stage::Shading];
        assert_eq!(order, want, "{m:?}");
        let shadows: Vec<_> = log.iter().filter(|e| e.0 == Stage::Shadows).collect();
        // More than one step (the receivers outnumber one batch), ending at the total.
        assert!(shadows.len() > 2, "{shadows:?}");
        let last = shadows.last().unwrap();
        assert_eq!(last.1, last.2);
        assert_eq!(last.2 as usize, s.receivers.len() * s.scene.lights.len());
    }
}

/// Runs penumbra with `args`, its stderr a pipe closed at once (the progress bar, the
/// warnings and the summary all meet EPIPE), within two minutes; returns the exit status.
fn with_stderr_closed(args: &[&str]) -> std::process::ExitStatus {
    use std::process::Stdio;
    use std::time::{Duration, Instant};
    let mut child = cli::bin()
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stderr.take());
    let t = Instant::now();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            return st;
        }
        if t.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("{args:?}: still running after two minutes");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// A render whose stderr (progress bar, warnings, summary) closes still writes its image and
/// exits 0, like `penumbra render ... 2>&1 | head -1`; so does compare, whose table goes to
/// stderr, with its report.
#[test]
fn a_closed_stderr_still_writes_the_image_and_the_report() {
    let d = cli::out_dir("stderr-closed");
    let img = d.join("out.png");
    // A scene that warns (degenerate triangles skipped) as well as reporting progress.
    let scene = d.join("warns.toml");
    std::fs::write(
        &scene,
        "[camera]\neye = [0, -5, 2]\nlook_at = [0, 0, 0]\nwidth = 32\nheight = 24\n\
         [[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\n\
         [[mesh]]\ntriangles = [[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 0], [0, 0, 0], [0, 0, 0]]]\n",
    )
    .unwrap();
    for args in [
        vec![
            "render",
            "scenes/teapot-grid.toml",
            "--width",
            "64",
            "--height",
            "48",
        ],
        vec!["render", cli::s(&scene)],
    ] {
        let _ = std::fs::remove_file(&img);
        let mut args = args;
        args.extend(["-o", cli::s(&img)]);
        let st = with_stderr_closed(&args);
        assert_eq!(st.code(), Some(0), "{args:?}: {st:?}");
        assert!(img.exists(), "{args:?}: no image");
    }
    let report = d.join("compare");
    let st = with_stderr_closed(&[
        "compare",
        "scenes/teapot-grid.toml",
        "--width",
        "32",
        "--height",
        "24",
        "--samples",
        "1,4",
        "--sampling",
        "stratified",
        "--repeat",
        "1",
        "--out",
        cli::s(&report),
    ]);
    assert_eq!(st.code(), Some(0), "compare: {st:?}");
    assert!(report.join("report.html").exists(), "compare: no report");
}

/// A terminal that keeps what is written to it, for a progress bar to draw on.
#[derive(Debug, Default, Clone)]
struct Screen(std::sync::Arc<Mutex<String>>);

impl indicatif::TermLike for Screen {
    fn width(&self) -> u16 {
        120
    }
    fn move_cursor_up(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_down(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_right(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_left(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn write_line(&self, s: &str) -> std::io::Result<()> {
        self.write_str(&format!("{s}\n"))
    }
    fn write_str(&self, s: &str) -> std::io::Result<()> {
        self.0.lock().unwrap().push_str(s);
        Ok(())
    }
    fn clear_line(&self) -> std::io::Result<()> {
        Ok(())
    }
    fn flush(&self) -> std::io::Result<()> {
        Ok(())
    }
}

/// compare's bar over its many timed runs shows the time elapsed and an estimate of the
/// time left, not only "timed runs k/102".
#[test]
fn the_compare_bar_shows_elapsed_time_and_an_estimate() {
    let screen = Screen::default();
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(102),
        indicatif::ProgressDrawTarget::term_like(Box::new(screen.clone())),
    );
    bar.set_style(
        indicatif::ProgressStyle::with_template(penumbra::lab::report::PROGRESS_TEMPLATE).unwrap(),
    );
    bar.set_message("timed runs");
    std::thread::sleep(std::time::Duration::from_millis(50));
    bar.set_position(51);
    bar.tick();
    let shown = screen.0.lock().unwrap().clone();
    // The last drawing of the bar (drawn over the previous ones, without a newline).
    let last = shown.rsplit("timed runs").next().unwrap_or("");
    assert!(last.contains("51/102"), "{shown:?}");
    assert!(
        last.contains("00:00:00 elapsed"),
        "no elapsed time: {last:?}"
    );
    assert!(last.contains("ETA "), "no estimate: {last:?}");
}
