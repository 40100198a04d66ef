//! The `penumbra` command line: a thin layer over the library.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use penumbra::lab::report::{self, CompareOptions, Reference};
use penumbra::limits;
use penumbra::probe::{self, ProbeOptions};
use penumbra::render::{self, Timings};
use penumbra::scene::overrides::Overrides;
use penumbra::scene::{self, Sampling, ShadowMode};
use penumbra::shadows::{Method, Selection, SelectionOptions};
use penumbra::stdio;

#[derive(Parser)]
#[command(
    name = "penumbra",
    version,
    about = "Exact soft shadows from linear lights, cross-checked against Embree point sampling"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene to a PNG (8-bit sRGB) or EXR (linear float) image.
    Render(RenderArgs),
    /// Shadow queries at the receiver points of a CSV file; CSV on stdout.
    Probe(ProbeArgs),
    /// Analytic against sampled shadows over one shared primary pass: error against run
    /// time, as compare.csv, compare.json, a plot, the images and report.html.
    Compare(CompareArgs),
    /// Buffer build time and memory against triangle count (random blocks scaled from
    /// 10^4 to 10^6 triangles, analytic render at 640x480), with the log-log slope.
    Scaling(ScalingArgs),
    /// The paper's comparison: the ray-oriented buffer against the light buffer, the 3D
    /// grid and their combination, on the same receivers (a table, or CSV with --csv).
    Stats(StatsArgs),
    /// Assemble a frame from the regions of `render --crop` (any order), checking that they
    /// tile it exactly; the bytes are those of the frame rendered whole.
    Merge(MergeArgs),
    /// The tiles of a scene's image in a grid, one crop X0,Y0,X1,Y1 a line (what a farm
    /// gives `render --crop`).
    Tiles(TilesArgs),
    /// Write an OpenJD job template (jobtemplate-2023-09) that renders a sequence of scene
    /// files in tiles (a frame x tile step of `render --crop`) and merges each frame (a
    /// dependent step of `merge`).
    FarmTemplate(FarmTemplateArgs),
    /// Run the stiff and extreme cases (docs/results.md, "Numerical stability") against their independent
    /// answers: a table on stdout, CSV in --out; exit 2 if a case fails.
    Stability(StabilityArgs),
}

/// Options every command that runs work in parallel shares.
#[derive(Args, Clone)]
struct RunArgs {
    /// Worker threads, 1 to 1024 (default: all cores). Results are identical for any count.
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bars.
    #[arg(short, long)]
    quiet: bool,
}

/// The image: size and primary samples, overriding the scene's.
#[derive(Args, Clone)]
struct ImageArgs {
    #[command(flatten)]
    size: SizeArgs,
    /// Primary samples per pixel (a perfect square gives a regular subpixel grid).
    /// Default: the scene's [render] spp, else 1.
    #[arg(long)]
    spp: Option<u32>,
}

/// The image size, overriding the scene's camera.
#[derive(Args, Clone)]
struct SizeArgs {
    /// Image width in pixels (overrides the scene's camera).
    #[arg(long)]
    width: Option<u32>,
    /// Image height in pixels (overrides the scene's camera).
    #[arg(long)]
    height: Option<u32>,
}

/// The analytic clipper's flags, shared by render, probe, compare and stats.
#[derive(Args, Clone)]
struct ClipperArgs {
    /// Candidate selection of the analytic clipper: rob (the ray-oriented buffer),
    /// lightbuffer (sectors only), grid (uniform 3D grid), combined (light buffer and grid)
    /// or brute (every triangle; the reference). All give the same shadows; only the time
    /// differs.
    #[arg(long, value_enum, default_value_t = Selection::Rob)]
    method: Selection,
    /// Voxels per axis of the 3D grid (methods grid and combined), 1 to 512.
    #[arg(long, default_value_t = limits::DEFAULT_GRID)]
    grid: u32,
    /// Buffer sectors (theta resolution). Default: the scene's (360 unless the scene says).
    #[arg(long)]
    sectors: Option<u32>,
    /// Buffer bands (resolution across the light's axis). Default: the scene's (25 unless
    /// the scene says).
    #[arg(long)]
    bands: Option<u32>,
    #[command(flatten)]
    culling: CullArgs,
}

