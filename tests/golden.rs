//! Golden outputs: every command's output as recorded, so that a restructuring of the code
//! cannot change a user's results unseen. Each record guards one of the renderer's promises:
//!
//! - Images (`render ...`): the shipped scenes rendered by `penumbra render` at a reduced
//!   size with each shadow method (and, on the 114-triangle sample B, with every
//!   candidate-selection structure), as PNG and, for analytic and sampled shadows, as EXR
//!   (linear f32: a one-ulp change of any pixel shows). Compared by SHA-256 of the file's
//!   bytes. They guard "the same scene and flags give the same bytes", on every host, and
//!   "every selection structure gives the same shadows" (sample B's EXRs share one hash).
//! - `penumbra probe` (`probe ...`): its whole CSV (17 significant digits), analytic and
//!   sampled: the shadow values and visible intervals at given points, bit for bit.
//! - `compare` images: the report's pictures, exact whatever the timings.
//! - `compare`, `stats`, `stability`, `scaling` headers: their CSV headers and table column
//!   headers verbatim (their numbers hold timings, which differ from run to run): the
//!   formats scripts read.
//!
//! Exact on every x86 host: Embree picks its ISA (SSE4.2, AVX, AVX2, AVX-512) at run time,
//! and its hit distances and barycentrics differ in their low bits between ISAs (rcp
//! approximations, FMA). The renderer takes only the hit triangle from Embree and computes
//! the hit point, barycentrics and everything after them in f64 from the triangle and the
//! ray, and the sampled side takes only occlusion booleans, so the bytes do not depend on
//! the ISA. This test proves it on the host it runs on: the images and probe CSVs are
//! measured with Embree's own choice and again with each ISA the host supports forced
//! through `PENUMBRA_EMBREE_CONFIG=isa=...`, and every run must equal the one record.
//!
//! The hashes live in tests/golden/hashes.txt. After a change that is meant to change an
//! output, rerun with `PENUMBRA_BLESS=1` to rewrite the file, and say why in the commit.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use common::cli::out_dir;

use sha2::{Digest, Sha256};

fn bin() -> Command {
    let mut c = common::cli::bin();
    c.env_remove(penumbra::embree::CONFIG_ENV);
    c
}

/// `bin()` with Embree's configuration string set to `config` (Embree's own ISA choice when
/// None).
fn bin_with(config: Option<&str>) -> Command {
    let mut c = bin();
    if let Some(config) = config {
        c.env(penumbra::embree::CONFIG_ENV, config);
    }
    c
}

/// The Embree ISAs this host can run, as configuration strings: SSE4.2 on every x86-64
/// machine this project supports, then AVX, AVX2 and AVX-512 (Embree's SKX target) where
/// the CPU has them.
fn forced_isas() -> Vec<&'static str> {
    let mut v = vec!["isa=sse4.2"];
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx") {
            v.push("isa=avx");
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            v.push("isa=avx2");
        }
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512dq")
            && std::arch::is_x86_feature_detected!("avx512cd")
            && std::arch::is_x86_feature_detected!("avx512bw")
            && std::arch::is_x86_feature_detected!("avx512vl")
        {
            v.push("isa=avx512");
        }
    }
    v
}

