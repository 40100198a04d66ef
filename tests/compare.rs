//! `penumbra compare` and its report, on a tiny scene written into a temporary folder:
//! a 64x48 camera over a plane, a box occluder and one tube light.

use std::collections::BTreeSet;
use std::path::Path;
use std::sync::OnceLock;

use penumbra::lab::report::{self, CompareOptions, CompareResult, Reference, COLUMNS};
use penumbra::render::{self, Frame};
use penumbra::scene::{self, Sampling, Scene};
use penumbra::shadows::Method;

/// The test scene. Every mesh has its own albedo, so that the silhouette test can tell
/// meshes apart from the G-buffer alone.
fn scene_text(with_box: bool) -> String {
    let mut s = String::from(
        r#"
[camera]
eye = [0.0, -3.0, 2.5]
look_at = [0.0, 0.0, 0.2]
up = [0, 0, 1]
fov_deg = 45
width = 64
height = 48

[[light]]
a = [-0.6, 0.0, 2.0]
b = [0.6, 0.0, 2.0]
color = [1.0, 1.0, 1.0]
intensity = 4.0
emission = "tube"

[[mesh]]
generator = "plane"
params = { size = [4, 4] }
material = { albedo = [0.8, 0.8, 0.8] }
"#,
    );
    if with_box {
        s += r#"
[[mesh]]
generator = "box"
params = { min = [-0.3, -0.3, 0.2], max = [0.3, 0.3, 0.8] }
material = { albedo = [0.7, 0.3, 0.2] }
"#;
    }
    s
}

fn load(dir: &Path, with_box: bool) -> Scene {
    let p = dir.join("scene.toml");
    std::fs::write(&p, scene_text(with_box)).unwrap();
    scene::load(&p).unwrap()
}

const SAMPLES: [u32; 6] = [1, 4, 16, 64, 256, 1024];

fn opts(reference: Reference, samples: &[u32], strategies: &[Sampling]) -> CompareOptions {
    CompareOptions {
        samples: samples.to_vec(),
        strategies: strategies.to_vec(),
        repeat: 1,
        reference,
        command_line: "penumbra compare scene.toml (test)".into(),
        ..Default::default()
    }
}

/// The main comparison (analytic reference, every strategy), its report written once and
/// shared by the tests.
struct Shared {
    dir: tempfile::TempDir,
    result: CompareResult,
}

fn shared() -> &'static Shared {
    static S: OnceLock<Shared> = OnceLock::new();
    S.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let sc = load(dir.path(), true);
        let o = opts(
            Reference::Analytic,
            &SAMPLES,
            &[Sampling::Stratified, Sampling::Regular, Sampling::Random],
        );
        let result = report::compare(&sc, &o, &|_, _, _| {}).unwrap();
        report::write_report(&result, &dir.path().join("out")).unwrap();
        Shared { dir, result }
    })
}

fn out(s: &Shared) -> std::path::PathBuf {
    s.dir.path().join("out")
}

#[test]
fn csv_and_json_agree() {
    let s = shared();
    let csv = std::fs::read_to_string(out(s).join("compare.csv")).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out(s).join("compare.json")).unwrap())
            .unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        header[..20].join(","),
        "method,strategy,samples,sectors,bands,build_s,select_s,clip_s,rays_s,shade_s,shadow_s,rays,rmse,mean_abs,max_abs,psnr,penumbra_rmse,penumbra_mean_abs,penumbra_max_abs,speedup"
    );
    assert_eq!(header, COLUMNS);
    let rows = json["rows"].as_array().unwrap();
    let lines: Vec<&str> = lines.collect();
    assert_eq!(lines.len(), rows.len());
    assert_eq!(rows.len(), 1 + 3 * SAMPLES.len());
    for (line, row) in lines.iter().zip(rows) {
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!(fields.len(), header.len(), "{line}");
        for (k, f) in header.iter().zip(&fields) {
            let v = &row[*k];
            if f.is_empty() {
                assert!(v.is_null(), "{k}: empty in the CSV, {v} in the JSON");
            } else if let Some(t) = v.as_str() {
                assert_eq!(*f, t, "{k}");
            } else {
                // The CSV holds shortest round-trip decimals: they parse to the same f64.
                let a: f64 = f.parse().unwrap();
                let b = v.as_f64().unwrap();
                assert_eq!(a, b, "{k}: {f} against {v}");
            }
        }
    }
    // The analytic row has no rays, the sampled rows no buffer.
    assert_eq!(rows[0]["method"], "analytic");
    assert!(rows[0]["rays_s"].is_null() && rows[0]["build_s"].is_number());
    assert!(rows[1]["build_s"].is_null() && rows[1]["rays_s"].is_number());
}