/// The culling flags, the same on every command that computes analytic shadows.
#[derive(Args, Clone)]
struct CullArgs {
    /// Back-face culling of closed meshes in the buffer, applied only where valid (closed,
    /// oriented meshes with the light outside and, for an image, the eye outside). The
    /// default: on, except for probe, whose points may lie inside a closed mesh. stats
    /// culls in its buffer rows only: the conventional methods never cull.
    #[arg(long, overrides_with = "no_cull")]
    cull: bool,
    /// No back-face culling (see --cull).
    #[arg(long, overrides_with = "cull")]
    no_cull: bool,
}

impl CullArgs {
    /// Culling as asked, or `default` when neither flag is given (the last one wins).
    fn cull(&self, default: bool) -> bool {
        if self.cull {
            true
        } else if self.no_cull {
            false
        } else {
            default
        }
    }
}

/// Options shared by commands that compute shadows.
#[derive(Args, Clone)]
struct ShadowArgs {
    /// Shadow method. Default: the scene's [render] shadows for render, analytic for probe.
    #[arg(long, value_enum)]
    shadows: Option<ShadowMode>,
    /// Samples per light for sampled shadows (1 to 2^20). Default: the scene's [render]
    /// samples, else 16.
    #[arg(long)]
    samples: Option<u32>,
    /// Sample placement for sampled shadows. Default: the scene's [render] sampling, else
    /// stratified.
    #[arg(long, value_enum)]
    sampling: Option<Sampling>,
    #[command(flatten)]
    clipper: ClipperArgs,
}

#[derive(Args)]
struct ScalingArgs {
    /// Triangle counts, comma-separated, each from 12 to 20000000 (rounded to a blocks scene
    /// of 12 n^2 triangles; 20000000 gives 19969200).
    #[arg(long, value_delimiter = ',', default_values_t = [10_000usize, 100_000, 1_000_000])]
    triangles: Vec<usize>,
    /// Image width.
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Image height.
    #[arg(long, default_value_t = 480)]
    height: u32,
    /// Buffer sectors.
    #[arg(long, default_value_t = limits::DEFAULT_SECTORS)]
    sectors: u32,
    /// Buffer bands.
    #[arg(long, default_value_t = limits::DEFAULT_BANDS)]
    bands: u32,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Args)]
struct CompareArgs {
    /// The scene file (TOML).
    scene: PathBuf,
    /// Samples per light of the sampled runs, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "1,2,4,8,16,32,64,128,256,512,1024"
    )]
    samples: Vec<u32>,
    /// Sampling strategies of the sampled runs, comma-separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "stratified,regular,random"
    )]
    sampling: Vec<Sampling>,
    /// Runs per configuration; the report gives median times.
    #[arg(long, default_value_t = 3)]
    repeat: u32,
    /// Reference image: analytic, or sampled:N (stratified, N samples per light).
    #[arg(long, default_value = "analytic")]
    reference: Reference,
    /// Output folder (created if missing).
    #[arg(long, default_value = "compare")]
    out: PathBuf,
    #[command(flatten)]
    clipper: ClipperArgs,
    #[command(flatten)]
    image: ImageArgs,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Args)]
struct StabilityArgs {
    /// Folder to write stability.csv into (created if missing).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Only these case numbers, comma-separated (default: all 19).
    #[arg(long, value_delimiter = ',')]
    cases: Vec<u32>,
}

