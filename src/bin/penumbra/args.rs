//! The command line's arguments: one clap structure a command, and the groups of flags
//! several commands share.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
use penumbra::lab::report::Reference;
use penumbra::limits;
use penumbra::render;
use penumbra::scene::{Sampling, ShadowMode};
use penumbra::shadows::Selection;

#[derive(Parser)]
#[command(
    name = "penumbra",
    version,
    about = "Exact soft shadows from linear lights, cross-checked against Embree point sampling"
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Subcommand)]
pub(crate) enum Command {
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
pub(crate) struct RunArgs {
    /// Worker threads, 1 to 1024 (default: all cores). Results are identical for any count.
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// No progress bars.
    #[arg(short, long)]
    pub(crate) quiet: bool,
}

/// The image: size and primary samples, overriding the scene's.
#[derive(Args, Clone)]
pub(crate) struct ImageArgs {
    #[command(flatten)]
    pub(crate) size: SizeArgs,
    /// Primary samples per pixel (a perfect square gives a regular subpixel grid).
    /// Default: the scene's [render] spp, else 1.
    #[arg(long)]
    pub(crate) spp: Option<u32>,
}

/// The image size, overriding the scene's camera.
#[derive(Args, Clone)]
pub(crate) struct SizeArgs {
    /// Image width in pixels (overrides the scene's camera).
    #[arg(long)]
    pub(crate) width: Option<u32>,
    /// Image height in pixels (overrides the scene's camera).
    #[arg(long)]
    pub(crate) height: Option<u32>,
}

/// The analytic clipper's flags, shared by render, probe, compare and stats.
#[derive(Args, Clone)]
pub(crate) struct ClipperArgs {
    /// Candidate selection of the analytic clipper: events (silhouette events on a
    /// ray-oriented buffer over the mesh edges, one Embree occlusion ray deciding the visible
    /// level), rob (the ray-oriented buffer over the triangles), lightbuffer (sectors only),
    /// grid (uniform 3D grid), combined (light buffer and grid) or brute (every triangle; the
    /// reference). All give the same shadows; only the time differs.
    #[arg(long, value_enum, default_value_t = Selection::DEFAULT)]
    pub(crate) method: Selection,
    /// Voxels per axis of the 3D grid (methods grid and combined), 1 to 512.
    #[arg(long, default_value_t = limits::DEFAULT_GRID)]
    pub(crate) grid: u32,
    /// Buffer sectors (theta resolution). Default: the scene's (360 unless the scene says).
    #[arg(long)]
    pub(crate) sectors: Option<u32>,
    /// Buffer bands (resolution across the light's axis). Default: the scene's (25 unless
    /// the scene says).
    #[arg(long)]
    pub(crate) bands: Option<u32>,
    #[command(flatten)]
    pub(crate) culling: CullArgs,
}

/// The culling flags, the same on every command that computes analytic shadows.
#[derive(Args, Clone)]
pub(crate) struct CullArgs {
    /// Back-face culling of closed meshes in the buffer, applied only where valid (closed,
    /// oriented meshes with the light outside and, for an image, the eye outside). The
    /// default: on, except for probe, whose points may lie inside a closed mesh. stats
    /// culls in its buffer rows only: the conventional methods never cull.
    #[arg(long, overrides_with = "no_cull")]
    pub(crate) cull: bool,
    /// No back-face culling (see --cull).
    #[arg(long, overrides_with = "cull")]
    pub(crate) no_cull: bool,
}

impl CullArgs {
    /// Culling as asked, or `default` when neither flag is given (the last one wins).
    pub(crate) fn cull(&self, default: bool) -> bool {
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
pub(crate) struct ShadowArgs {
    /// Shadow method. Default: the scene's [render] shadows for render, analytic for probe.
    #[arg(long, value_enum)]
    pub(crate) shadows: Option<ShadowMode>,
    /// Samples per light for sampled shadows (1 to 2^20). Default: the scene's [render]
    /// samples, else 16.
    #[arg(long)]
    pub(crate) samples: Option<u32>,
    /// Sample placement for sampled shadows. Default: the scene's [render] sampling, else
    /// stratified.
    #[arg(long, value_enum)]
    pub(crate) sampling: Option<Sampling>,
    #[command(flatten)]
    pub(crate) clipper: ClipperArgs,
}

#[derive(Args)]
pub(crate) struct ScalingArgs {
    /// Triangle counts, comma-separated, each from 12 to 20000000 (rounded to a blocks scene
    /// of 12 n^2 triangles; 20000000 gives 19969200).
    #[arg(long, value_delimiter = ',', default_values_t = [10_000usize, 100_000, 1_000_000])]
    pub(crate) triangles: Vec<usize>,
    /// Image width.
    #[arg(long, default_value_t = 640)]
    pub(crate) width: u32,
    /// Image height.
    #[arg(long, default_value_t = 480)]
    pub(crate) height: u32,
    /// Buffer sectors.
    #[arg(long, default_value_t = limits::DEFAULT_SECTORS)]
    pub(crate) sectors: u32,
    /// Buffer bands.
    #[arg(long, default_value_t = limits::DEFAULT_BANDS)]
    pub(crate) bands: u32,
    #[command(flatten)]
    pub(crate) run: RunArgs,
}

#[derive(Args)]
pub(crate) struct CompareArgs {
    /// The scene file (TOML).
    pub(crate) scene: PathBuf,
    /// Samples per light of the sampled runs, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "1,2,4,8,16,32,64,128,256,512,1024"
    )]
    pub(crate) samples: Vec<u32>,
    /// Sampling strategies of the sampled runs, comma-separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "stratified,regular,random"
    )]
    pub(crate) sampling: Vec<Sampling>,
    /// Runs per configuration; the report gives median times.
    #[arg(long, default_value_t = 3)]
    pub(crate) repeat: u32,
    /// Reference image: analytic, or sampled:N (stratified, N samples per light).
    #[arg(long, default_value = "analytic")]
    pub(crate) reference: Reference,
    /// Output folder (created if missing).
    #[arg(long, default_value = "compare")]
    pub(crate) out: PathBuf,
    #[command(flatten)]
    pub(crate) clipper: ClipperArgs,
    #[command(flatten)]
    pub(crate) image: ImageArgs,
    #[command(flatten)]
    pub(crate) run: RunArgs,
}