#[test]
fn errors_are_finite_and_fall_with_samples() {
    let s = shared();
    let r = &s.result;
    assert!(
        r.reference.penumbra.iter().any(|&b| b),
        "no penumbra pixels"
    );
    for run in &r.runs {
        let e = run.error;
        assert!(e.rmse.is_finite() && e.mean_abs.is_finite() && e.max_abs.is_finite());
        let p = run.penumbra.expect("penumbra metrics");
        assert!(p.rmse.is_finite() && p.mean_abs.is_finite() && p.max_abs.is_finite());
        assert!(run.times.shadow_s.is_finite() && run.times.shadow_s > 0.0);
        if let Some(v) = run.psnr {
            assert!(v.is_finite());
        }
    }
    // The analytic image is the reference.
    assert_eq!(r.runs[0].error.rmse, 0.0);
    assert_eq!(r.runs[0].psnr, None);
    for st in [Sampling::Stratified, Sampling::Regular, Sampling::Random] {
        let at = |n: u32| {
            r.runs
                .iter()
                .find(|x| x.strategy == Some(st) && x.samples == Some(n))
                .unwrap()
                .error
                .rmse
        };
        assert!(at(1) > at(1024), "{st:?}: {} <= {}", at(1), at(1024));
    }
}

/// Silhouette pixels: a pixel whose samples missed or hit different meshes, or one with
/// such a neighbour (8-neighbourhood) or a neighbour that hit another mesh. There the
/// pixel averages surfaces, and the two shadow methods are compared on the same receivers
/// but a grazing shadow ray decides the shadow; elsewhere they must agree.
fn silhouettes(r: &CompareResult) -> Vec<bool> {
    let g = &r.gbuffer;
    let (w, h, spp) = (g.width as i64, g.height as i64, g.spp as usize);
    // Per pixel: the set of meshes hit (albedo as the mesh's identity), None for a miss.
    let ids: Vec<BTreeSet<Option<[u32; 3]>>> = g
        .samples
        .chunks(spp)
        .map(|c| {
            c.iter()
                .map(|s| s.map(|s| s.albedo.map(f32::to_bits)))
                .collect()
        })
        .collect();
    let mut sil = vec![false; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let mut all = BTreeSet::new();
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx >= 0 && ny >= 0 && nx < w && ny < h {
                        all.extend(ids[(ny * w + nx) as usize].iter().copied());
                    }
                }
            }
            sil[(y * w + x) as usize] = all.len() > 1 || all.contains(&None);
        }
    }
    sil
}

#[test]
fn sampled_reference_confirms_the_analytic_image() {
    let dir = tempfile::tempdir().unwrap();
    let sc = load(dir.path(), true);
    let o = opts(Reference::Sampled(65536), &[1], &[Sampling::Stratified]);
    let r = report::compare(&sc, &o, &|_, _, _| {}).unwrap();
    // The lit value of each pixel: the same receivers shaded with no occlusion.
    let prepared = render::prepare(&sc).unwrap();
    let (receivers, index) = r.gbuffer.receivers();
    let lit_shadows = render::shadow_pass(&sc, &prepared, &receivers, &Method::None).unwrap();
    let lit: Frame = render::shade(&sc, &r.gbuffer, &index, &lit_shadows);
    let sil = silhouettes(&r);
    let a = &r.runs[0];
    assert_eq!(a.method, "analytic");
    let mut checked = 0;
    for (i, ((p, q), l)) in a
        .frame
        .pixels
        .iter()
        .zip(&r.reference.frame.pixels)
        .zip(&lit.pixels)
        .enumerate()
    {
        if sil[i] {
            continue;
        }
        checked += 1;
        for c in 0..3 {
            let d = (p[c] as f64 - q[c] as f64).abs();
            // 1/255 of the lit value; the small floor covers pixels that face away from the
            // light (lit value 0, both images exactly the ambient term up to f32 rounding).
            let tol = (l[c] as f64 / 255.0).max(1e-6);
            assert!(
                d <= tol,
                "pixel ({}, {}) channel {c}: analytic {} sampled {} lit {}",
                i % 64,
                i / 64,
                p[c],
                q[c],
                l[c]
            );
        }
    }
    assert!(checked > 1000, "only {checked} non-silhouette pixels");
    // The analytic run's own error is measured and shown.
    assert!(a.error.rmse > 0.0 && a.error.rmse.is_finite());
    let outdir = dir.path().join("out");
    report::write_report(&r, &outdir).unwrap();
    let html = std::fs::read_to_string(outdir.join("report.html")).unwrap();
    assert!(
        html.contains("sampled:65536"),
        "the report names the reference"
    );
    assert!(outdir.join("reference.png").is_file());
    assert!(outdir.join("diff-analytic.png").is_file());
}

/// The `src` and `href` targets of a page.
fn links(html: &str) -> Vec<String> {
    let mut v = Vec::new();
    for attr in ["src=\"", "href=\""] {
        let mut rest = html;
        while let Some(i) = rest.find(attr) {
            rest = &rest[i + attr.len()..];
            let end = rest.find('"').unwrap();
            v.push(rest[..end].to_string());
            rest = &rest[end..];
        }
    }
    v
}