fn run_stability(a: StabilityArgs) -> anyhow::Result<()> {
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

#[derive(Args)]
#[command(after_help = "\
Limits: the scene, OBJ, MTL, texture and points files must be regular files (a FIFO or a \
device is refused), of at most 64 MiB, 4 GiB, 64 MiB, 256 MiB and 1 GiB. Images up to 65536 pixels a side and \
2^28 pixels, spp up to 4096, samples up to 2^20, threads 1 to 1024, exposure -64 to 64 \
stops. The render runs in tiles of at most 2^20 pixel samples and 1 GiB of per-sample state; \
one whose estimate (frame 24 bytes a pixel, Embree up to 160 bytes a triangle, decoded \
textures) passes the \
memory available or --max-memory exits 2 before any work, as do an unknown image format, a \
missing output folder, values whose products overflow f32 and a light that reaches more \
than 1e7 times the meshes' extent.")]
struct RenderArgs {
    /// The scene file (TOML).
    scene: PathBuf,
    /// Output image: .png (8-bit sRGB) or .exr (linear float). Written to a temporary file
    /// and renamed, so an interrupted render never leaves a broken image. An existing file
    /// keeps its mode; a read-only one is refused (exit 2).
    #[arg(short, long, default_value = "render.png")]
    output: PathBuf,
    #[command(flatten)]
    shadow: ShadowArgs,
    #[command(flatten)]
    image: ImageArgs,
    /// Exposure in stops, -64 to 64: pixel values are multiplied by 2^exposure before
    /// encoding. An image with a non-finite pixel is never written (exit 2).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    exposure: f64,
    /// Memory the render may allocate beyond the scene, in GiB (default: the memory
    /// available). The render runs in tiles of at most 2^20 pixel samples and 1 GiB of
    /// per-sample state, so spp and the light count do not raise the need; the frame
    /// (24 bytes a pixel) and the Embree scene (up to 160 bytes a triangle) do, and a render
    /// whose estimate passes the limit is refused before any work.
    #[arg(long)]
    max_memory: Option<f64>,
    /// Render only the pixels of columns X0..X1 and rows Y0..Y1 (half-open, from the top
    /// left), each byte-identical to the same pixel of the whole render; only they are
    /// traced and shaded. The EXR's data window is the crop (the display window the full
    /// frame); the PNG records it in a "penumbra:crop" text chunk. `penumbra merge`
    /// assembles the crops of a frame.
    #[arg(long, value_name = "X0,Y0,X1,Y1")]
    crop: Option<render::Crop>,
    /// Passes (AOVs) to write beside the image, as named layers of the EXR output
    /// (`-o` must end in .exr; not with --crop): irradiance and visible (one channel a
    /// light, `irradiance.light0`, ...), position and normal (X, Y, Z), albedo (R, G, B),
    /// coverage (A), comma-separated, or `all`. The image's own channels are the same
    /// either way.
    #[arg(long, value_delimiter = ',', value_parser = aov_name)]
    aov: Vec<String>,
    #[command(flatten)]
    run: RunArgs,
}

/// One `--aov` value: a pass name or `all`.
fn aov_name(s: &str) -> Result<String, String> {
    if s == "all" || render::passes::PASS_NAMES.contains(&s) {
        Ok(s.to_string())
    } else {
        Err(format!(
            "unknown pass `{s}`: expected all or {}",
            render::passes::PASS_NAMES.join(", ")
        ))
    }
}

#[derive(Args)]
struct MergeArgs {
    /// The frame: .exr (from EXR parts) or .png (from EXR or PNG parts), written through a
    /// temporary file.
    #[arg(short, long)]
    output: PathBuf,
    /// The parts: images written by `render --crop`, which must tile one frame exactly.
    #[arg(required = true)]
    parts: Vec<PathBuf>,
}

#[derive(Args)]
struct TilesArgs {
    /// The scene file (TOML).
    scene: PathBuf,
    /// The grid, COLSxROWS.
    #[arg(long, default_value = "4x4")]
    tiles: render::crop::Grid,
    #[command(flatten)]
    size: SizeArgs,
}

#[derive(Args)]
#[command(after_help = "\
Example: penumbra farm-template shot.0001.toml shot.0002.toml --tiles 4x4 -o job.yaml -- --spp 4
then `openjd check job.yaml` and `openjd run job.yaml --step Merge --run-dependencies` (or \
submit it to a farm). Arguments after -- go to every `penumbra render` task. The scenes are \
read to learn their image size (one size for the whole sequence) and written into the \
template as absolute paths, which must name the same files on the workers.")]
struct FarmTemplateArgs {
    /// The scene files of the sequence, one a frame, in order (a frame is named by its
    /// file's stem: shot.0001.toml is frame shot.0001).
    #[arg(required = true)]
    scenes: Vec<PathBuf>,
    /// Tiles per frame, COLSxROWS.
    #[arg(long, default_value = "4x4")]
    tiles: render::crop::Grid,
    /// The job template to write (YAML).
    #[arg(short, long, default_value = "job.yaml")]
    output: PathBuf,
    /// The folder of the tiles (default of the job parameter PartsDir; written relative to
    /// the template's folder).
    #[arg(long, default_value = "parts")]
    parts_dir: PathBuf,
    /// The folder of the merged frames, STEM.png or STEM.exr (default of OutDir).
    #[arg(long, default_value = "frames")]
    out_dir: PathBuf,
    /// The frames' format.
    #[arg(long, value_parser = ["png", "exr"], default_value = "png")]
    format: String,
    /// The penumbra binary the workers run (default of the job parameter Penumbra;
    /// default: this binary).
    #[arg(long)]
    penumbra: Option<PathBuf>,
    #[command(flatten)]
    size: SizeArgs,
    /// More arguments of every `penumbra render` task, after --.
    #[arg(last = true)]
    render_args: Vec<String>,
}

#[derive(Args)]
struct ProbeArgs {
    /// The scene file (TOML).
    scene: PathBuf,
    /// Receiver points: CSV with the header x,y,z,nx,ny,nz.
    #[arg(long)]
    points: PathBuf,
    #[command(flatten)]
    shadow: ShadowArgs,
    /// Move each point by exactly D world units along its normal before testing
    /// visibility (0 included); default: the renderer's receiver offset.
    #[arg(long, allow_negative_numbers = true)]
    offset: Option<f64>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Args)]
