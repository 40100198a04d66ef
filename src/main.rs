//! The `penumbra` command line: a thin layer over the library.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use penumbra::probe::{self, ProbeOptions};
use penumbra::render::{self, Timings};
use penumbra::rob::RobOptions;
use penumbra::scene::overrides::Overrides;
use penumbra::scene::{self, Sampling, ShadowMode};
use penumbra::shadows::Accel;
use penumbra::shadows::AccelOptions;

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
    /// Run the stiff and extreme cases (docs/stability.md) against their independent
    /// answers: a table on stdout, CSV in --out; exit 2 if a case fails.
    Stability(StabilityArgs),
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
    use penumbra::stability;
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
    print!("{}", stability::table(&rows));
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create the folder", dir.display()))?;
        let path = dir.join("stability.csv");
        std::fs::write(&path, stability::csv(&rows))
            .with_context(|| format!("{}: cannot write the CSV", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    let failed = rows.iter().filter(|r| !r.passed()).count();
    anyhow::ensure!(failed == 0, "{failed} case(s) failed");
    Ok(())
}

/// Options shared by commands that compute shadows.
#[derive(Args, Clone)]
struct ShadowArgs {
    /// Shadow method: none, sampled (Embree shadow rays) or analytic (exact). Default: the
    /// scene's [render] shadows.
    #[arg(long, value_parser = parse_shadows)]
    shadows: Option<ShadowMode>,
    /// Samples per light for sampled shadows (1 to 2^20). Default: the scene's.
    #[arg(long)]
    samples: Option<u32>,
    /// Sample placement for sampled shadows: stratified, regular or random.
    #[arg(long, value_parser = parse_sampling)]
    sampling: Option<Sampling>,
    /// Candidate selection of the analytic clipper: rob (the ray-oriented buffer),
    /// lightbuffer (sectors only), grid (uniform 3D grid), combined (light buffer and grid)
    /// or brute (every triangle; the reference). All give the same shadows.
    #[arg(long, default_value = "rob")]
    method: Accel,
    /// Voxels per axis of the 3D grid (methods grid and combined), 1 to 512.
    #[arg(long, default_value_t = 50)]
    grid: u32,
    /// Buffer sectors (theta resolution). Default: the scene's (720).
    #[arg(long)]
    sectors: Option<u32>,
    /// Buffer bands (phi/psi resolution). Default: the scene's (50).
    #[arg(long)]
    bands: Option<u32>,
}

#[derive(Args)]
struct RenderArgs {
    /// The scene file (TOML).
    scene: PathBuf,
    /// Output image: .png (8-bit sRGB) or .exr (linear float). Written to a temporary file
    /// and renamed, so an interrupted render never leaves a broken image.
    #[arg(short, long, default_value = "render.png")]
    output: PathBuf,
    #[command(flatten)]
    shadow: ShadowArgs,
    /// Primary samples per pixel (a perfect square gives a regular subpixel grid).
    #[arg(long)]
    spp: Option<u32>,
    /// Image width in pixels (overrides the scene's camera).
    #[arg(long)]
    width: Option<u32>,
    /// Image height in pixels (overrides the scene's camera).
    #[arg(long)]
    height: Option<u32>,
    /// Exposure in stops: pixel values are multiplied by 2^exposure before encoding.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    exposure: f64,
    /// Worker threads (default: all cores). The image is identical for any count.
    #[arg(long)]
    threads: Option<usize>,
    /// Disable back-face culling of closed meshes in the buffer (it is applied only where
    /// valid: closed meshes with the eye and the light outside).
    #[arg(long)]
    no_cull: bool,
    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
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
    /// Back-face culling of closed meshes (off by default: probe points may lie inside a
    /// closed mesh, where culling would change the answer).
    #[arg(long)]
    cull: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

fn parse_shadows(s: &str) -> Result<ShadowMode, String> {
    match s {
        "none" => Ok(ShadowMode::None),
        "sampled" => Ok(ShadowMode::Sampled),
        "analytic" => Ok(ShadowMode::Analytic),
        _ => Err(format!("`{s}`: expected none, sampled or analytic")),
    }
}

fn parse_sampling(s: &str) -> Result<Sampling, String> {
    match s {
        "stratified" => Ok(Sampling::Stratified),
        "regular" => Ok(Sampling::Regular),
        "random" => Ok(Sampling::Random),
        _ => Err(format!("`{s}`: expected stratified, regular or random")),
    }
}

fn threads(n: Option<usize>) -> anyhow::Result<()> {
    if let Some(n) = n {
        anyhow::ensure!(n >= 1, "--threads 0: expected at least 1");
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("cannot start the thread pool")?;
    }
    Ok(())
}

fn overrides(s: &ShadowArgs) -> Overrides {
    Overrides {
        shadows: s.shadows,
        samples: s.samples,
        sampling: s.sampling,
        sectors: s.sectors,
        bands: s.bands,
        ..Default::default()
    }
}

fn run_render(a: RenderArgs) -> anyhow::Result<()> {
    threads(a.threads)?;
    let t = Instant::now();
    let mut sc = scene::load(&a.scene)?;
    let load_s = t.elapsed().as_secs_f64();
    let o = Overrides {
        spp: a.spp,
        width: a.width,
        height: a.height,
        ..overrides(&a.shadow)
    };
    o.apply(&mut sc)?;
    anyhow::ensure!(
        a.exposure.is_finite(),
        "--exposure {}: expected a finite number",
        a.exposure
    );
    let opts = AccelOptions {
        rob: RobOptions {
            sectors: sc.render.sectors,
            bands: sc.render.bands,
            cull: !a.no_cull,
            outside: vec![sc.camera.eye],
        },
        grid: a.shadow.grid,
    };
    let method = render::method_of(&sc.render, a.shadow.method, opts);
    let bar = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(sc.camera.height as u64)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} rows")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message("primary rays");
    let (frame, mut report) = render::render(&sc, &method, sc.render.spp, &|n| bar.inc(n))?;
    bar.finish_and_clear();
    let t = Instant::now();
    frame.write(&a.output, a.exposure)?;
    report.timings = Timings {
        load_s,
        write_s: t.elapsed().as_secs_f64(),
        ..report.timings
    };
    eprint!("{}", report.summary());
    eprintln!("  wrote {}", a.output.display());
    Ok(())
}

fn run_probe(a: ProbeArgs) -> anyhow::Result<()> {
    threads(a.threads)?;
    let mut sc = scene::load(&a.scene)?;
    overrides(&a.shadow).apply(&mut sc)?;
    let text = std::fs::read_to_string(&a.points).map_err(|source| probe::ProbeError::Io {
        path: a.points.clone(),
        source,
    })?;
    let points = probe::parse_points(&text, &a.points)?;
    if let Some(d) = a.offset {
        anyhow::ensure!(d.is_finite(), "--offset {d}: expected a finite distance");
    }
    let opts = ProbeOptions {
        analytic: a.shadow.shadows != Some(ShadowMode::Sampled),
        samples: sc.render.samples,
        sampling: sc.render.sampling,
        accel: a.shadow.method,
        accel_opts: AccelOptions {
            rob: RobOptions {
                sectors: sc.render.sectors,
                bands: sc.render.bands,
                cull: a.cull,
                outside: vec![],
            },
            grid: a.shadow.grid,
        },
        offset: a.offset,
    };
    let csv = probe::probe(&sc, &points, &opts)?;
    print!("{csv}");
    Ok(())
}

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    let r = match cli.command {
        Command::Render(a) => run_render(a),
        Command::Probe(a) => run_probe(a),
        Command::Stability(a) => run_stability(a),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