#[test]
fn report_files_exist_and_the_page_links_only_to_them() {
    let s = shared();
    let dir = out(s);
    for f in [
        "compare.csv",
        "compare.json",
        "error_vs_time.png",
        "error_vs_time.svg",
        "report.html",
        "analytic.png",
        "sampled-stratified-1.png",
        "diff-sampled-random-1024.png",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    let l = links(&html);
    assert!(l.len() > 10);
    for f in &l {
        assert!(
            !f.contains(':') && !f.contains('/') && !f.starts_with('.'),
            "{f}: not a relative link to a file beside the page"
        );
        assert!(dir.join(f).is_file(), "{f} linked but not written");
    }
    // Every image the report writes is shown.
    for run in &s.result.runs {
        assert!(l.contains(&report::image_name(run)));
    }
    assert!(html.contains("medians of 1 run"));
    assert!(!html.contains("NaN") && !html.contains(">inf"));
    let svg = std::fs::read_to_string(dir.join("error_vs_time.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("stratified"));
}

#[test]
fn report_renders_in_chromium() {
    let chromium = Path::new("/usr/bin/chromium");
    if !chromium.exists() {
        // CI installs Debian's chromium (.ci/run): there the check must run, never skip.
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but /usr/bin/chromium is missing: .ci/run installs Debian's chromium \
             so that the report is checked in a real browser"
        );
        println!(
            "SKIPPED: /usr/bin/chromium is missing (apt-get install chromium to run this check)"
        );
        return;
    }
    let s = shared();
    let dir = out(s);
    let profile = tempfile::tempdir().unwrap();
    let shot = s.dir.path().join("shot.png");
    let status = std::process::Command::new("timeout")
        .arg("90")
        .arg(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            "--hide-scrollbars",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg("--window-size=1280,2000")
        .arg(format!("file://{}", dir.join("report.html").display()))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success(), "chromium failed: {status}");
    let img = image::open(&shot).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (1280, 2000));
    // The page drew something beyond the background: text, the plot's curves and the
    // images give many distinct colours.
    let colours: BTreeSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    assert!(colours.len() > 200, "{} colours only", colours.len());
}

#[test]
fn light_without_occluder_skips_its_buffer_and_penumbra_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let sc = load(dir.path(), false);
    let o = opts(Reference::Analytic, &[1, 16], &[Sampling::Stratified]);
    let r = report::compare(&sc, &o, &|_, _, _| {}).unwrap();
    assert_eq!(r.light_occluders, vec![None]);
    assert_eq!(r.runs[0].stats.builds, vec![None]);
    assert!(r.reference.penumbra.iter().all(|&b| !b));
    assert!(r.runs.iter().all(|x| x.penumbra.is_none()));
    let outdir = dir.path().join("out");
    report::write_report(&r, &outdir).unwrap();
    let html = std::fs::read_to_string(outdir.join("report.html")).unwrap();
    assert!(html.contains("its buffer was skipped"));
    assert!(html.contains("penumbra metrics are omitted"));
    assert!(!html.contains("<th>penumbra_rmse</th>"));
    assert!(!html.contains("NaN"));
    let csv = std::fs::read_to_string(outdir.join("compare.csv")).unwrap();
    let k = COLUMNS.iter().position(|c| *c == "penumbra_rmse").unwrap();
    for line in csv.lines().skip(1) {
        assert_eq!(line.split(',').nth(k), Some(""), "{line}");
    }
}

/// The first run in the process pays a warm-up (allocator, caches) that made N = 1 look
/// slower than N = 2: one untimed warm-up round (the analytic pass and the first sampled
/// configuration, discarded) runs before the timed rounds, reported as its own stage.
#[test]
fn an_untimed_warm_up_precedes_the_timed_runs() {
    let dir = tempfile::tempdir().unwrap();
    let sc = load(dir.path(), true);
    let o = opts(Reference::Analytic, &[1, 2], &[Sampling::Stratified]);
    let seen = std::sync::Mutex::new(Vec::<(String, u64, u64)>::new());
    report::compare(&sc, &o, &|stage, done, total| {
        seen.lock().unwrap().push((stage.to_string(), done, total));
    })
    .unwrap();
    let seen = seen.into_inner().unwrap();
    let first = |name: &str| seen.iter().position(|(s, _, _)| s == name);
    let (warm, timed) = (first("warm-up"), first("timed runs"));
    assert!(
        warm.is_some() && timed.is_some() && warm < timed,
        "{seen:?}"
    );
    // The warm-up runs two passes; the timed stage still counts only the timed runs.
    assert!(seen.contains(&("warm-up".to_string(), 2, 2)), "{seen:?}");
    assert!(seen.contains(&("timed runs".to_string(), 3, 3)), "{seen:?}");
}