fn hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn run_ok(c: &mut Command) -> std::process::Output {
    let o = c.output().unwrap();
    assert!(
        o.status.success(),
        "{:?}: {}",
        c,
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// The first line of a CSV file or text.
fn first_line(s: &str) -> String {
    s.lines().next().unwrap_or("").to_string()
}

/// The images and probe CSVs, rendered with Embree configured by `config`: name -> hash.
fn measure_traced(config: Option<&str>) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    let tag = config.unwrap_or("default").replace(['=', '.'], "-");
    let d = out_dir(&format!("render-{tag}"));
    let size = [
        "--width",
        "96",
        "--height",
        "72",
        "--quiet",
        "--threads",
        "2",
    ];
    let scenes = [
        "teapot-grid",
        "airplane-blocks",
        "sample-a",
        "sample-b",
        "glossy-tubes",
    ];
    let mut renders: Vec<(String, String, Vec<&str>, &str)> = Vec::new();
    for s in scenes {
        renders.push((
            format!("{s}.analytic"),
            s.into(),
            vec!["--shadows", "analytic"],
            "png",
        ));
        renders.push((
            format!("{s}.analytic"),
            s.into(),
            vec!["--shadows", "analytic"],
            "exr",
        ));
        renders.push((
            format!("{s}.sampled16"),
            s.into(),
            vec!["--shadows", "sampled", "--samples", "16"],
            "png",
        ));
        renders.push((
            format!("{s}.sampled4-random"),
            s.into(),
            vec![
                "--shadows",
                "sampled",
                "--samples",
                "4",
                "--sampling",
                "random",
            ],
            "exr",
        ));
        renders.push((
            format!("{s}.none"),
            s.into(),
            vec!["--shadows", "none"],
            "png",
        ));
        renders.push((
            format!("{s}.analytic-nocull-spp4"),
            s.into(),
            vec!["--shadows", "analytic", "--no-cull", "--spp", "4"],
            "exr",
        ));
    }
    for method in ["lightbuffer", "grid", "combined", "brute"] {
        renders.push((
            format!("sample-b.{method}"),
            "sample-b".into(),
            vec!["--shadows", "analytic", "--method", method],
            "exr",
        ));
    }
    renders.push((
        "sample-b.rob-90x10".into(),
        "sample-b".into(),
        vec!["--shadows", "analytic", "--sectors", "90", "--bands", "10"],
        "exr",
    ));
    for (name, scene, args, ext) in renders {
        let out = d.join(format!("{name}.{ext}"));
        run_ok(
            bin_with(config)
                .arg("render")
                .arg(format!("scenes/{scene}.toml"))
                .args(size)
                .args(&args)
                .arg("-o")
                .arg(&out),
        );
        m.insert(
            format!("render {name}.{ext}"),
            hex(&std::fs::read(&out).unwrap()),
        );
    }

    // Probe: points on a grid over sample A's floor and in the air, normals up and tilted.
    let pts = d.join("points.csv");
    let mut csv = String::from("x,y,z,nx,ny,nz\n");
    for i in 0..6 {
        for j in 0..5 {
            let (x, y) = (-2.0 + 0.8 * i as f64, -1.5 + 0.75 * j as f64);
            csv += &format!("{x},{y},0,0,0,1\n");
            csv += &format!("{x},{y},0.4,0.3,0,0.95\n");
        }
    }
    std::fs::write(&pts, csv).unwrap();
    for (name, args) in [
        ("analytic", vec!["--shadows", "analytic"]),
        (
            "analytic-cull-offset0",
            vec!["--shadows", "analytic", "--cull", "--offset", "0"],
        ),
        ("sampled", vec!["--shadows", "sampled", "--samples", "8"]),
        ("grid", vec!["--shadows", "analytic", "--method", "grid"]),
    ] {
        for scene in ["sample-a", "glossy-tubes"] {
            let o = run_ok(
                bin_with(config)
                    .arg("probe")
                    .arg(format!("scenes/{scene}.toml"))
                    .arg("--points")
                    .arg(&pts)
                    .args(["--threads", "2"])
                    .args(&args),
            );
            m.insert(format!("probe {scene} {name}"), hex(&o.stdout));
        }
    }
    let _ = std::fs::remove_dir_all(&d);
    m
}

/// What this test measures: name -> value (a hash, or a header line verbatim), with
/// Embree's own choice of ISA.
fn measure() -> BTreeMap<String, String> {
    let mut m = measure_traced(None);
    let d = out_dir("commands");

    // Compare: the CSV header, and the images it writes (exact, whatever the timings).
    let cd = d.join("compare");
    run_ok(bin().args([
        "compare",
        "scenes/sample-b.toml",
        "--width",
        "64",
        "--height",
        "48",
        "--samples",
        "1,4",
        "--sampling",
        "stratified,random",
        "--repeat",
        "1",
        "--quiet",
        "--threads",
        "2",
        "--out",
        cd.to_str().unwrap(),
    ]));
    m.insert(
        "compare compare.csv header".into(),
        first_line(&std::fs::read_to_string(cd.join("compare.csv")).unwrap()),
    );
    let mut files: Vec<String> = std::fs::read_dir(&cd)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    m.insert("compare files".into(), files.join(" "));
    for f in &files {
        if f.ends_with(".png") && !f.starts_with("error_vs_time") {
            m.insert(
                format!("compare {f}"),
                hex(&std::fs::read(cd.join(f)).unwrap()),
            );
        }
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cd.join("compare.json")).unwrap()).unwrap();
    m.insert("compare compare.json keys".into(), json_keys(&json));

    // Stats: the CSV header and the table's column line.
    let stats = |extra: &[&str]| {
        let o = run_ok(
            bin()
                .args([
                    "stats",
                    "scenes/sample-b.toml",
                    "--width",
                    "48",
                    "--height",
                    "36",
                    "--repeat",
                    "1",
                    "--threads",
                    "2",
                    "--resolutions",
                    "rob:90x10;lightbuffer:90;grid:10;combined:90+10;brute",
                ])
                .args(extra),
        );
        String::from_utf8(o.stdout).unwrap()
    };
    m.insert("stats csv header".into(), first_line(&stats(&["--csv"])));
    let table = stats(&[]);
    m.insert(
        "stats table columns".into(),
        table
            .lines()
            .find(|l| l.starts_with("method"))
            .unwrap_or("")
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" "),
    );
    m.insert(
        "stats table methods".into(),
        table
            .lines()
            .filter_map(|l| l.split_whitespace().next())
            .filter(|w| ["rob", "lightbuffer", "grid", "combined", "brute"].contains(w))
            .collect::<Vec<_>>()
            .join(" "),
    );

    // Stability: the CSV header and the case names.
    let sd = d.join("stability");
    let o = run_ok(bin().args(["stability", "--cases", "1,2", "--out", sd.to_str().unwrap()]));
    let st = std::fs::read_to_string(sd.join("stability.csv")).unwrap();
    m.insert("stability csv header".into(), first_line(&st));
    m.insert(
        "stability table columns".into(),
        first_line(&String::from_utf8(o.stdout).unwrap())
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" "),
    );

    // Scaling: the table's column line.
    let o = run_ok(bin().args([
        "scaling",
        "--triangles",
        "1200",
        "--width",
        "32",
        "--height",
        "24",
        "--threads",
        "2",
    ]));
    m.insert(
        "scaling table columns".into(),
        String::from_utf8(o.stdout)
            .unwrap()
            .lines()
            .find(|l| l.starts_with("| triangles"))
            .unwrap_or("")
            .to_string(),
    );
    let _ = std::fs::remove_dir_all(&d);
    m
}

