//! The commands: each a thin layer over library calls, its arguments from `args`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use penumbra::lab::report::{self, CompareOptions};
use penumbra::limits;
use penumbra::probe::{self, ProbeOptions};
use penumbra::render::{self, Timings};
use penumbra::scene::overrides::Overrides;
use penumbra::scene::{self, ShadowMode};
use penumbra::shadows::{Method, Selection, SelectionOptions};
use penumbra::stdio;

use crate::args::*;

pub(crate) fn run_stability(a: StabilityArgs) -> anyhow::Result<()> {
    use penumbra::lab::stability;
    let rows: Vec<_> = if a.cases.is_empty() {
        stability::run_all()
    } else {
        a.cases
            .iter()
            .map(|&n| {
                stability::run(n).with_context(|| {
                    format!(
                        "--cases {n}: expected a case number from 1 to {}",
                        stability::CASES.len()
                    )
                })
            })
            .collect::<anyhow::Result<_>>()?
    };
    stdio::print(&stability::table(&rows))?;
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create the folder", dir.display()))?;
        let path = dir.join("stability.csv");
        penumbra::files::write_atomic(&path, stability::csv(&rows).as_bytes())
            .with_context(|| format!("{}: cannot write the CSV", path.display()))?;
        stdio::eprintln(&format!("wrote {}", path.display()));
    }
    let failed = rows.iter().filter(|r| !r.passed()).count();
    anyhow::ensure!(failed == 0, "{failed} case(s) failed");
    Ok(())
}

/// Starts the thread pool with `--threads` workers, when given.
pub(crate) fn threads(n: Option<usize>) -> anyhow::Result<()> {
    if let Some(n) = n {
        anyhow::ensure!(
            (1..=limits::MAX_THREADS).contains(&n),
            "--threads {n}: expected a count from 1 to {}",
            limits::MAX_THREADS
        );
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("cannot start the thread pool")?;
    }
    Ok(())
}

/// Loads the scene and applies the command line's overrides to it.
pub(crate) fn load(path: &std::path::Path, o: Overrides) -> anyhow::Result<scene::Scene> {
    let mut sc = scene::load(path)?;
    o.apply(&mut sc)?;
    Ok(sc)
}

/// The overrides of the shadow options and the image.
pub(crate) fn overrides(s: &ShadowArgs, image: Option<&ImageArgs>) -> Overrides {
    Overrides {
        shadows: s.shadows,
        samples: s.samples,
        sampling: s.sampling,
        ..clipper_overrides(&s.clipper, image)
    }
}

/// The overrides of the buffer's resolution and the image.
pub(crate) fn clipper_overrides(c: &ClipperArgs, image: Option<&ImageArgs>) -> Overrides {
    Overrides {
        sectors: c.sectors,
        bands: c.bands,
        spp: image.and_then(|i| i.spp),
        width: image.and_then(|i| i.size.width),
        height: image.and_then(|i| i.size.height),
        ..Default::default()
    }
}