#[command(after_help = "\
Resolutions: METHOD:RES[,RES...][;METHOD:...], where a rob RES is SECTORSxBANDS, a \
lightbuffer RES is SECTORS, a grid RES is G (or G^3) voxels per axis, a combined RES is \
SECTORS+G, and brute has none (write `brute`). Methods without a list use their default \
sweep:
  rob:90x10,360x25,720x50,1440x100
  lightbuffer:90,360,720,1440,2880
  grid:10,25,50,100
  combined:360+25,720+50,1440+100
Example: --resolutions 'rob:720x50;grid:10,25,50;lightbuffer:90,360,720;combined:720+50'

A rob row is always run; the reference is the rob row with the smallest shadow_s, and \
ratio_to_rob is each row's shadow_s over it. Every row's irradiance is compared with the \
reference's; a row that differs by more than 1e-6 of the largest irradiance is marked \
and the command exits with status 1.")]
struct StatsArgs {
    /// The scene file (TOML).
    scene: PathBuf,
    /// Methods to run, comma-separated. Default: those named in --resolutions, else all
    /// but brute.
    #[arg(long, value_enum, value_delimiter = ',')]
    methods: Vec<Selection>,
    /// Resolutions per method (syntax below).
    #[arg(long)]
    resolutions: Option<String>,
    /// Timed repetitions of each run; medians are reported.
    #[arg(long, default_value_t = 3)]
    repeat: usize,
    #[command(flatten)]
    size: SizeArgs,
    #[command(flatten)]
    culling: CullArgs,
    /// CSV on stdout instead of the table.
    #[arg(long)]
    csv: bool,
    #[command(flatten)]
    run: RunArgs,
}