/// The keys of a JSON document, paths joined by `.`, arrays by their first element, sorted.
fn json_keys(v: &serde_json::Value) -> String {
    fn walk(v: &serde_json::Value, at: &str, out: &mut Vec<String>) {
        match v {
            serde_json::Value::Object(o) => {
                for (k, x) in o {
                    let p = if at.is_empty() {
                        k.clone()
                    } else {
                        format!("{at}.{k}")
                    };
                    out.push(p.clone());
                    walk(x, &p, out);
                }
            }
            serde_json::Value::Array(a) => {
                if let Some(x) = a.first() {
                    walk(x, &format!("{at}[]"), out);
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk(v, "", &mut out);
    out.sort();
    out.dedup();
    out.join(" ")
}

fn golden_path() -> PathBuf {
    common::repo().join("tests/golden/hashes.txt")
}

fn read_golden(p: &Path) -> BTreeMap<String, String> {
    std::fs::read_to_string(p)
        .unwrap_or_default()
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .filter_map(|l| l.split_once('\t'))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

/// Every command's output equals the golden record taken before the restructuring: images
/// byte for byte, probe CSVs byte for byte, the other commands' columns verbatim.
#[test]
fn outputs_match_the_golden_record() {
    let now = measure();
    let p = golden_path();
    if std::env::var_os("PENUMBRA_BLESS").is_some() {
        let mut s = String::from(
            "# Golden outputs of tests/golden.rs: name<TAB>SHA-256 or header. Rewritten only by\n\
             # PENUMBRA_BLESS=1 cargo test --release --test golden, for a change meant to alter them.\n",
        );
        for (k, v) in &now {
            s += &format!("{k}\t{v}\n");
        }
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(&p, s).unwrap();
        return;
    }
    let want = read_golden(&p);
    assert!(!want.is_empty(), "{}: no golden record", p.display());
    let mut diffs = differences(&want, &now, "");
    // The same images and probe CSVs under every ISA this host supports.
    for isa in forced_isas() {
        diffs.extend(differences(&want, &measure_traced(Some(isa)), isa));
    }
    assert!(diffs.is_empty(), "outputs changed:\n{}", diffs.join("\n"));
}

/// Where `now` differs from the record `want`; with a `config`, `now` holds only the traced
/// outputs, compared with their records.
fn differences(
    want: &BTreeMap<String, String>,
    now: &BTreeMap<String, String>,
    config: &str,
) -> Vec<String> {
    let mut diffs = Vec::new();
    let at = if config.is_empty() {
        String::new()
    } else {
        format!(" (Embree {config})")
    };
    for (k, v) in want {
        match now.get(k) {
            Some(x) if x == v => {}
            Some(x) => diffs.push(format!("{k}{at}:\n  golden {v}\n  now    {x}")),
            None if config.is_empty() => diffs.push(format!("{k}: no longer produced")),
            None => {}
        }
    }
    for k in now.keys().filter(|k| !want.contains_key(*k)) {
        diffs.push(format!("{k}{at}: new output, not in the golden record"));
    }
    diffs
}