/// A progress bar, hidden with --quiet.
pub(crate) fn bar(quiet: bool, template: &str) -> indicatif::ProgressBar {
    let b = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(0)
    };
    b.set_style(
        indicatif::ProgressStyle::with_template(template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    b
}

/// Largest |--exposure|, in stops: 2^64 keeps any sensible radiance finite in f32.
pub(crate) const MAX_EXPOSURE: f64 = 64.0;

pub(crate) fn run_render(a: RenderArgs) -> anyhow::Result<()> {
    threads(a.run.threads)?;
    // The output's format and folder are checked before any work, not after the render.
    render::output::check_path(&a.output)?;
    let aovs: Vec<&str> = if a.aov.iter().any(|n| n == "all") {
        render::passes::PASS_NAMES.to_vec()
    } else {
        a.aov.iter().map(String::as_str).collect()
    };
    let exr = a.output.extension().and_then(|e| e.to_str());
    anyhow::ensure!(
        aovs.is_empty() || exr.is_some_and(|e| e.eq_ignore_ascii_case("exr")),
        "--aov with {}: expected an output ending in .exr (the passes are EXR layers)",
        a.output.display()
    );
    anyhow::ensure!(
        aovs.is_empty() || a.crop.is_none(),
        "--aov with --crop: expected one of them (the passes are written for a whole frame)"
    );
    let t = Instant::now();
    let sc = load(&a.scene, overrides(&a.shadow, Some(&a.image)))?;
    let load_s = t.elapsed().as_secs_f64();
    if let Some(g) = a.max_memory {
        anyhow::ensure!(
            g.is_finite() && g > 0.0,
            "--max-memory {g}: expected a positive number of GiB"
        );
    }
    anyhow::ensure!(
        a.exposure.is_finite() && a.exposure.abs() <= MAX_EXPOSURE,
        "--exposure {}: expected a finite number of stops from -{MAX_EXPOSURE} to {MAX_EXPOSURE}",
        a.exposure
    );
    let (w, h) = (sc.camera.width, sc.camera.height);
    let crop = a
        .crop
        .map(|c| c.check(w, h))
        .transpose()
        .map_err(|e| anyhow::anyhow!("--crop {e}"))?;
    let c = &a.shadow.clipper;
    let opts = SelectionOptions::for_camera(&sc, c.culling.cull(limits::DEFAULT_CULL), c.grid);
    let method = Method::of_settings(&sc.render, c.method, opts);
    let bar = bar(a.run.quiet, "{msg:>22} [{bar:40}] {pos}/{len} {elapsed}");
    let limits = render::Limits {
        memory: a
            .max_memory
            .map(|g| ((g * (1u64 << 30) as f64) as u64, "--max-memory".to_string())),
        ..Default::default()
    };
    let opts = render::RenderOptions {
        limits,
        crop,
        passes: !aovs.is_empty(),
        cancel: None,
    };
    // One bar over the whole render: each stage sets its message and length.
    let stage_now = std::sync::Mutex::new(None);
    let render::Rendered {
        frame,
        passes,
        mut report,
    } = render::render_with(&sc, &method, sc.render.spp, &opts, &|stage, done, total| {
        if let Ok(mut cur) = stage_now.lock() {
            if *cur != Some(stage) {
                *cur = Some(stage);
                bar.set_message(stage.describe());
                bar.set_length(total);
                bar.set_position(0);
            }
            bar.set_position(done.max(bar.position()));
        }
    })?;
    bar.finish_and_clear();
    let t = Instant::now();
    let placement = crop.map(|crop| render::Placement {
        crop,
        width: w,
        height: h,
    });
    match &passes {
        Some(p) => render::passes::write_exr(&a.output, &frame, p, &aovs, a.exposure)?,
        None => frame.write_placed(&a.output, a.exposure, placement)?,
    }
    report.timings = Timings {
        load_s,
        write_s: t.elapsed().as_secs_f64(),
        ..report.timings
    };
    stdio::eprint(&report.summary());
    stdio::eprintln(&format!("  wrote {}", a.output.display()));
    Ok(())
}

pub(crate) fn run_merge(a: MergeArgs) -> anyhow::Result<()> {
    render::merge::merge_files(&a.parts, &a.output)?;
    stdio::eprintln(&format!(
        "merged {} parts into {}",
        a.parts.len(),
        a.output.display()
    ));
    Ok(())
}

pub(crate) fn run_tiles(a: TilesArgs) -> anyhow::Result<()> {
    let o = Overrides {
        width: a.size.width,
        height: a.size.height,
        ..Default::default()
    };
    let sc = load(&a.scene, o)?;
    let (w, h) = (sc.camera.width, sc.camera.height);
    let tiles = render::Crop::grid(w, h, a.tiles.cols, a.tiles.rows)
        .map_err(|e| anyhow::anyhow!("--tiles {}: {e}", a.tiles))?;
    let text: String = tiles.iter().map(|t| format!("{t}\n")).collect();
    stdio::print(&text)?;
    Ok(())
}

pub(crate) fn run_farm_template(a: FarmTemplateArgs) -> anyhow::Result<()> {
    use penumbra::farm;
    let absolute = |p: &std::path::Path| {
        std::path::absolute(p).with_context(|| format!("{}: cannot make it absolute", p.display()))
    };
    let mut frames = Vec::with_capacity(a.scenes.len());
    for path in &a.scenes {
        let o = Overrides {
            width: a.size.width,
            height: a.size.height,
            ..Default::default()
        };
        let sc = load(path, o)?;
        frames.push(farm::FrameScene {
            scene: absolute(path)?,
            width: sc.camera.width,
            height: sc.camera.height,
        });
    }
    let penumbra = match &a.penumbra {
        Some(p) => p.clone(),
        None => {
            std::env::current_exe().context("cannot find this binary's path: give --penumbra")?
        }
    };
    // OpenJD joins a PATH parameter's default to the template's folder.
    let template_dir = absolute(&a.output)?
        .parent()
        .map_or_else(|| PathBuf::from("/"), PathBuf::from);
    let opts = farm::JobOptions {
        frames,
        grid: a.tiles,
        penumbra,
        parts_dir: farm::relative_to(&absolute(&a.parts_dir)?, &template_dir),
        out_dir: farm::relative_to(&absolute(&a.out_dir)?, &template_dir),
        format: a.format.clone(),
        render_args: a.render_args.clone(),
        size: (a.size.width, a.size.height),
    };
    let text = farm::openjd_template(&opts)?;
    penumbra::files::write_atomic(&a.output, text.as_bytes())
        .with_context(|| format!("{}: cannot write the job template", a.output.display()))?;
    stdio::eprintln(&format!(
        "wrote {} ({} frames x {} tiles, then {} merges)",
        a.output.display(),
        opts.frames.len(),
        a.tiles.cols * a.tiles.rows,
        opts.frames.len()
    ));
    Ok(())
}

pub(crate) fn run_probe(a: ProbeArgs) -> anyhow::Result<()> {
    threads(a.run.threads)?;
    let sc = load(&a.scene, overrides(&a.shadow, None))?;
    let text = penumbra::files::read_text(&a.points, penumbra::files::MAX_POINTS_BYTES).map_err(
        |source| probe::ProbeError::Io {
            path: a.points.clone(),
            source,
        },
    )?;
    let points = probe::parse_points(&text, &a.points)?;
    if let Some(d) = a.offset {
        anyhow::ensure!(d.is_finite(), "--offset {d}: expected a finite distance");
    }
    let c = &a.shadow.clipper;
    // Probe points are not seen from the camera: no culling unless asked for.
    let opts = SelectionOptions::for_points(&sc, c.culling.cull(false), c.grid);
    let mut settings = sc.render.clone();
    settings.shadows = a.shadow.shadows.unwrap_or(ShadowMode::Analytic);
    let opts = ProbeOptions {
        method: Method::of_settings(&settings, c.method, opts),
        offset: a.offset,
    };
    stdio::print(&probe::csv(&probe::probe(&sc, &points, &opts)?))?;
    Ok(())
}

pub(crate) fn run_compare(a: CompareArgs) -> anyhow::Result<()> {
    threads(a.run.threads)?;
    let sc = load(&a.scene, clipper_overrides(&a.clipper, Some(&a.image)))?;
    anyhow::ensure!(a.repeat >= 1, "--repeat {}: expected at least 1", a.repeat);
    for &n in &a.samples {
        limits::count(n, limits::MAX_SAMPLES)
            .map_err(|expected| anyhow::anyhow!("--samples {n}: expected {expected}"))?;
    }
    let opts = CompareOptions {
        samples: a.samples,
        strategies: a.sampling,
        repeat: a.repeat,
        reference: a.reference,
        selection: a.clipper.method,
        cull: a.clipper.culling.cull(limits::DEFAULT_CULL),
        grid: a.clipper.grid,
        command_line: std::env::args().collect::<Vec<_>>().join(" "),
    };
    // One bar per stage, replaced when the stage changes.
    let quiet = a.run.quiet;
    let bar_now = std::sync::Mutex::new((String::new(), indicatif::ProgressBar::hidden()));
    let progress = |stage: &str, done: u64, total: u64| {
        let Ok(mut b) = bar_now.lock() else { return };
        if b.0 != stage {
            b.1.finish_and_clear();
            let nb = bar(quiet, report::PROGRESS_TEMPLATE);
            nb.set_length(total);
            nb.set_message(stage.to_string());
            *b = (stage.to_string(), nb);
        }
        b.1.set_position(done);
    };
    let result = report::compare(&sc, &opts, &progress)
        .with_context(|| format!("{}: comparison failed", a.scene.display()))?;
    if let Ok(b) = bar_now.lock() {
        b.1.finish_and_clear();
    }
    report::write_report(&result, &a.out)
        .with_context(|| format!("cannot write the report into {}", a.out.display()))?;
    stdio::eprint(&report::summary(&result));
    stdio::eprintln(&format!("  wrote {}", a.out.join("report.html").display()));
    Ok(())
}

pub(crate) fn run_scaling(a: ScalingArgs) -> anyhow::Result<()> {
    threads(a.run.threads)?;
    for &t in &a.triangles {
        penumbra::lab::report::scaling::check_triangles(t)?;
    }
    let o = Overrides {
        width: Some(a.width),
        height: Some(a.height),
        sectors: Some(a.sectors),
        bands: Some(a.bands),
        ..Default::default()
    };
    // Validate the sizes against the scene limits on a throwaway scene.
    let mut probe_scene = penumbra::lab::report::scaling::blocks_scene(12, 1, 1)?;
    o.apply(&mut probe_scene)?;
    let opts = penumbra::lab::report::scaling::ScalingOptions {
        triangles: a.triangles,
        width: a.width,
        height: a.height,
        sectors: a.sectors,
        bands: a.bands,
    };
    let quiet = a.run.quiet;
    let r = penumbra::lab::report::scaling::scaling(&opts, &|t| {
        if !quiet {
            stdio::eprintln(&format!("  {t} triangles..."))
        }
    })?;
    stdio::print(&penumbra::lab::report::scaling::scaling_table(&r))?;
    Ok(())
}

pub(crate) fn run_stats(a: StatsArgs) -> anyhow::Result<bool> {
    use penumbra::lab::stats;
    threads(a.run.threads)?;
    anyhow::ensure!(a.repeat >= 1, "--repeat 0: expected at least 1");
    let sc = load(
        &a.scene,
        Overrides {
            width: a.size.width,
            height: a.size.height,
            ..Default::default()
        },
    )?;
    let mut methods: Vec<Selection> = Vec::new();
    for m in a.methods {
        if !methods.contains(&m) {
            methods.push(m);
        }
    }
    let spec = a
        .resolutions
        .as_deref()
        .map(stats::parse_resolutions)
        .transpose()?;
    let rob_default = stats::Run::rob(sc.render.sectors, sc.render.bands);
    let cull = a.culling.cull(limits::DEFAULT_CULL);
    let opts = stats::StatsOptions {
        runs: stats::plan(
            (!methods.is_empty()).then_some(methods.as_slice()),
            spec.as_deref(),
            rob_default,
        ),
        repeat: a.repeat,
        cull,
    };
    let report = stats::run(&sc, &opts)?;
    if a.csv {
        stdio::eprintln(&format!("# {}", report.header()));
        stdio::print(&report.csv())?;
    } else {
        stdio::print(&report.table())?;
    }
    if !report.all_agree() {
        stdio::eprintln(
            "error: some method's irradiance differs from the buffer's (see max_rel_diff)",
        );
    }
    Ok(report.all_agree())
}