/// Starts the thread pool with `--threads` workers, when given.
fn threads(n: Option<usize>) -> anyhow::Result<()> {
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
fn load(path: &std::path::Path, o: Overrides) -> anyhow::Result<scene::Scene> {
    let mut sc = scene::load(path)?;
    o.apply(&mut sc)?;
    Ok(sc)
}

/// The overrides of the shadow options and the image.
fn overrides(s: &ShadowArgs, image: Option<&ImageArgs>) -> Overrides {
    Overrides {
        shadows: s.shadows,
        samples: s.samples,
        sampling: s.sampling,
        ..clipper_overrides(&s.clipper, image)
    }
}

/// The overrides of the buffer's resolution and the image.
fn clipper_overrides(c: &ClipperArgs, image: Option<&ImageArgs>) -> Overrides {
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
fn bar(quiet: bool, template: &str) -> indicatif::ProgressBar {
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
const MAX_EXPOSURE: f64 = 64.0;

fn run_render(a: RenderArgs) -> anyhow::Result<()> {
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
        passes: !aovs.is_empty(),
        cancel: None,
    };
    // One bar over the whole render: each stage sets its message and length.
    let stage_now = std::sync::Mutex::new(None);
    let render::Rendered {
        frame,
        passes,
        mut report,
    } = render::render_region_with(
        &sc,
        &method,
        sc.render.spp,
        &opts,
        crop.unwrap_or(render::Crop::full(w, h)),
        &|stage, done, total| {
            if let Ok(mut cur) = stage_now.lock() {
                if *cur != Some(stage) {
                    *cur = Some(stage);
                    bar.set_message(stage.describe());
                    bar.set_length(total);
                    bar.set_position(0);
                }
                bar.set_position(done.max(bar.position()));
            }
        },
    )?;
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

fn run_merge(a: MergeArgs) -> anyhow::Result<()> {
    render::merge::merge_files(&a.parts, &a.output)?;
    stdio::eprintln(&format!(
        "merged {} parts into {}",
        a.parts.len(),
        a.output.display()
    ));
    Ok(())
}

fn run_tiles(a: TilesArgs) -> anyhow::Result<()> {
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

fn run_farm_template(a: FarmTemplateArgs) -> anyhow::Result<()> {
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

fn run_probe(a: ProbeArgs) -> anyhow::Result<()> {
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

fn run_compare(a: CompareArgs) -> anyhow::Result<()> {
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

fn run_scaling(a: ScalingArgs) -> anyhow::Result<()> {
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

fn run_stats(a: StatsArgs) -> anyhow::Result<bool> {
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

fn main() -> ExitCode {
    stdio::init_logger();
    let cli = Cli::parse();
    // A signal that ends the process (SIGINT, SIGTERM, SIGHUP, ...) during a write leaves no
    // temporary file behind, whichever command writes (an image, a report, a CSV).
    if let Err(e) = penumbra::files::remove_temporaries_on_signals() {
        stdio::eprintln(&format!("error: cannot watch for signals: {e}"));
        return ExitCode::from(2);
    }
    let r = match cli.command {
        Command::Render(a) => run_render(a),
        Command::Probe(a) => run_probe(a),
        Command::Compare(a) => run_compare(a),
        Command::Scaling(a) => run_scaling(a),
        Command::Stats(a) => match run_stats(a) {
            Ok(true) => Ok(()),
            Ok(false) => return ExitCode::from(1),
            Err(e) => Err(e),
        },
        Command::Stability(a) => run_stability(a),
        Command::Merge(a) => run_merge(a),
        Command::Tiles(a) => run_tiles(a),
        Command::FarmTemplate(a) => run_farm_template(a),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        // The reader of stdout went away (`| head`): stop quietly, as a Unix tool does.
        Err(e) if stdio::is_closed_stdout(e.as_ref()) => ExitCode::SUCCESS,
        Err(e) => {
            stdio::eprintln(&format!("error: {e:#}"));
            ExitCode::from(2)
        }
    }
}