#[derive(Args)]
pub(crate) struct StabilityArgs {
    /// Folder to write stability.csv into (created if missing).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Only these case numbers, comma-separated (default: all 19).
    #[arg(long, value_delimiter = ',')]
    pub(crate) cases: Vec<u32>,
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
pub(crate) struct RenderArgs {
    /// The scene file (TOML).
    pub(crate) scene: PathBuf,
    /// Output image: .png (8-bit sRGB) or .exr (linear float). Written to a temporary file
    /// and renamed, so an interrupted render never leaves a broken image. An existing file
    /// keeps its mode; a read-only one is refused (exit 2).
    #[arg(short, long, default_value = "render.png")]
    pub(crate) output: PathBuf,
    #[command(flatten)]
    pub(crate) shadow: ShadowArgs,
    #[command(flatten)]
    pub(crate) image: ImageArgs,
    /// Exposure in stops, -64 to 64: pixel values are multiplied by 2^exposure before
    /// encoding. An image with a non-finite pixel is never written (exit 2).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub(crate) exposure: f64,
    /// Memory the render may allocate beyond the scene, in GiB (default: the memory
    /// available). The render runs in tiles of at most 2^20 pixel samples and 1 GiB of
    /// per-sample state, so spp and the light count do not raise the need; the frame
    /// (24 bytes a pixel) and the Embree scene (up to 160 bytes a triangle) do, and a render
    /// whose estimate passes the limit is refused before any work.
    #[arg(long)]
    pub(crate) max_memory: Option<f64>,
    /// Render only the pixels of columns X0..X1 and rows Y0..Y1 (half-open, from the top
    /// left), each byte-identical to the same pixel of the whole render; only they are
    /// traced and shaded. The EXR's data window is the crop (the display window the full
    /// frame); the PNG records it in a "penumbra:crop" text chunk. `penumbra merge`
    /// assembles the crops of a frame.
    #[arg(long, value_name = "X0,Y0,X1,Y1")]
    pub(crate) crop: Option<render::Crop>,
    /// Passes (AOVs) to write beside the image, as named layers of the EXR output
    /// (`-o` must end in .exr; not with --crop): irradiance and visible (one channel a
    /// light, `irradiance.light0`, ...), position and normal (X, Y, Z), albedo (R, G, B),
    /// coverage (A), comma-separated, or `all`. The image's own channels are the same
    /// either way.
    #[arg(long, value_delimiter = ',', value_parser = aov_name)]
    pub(crate) aov: Vec<String>,
    #[command(flatten)]
    pub(crate) run: RunArgs,
}

/// One `--aov` value: a pass name or `all`.
pub(crate) fn aov_name(s: &str) -> Result<String, String> {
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
pub(crate) struct MergeArgs {
    /// The frame: .exr (from EXR parts) or .png (from EXR or PNG parts), written through a
    /// temporary file.
    #[arg(short, long)]
    pub(crate) output: PathBuf,
    /// The parts: images written by `render --crop`, which must tile one frame exactly.
    #[arg(required = true)]
    pub(crate) parts: Vec<PathBuf>,
}

#[derive(Args)]
pub(crate) struct TilesArgs {
    /// The scene file (TOML).
    pub(crate) scene: PathBuf,
    /// The grid, COLSxROWS.
    #[arg(long, default_value = "4x4")]
    pub(crate) tiles: render::crop::Grid,
    #[command(flatten)]
    pub(crate) size: SizeArgs,
}

#[derive(Args)]
#[command(after_help = "\
Example: penumbra farm-template shot.0001.toml shot.0002.toml --tiles 4x4 -o job.yaml -- --spp 4
then `openjd check job.yaml` and `openjd run job.yaml --step Merge --run-dependencies` (or \
submit it to a farm). Arguments after -- go to every `penumbra render` task. The scenes are \
read to learn their image size (one size for the whole sequence) and written into the \
template as absolute paths, which must name the same files on the workers.")]
pub(crate) struct FarmTemplateArgs {
    /// The scene files of the sequence, one a frame, in order (a frame is named by its
    /// file's stem: shot.0001.toml is frame shot.0001).
    #[arg(required = true)]
    pub(crate) scenes: Vec<PathBuf>,
    /// Tiles per frame, COLSxROWS.
    #[arg(long, default_value = "4x4")]
    pub(crate) tiles: render::crop::Grid,
    /// The job template to write (YAML).
    #[arg(short, long, default_value = "job.yaml")]
    pub(crate) output: PathBuf,
    /// The folder of the tiles (default of the job parameter PartsDir; written relative to
    /// the template's folder).
    #[arg(long, default_value = "parts")]
    pub(crate) parts_dir: PathBuf,
    /// The folder of the merged frames, STEM.png or STEM.exr (default of OutDir).
    #[arg(long, default_value = "frames")]
    pub(crate) out_dir: PathBuf,
    /// The frames' format.
    #[arg(long, value_parser = ["png", "exr"], default_value = "png")]
    pub(crate) format: String,
    /// The penumbra binary the workers run (default of the job parameter Penumbra;
    /// default: this binary).
    #[arg(long)]
    pub(crate) penumbra: Option<PathBuf>,
    #[command(flatten)]
    pub(crate) size: SizeArgs,
    /// More arguments of every `penumbra render` task, after --.
    #[arg(last = true)]
    pub(crate) render_args: Vec<String>,
}

#[derive(Args)]
pub(crate) struct ProbeArgs {
    /// The scene file (TOML).
    pub(crate) scene: PathBuf,
    /// Receiver points: CSV with the header x,y,z,nx,ny,nz.
    #[arg(long)]
    pub(crate) points: PathBuf,
    #[command(flatten)]
    pub(crate) shadow: ShadowArgs,
    /// Move each point by exactly D world units along its normal before testing
    /// visibility (0 included); default: the renderer's receiver offset.
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) offset: Option<f64>,
    #[command(flatten)]
    pub(crate) run: RunArgs,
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
pub(crate) struct StatsArgs {
    /// The scene file (TOML).
    pub(crate) scene: PathBuf,
    /// Methods to run, comma-separated. Default: those named in --resolutions, else all
    /// but brute.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub(crate) methods: Vec<Selection>,
    /// Resolutions per method (syntax below).
    #[arg(long)]
    pub(crate) resolutions: Option<String>,
    /// Timed repetitions of each run; medians are reported.
    #[arg(long, default_value_t = 3)]
    pub(crate) repeat: usize,
    #[command(flatten)]
    pub(crate) size: SizeArgs,
    #[command(flatten)]
    pub(crate) culling: CullArgs,
    /// CSV on stdout instead of the table.
    #[arg(long)]
    pub(crate) csv: bool,
    #[command(flatten)]
    pub(crate) run: RunArgs,
}
