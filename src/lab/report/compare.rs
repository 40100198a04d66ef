//! The comparison itself: one primary pass, then the analytic shadows and every sampled
//! configuration over the same receivers, each timed by phase and measured against a
//! reference image.
//!
//! Phases and how they are timed: `render::timing`, the harness `stats` uses too (each
//! the median of `repeat` runs in this process, on the same thread pool, after one untimed
//! warm-up round of the analytic pass and the first sampled configuration). Primary
//! visibility is shared and not counted.
//!
//! Errors are computed on the final linear-radiance images, per colour channel: RMSE and
//! mean absolute error average over all pixels and the three channels, the maximum is over
//! both, and PSNR is 20 log10(peak / RMSE) with peak the largest reference value of any
//! channel. Penumbra pixels are those where, for some pixel sample that hit a surface and
//! some light, the reference's visible fraction f is strictly inside (0, 1): with an
//! analytic reference `tol < f < 1 - tol` with tol = 1e-9 (an exact fraction carries
//! rounding of a few ulps of the light parameter; 1e-9 is far above that and far below
//! any penumbra a 1024-sample run could resolve), with a sampled reference 0 < f < 1
//! (its fractions are ratios of counts, exact).

use super::ReportError;
use crate::render::timing::{timed_run, Shared};
use crate::render::{Frame, GBuffer};
use crate::scene::{Sampling, Scene};
use crate::shadows::analytic::occluders_for;
use crate::shadows::{Method, Selection, SelectionOptions, ShadowResult, ShadowStats};

/// What the comparison is measured against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reference {
    /// The analytic render itself (its own error is then zero).
    Analytic,
    /// A stratified sampled render with this many samples per light: an independent
    /// estimate against which the analytic result's own error is measured.
    Sampled(u32),
}

impl std::str::FromStr for Reference {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "analytic" {
            return Ok(Reference::Analytic);
        }
        if let Some(n) = s.strip_prefix("sampled:") {
            return match n.parse::<u32>() {
                Ok(n) if (1..=crate::scene::load::MAX_SAMPLES).contains(&n) => {
                    Ok(Reference::Sampled(n))
                }
                _ => Err(format!(
                    "`{s}`: expected sampled:N with N a whole number from 1 to {}",
                    crate::scene::load::MAX_SAMPLES
                )),
            };
        }
        Err(format!("`{s}`: expected analytic or sampled:N"))
    }
}

impl std::fmt::Display for Reference {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Reference::Analytic => write!(f, "analytic"),
            Reference::Sampled(n) => write!(f, "sampled:{n} (stratified)"),
        }
    }
}

/// What to compare.
#[derive(Clone, Debug, PartialEq)]
pub struct CompareOptions {
    /// Samples per light of the sampled runs.
    pub samples: Vec<u32>,
    /// Sampling strategies of the sampled runs.
    pub strategies: Vec<Sampling>,
    /// Runs per configuration; times are medians (>= 1).
    pub repeat: u32,
    /// The reference image.
    pub reference: Reference,
    /// Candidate selection of the analytic clipper.
    pub selection: Selection,
    /// Back-face culling of closed meshes in the buffer (where valid, eye outside).
    pub cull: bool,
    /// Voxels per axis of the 3D grid (methods grid and combined).
    pub grid: u32,
    /// The command line, for the report.
    pub command_line: String,
}

impl Default for CompareOptions {
    fn default() -> Self {
        CompareOptions {
            samples: (0..=10).map(|k| 1 << k).collect(),
            strategies: vec![Sampling::Stratified, Sampling::Regular, Sampling::Random],
            repeat: 3,
            reference: Reference::Analytic,
            selection: Selection::DEFAULT,
            cull: true,
            grid: 50,
            command_line: String::new(),
        }
    }
}

/// Phase times of a run, as the one timing harness defines them (`render::timing`).
pub use crate::render::timing::PhaseTimes;

/// Error of an image against the reference, in linear radiance.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorStats {
    /// Root mean square error.
    pub rmse: f64,
    /// Mean absolute error.
    pub mean_abs: f64,
    /// Largest absolute error.
    pub max_abs: f64,
}

/// One run: the analytic render or one sampled configuration.
#[derive(Clone, Debug)]
pub struct Run {
    /// `analytic` or `sampled`.
    pub method: &'static str,
    /// Sampling strategy (sampled runs).
    pub strategy: Option<Sampling>,
    /// Samples per light (sampled runs).
    pub samples: Option<u32>,
    /// Buffer sectors (analytic with the buffer).
    pub sectors: Option<u32>,
    /// Buffer bands (analytic with the buffer).
    pub bands: Option<u32>,
    /// Phase times.
    pub times: PhaseTimes,
    /// Shadow rays traced (sampled; 0 for analytic).
    pub rays: u64,
    /// Error over all pixels.
    pub error: ErrorStats,
    /// PSNR in dB; None where undefined (zero error, or a black reference).
    pub psnr: Option<f64>,
    /// Error over penumbra pixels; None when the reference has none.
    pub penumbra: Option<ErrorStats>,
    /// Shadow time of this run over that of the analytic run.
    pub speedup: Option<f64>,
    /// The shadow pass's statistics (first repeat).
    pub stats: ShadowStats,
    /// The image (first repeat; every repeat gives the same image).
    pub frame: Frame,
}

/// The reference image and where it came from.
#[derive(Clone, Debug)]
pub struct ReferenceImage {
    /// Which reference.
    pub kind: Reference,
    /// The image.
    pub frame: Frame,
    /// Seconds it took (shadow pass and shading, one run).
    pub shadow_s: f64,
    /// Penumbra pixels, as a mask over the image.
    pub penumbra: Vec<bool>,
}

/// Scene and machine facts for the report.
#[derive(Clone, Debug, Default)]
pub struct Environment {
    /// CPU model ([`crate::machine::cpu_model`]).
    pub cpu: String,
    /// Logical cores available to the process.
    pub cores: usize,
    /// Worker threads used.
    pub threads: usize,
    /// Triangles in the scene.
    pub triangles: usize,
    /// Lights.
    pub lights: usize,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Primary samples per pixel.
    pub spp: u32,
    /// Receivers (pixel samples that hit a surface).
    pub receivers: usize,
    /// Seconds of the shared primary pass.
    pub primary_s: f64,
    /// Runs per configuration.
    pub repeat: u32,
    /// The command line.
    pub command_line: String,
}

/// Everything `compare` measured.
#[derive(Clone, Debug)]
pub struct CompareResult {
    /// The analytic run first, then the sampled runs by strategy and sample count.
    pub runs: Vec<Run>,
    /// The reference.
    pub reference: ReferenceImage,
    /// Per light: triangles its buffer was built over, or None where the light has no
    /// occluder and its buffer was skipped.
    pub light_occluders: Vec<Option<usize>>,
    /// Scene and machine facts.
    pub env: Environment,
    /// The shared primary visibility.
    pub gbuffer: GBuffer,
}

/// Progress callback: stage name, units done so far in that stage, units in the stage.
pub type Progress<'a> = &'a (dyn Fn(&str, u64, u64) + Sync);

/// Renders `scene` once with analytic shadows and once per sample count and strategy with
/// sampled shadows, all over one shared primary pass, and measures each run's phase times
/// (medians of `opts.repeat`, after an untimed warm-up round) and its error against the
/// reference. `progress` is told of each stage's advance: "primary rays", "warm-up",
/// "timed runs" and, for a sampled reference, "reference".
///
/// The phases: the shared primary pass, the timed rounds (`timed_rounds`), the
/// reference image and its penumbra mask, then one [`Run`] per configuration, measured
/// against the reference.
pub fn compare(
    scene: &Scene,
    opts: &CompareOptions,
    progress: Progress<'_>,
) -> Result<CompareResult, ReportError> {
    if opts.repeat == 0 {
        return Err(ReportError::Options("repeat must be at least 1".into()));
    }
    if opts.samples.contains(&0) {
        return Err(ReportError::Options(
            "sample counts must be at least 1".into(),
        ));
    }
    let h = scene.camera.height as u64;
    let shared = Shared::new(scene, scene.render.spp, true, &|d| {
        progress("primary rays", d, h)
    })?;
    let (g, receivers, index) = (&shared.g, &shared.receivers, &shared.index);

    // Per light, the meshes that can shadow it (see `occluders_for`), for the report.
    let light_occluders = scene
        .lights
        .iter()
        .map(|l| {
            let o = crate::shadows::mounted::without_holders(occluders_for(scene, l, receivers), l);
            (!o.is_empty()).then(|| o.len())
        })
        .collect();
    let analytic = Method::Analytic {
        selection: opts.selection,
        opts: SelectionOptions::for_camera(scene, opts.cull, opts.grid),
    };
    let configs: Vec<(Sampling, u32)> = opts
        .strategies
        .iter()
        .flat_map(|&st| opts.samples.iter().map(move |&n| (st, n)))
        .collect();
    let rounds = timed_rounds(&shared, &analytic, &configs, opts.repeat, progress)?;
    let (a_result, a_frame) = rounds.analytic;
    let a_times = PhaseTimes::median(&rounds.analytic_times);

    // Reference.
    let (ref_frame, ref_result, ref_s, tol) = match opts.reference {
        Reference::Analytic => (a_frame.clone(), None, a_times.shadow_s, 1e-9),
        Reference::Sampled(n) => {
            progress("reference", 0, 1);
            let method = Method::Sampled {
                samples: n,
                sampling: Sampling::Stratified,
            };
            let (times, r, f) = timed_run(&shared, &method)?;
            progress("reference", 1, 1);
            (f, Some(r), times.shadow_s, 0.0)
        }
    };
    let penumbra = penumbra_mask(g, index, ref_result.as_ref().unwrap_or(&a_result), tol);
    let peak = ref_frame
        .pixels
        .iter()
        .flat_map(|p| p.iter())
        .fold(0f64, |m, &v| m.max(v as f64));

    let mut runs = Vec::new();
    let (a_err, a_pen) = errors(&a_frame, &ref_frame, &penumbra);
    runs.push(Run {
        method: "analytic",
        strategy: None,
        samples: None,
        sectors: matches!(opts.selection, Selection::Rob | Selection::Events)
            .then_some(scene.render.sectors),
        bands: matches!(opts.selection, Selection::Rob | Selection::Events)
            .then_some(scene.render.bands),
        times: a_times.clone(),
        rays: 0,
        error: a_err,
        psnr: psnr(peak, a_err.rmse),
        penumbra: a_pen,
        speedup: Some(1.0),
        stats: a_result.stats.clone(),
        frame: a_frame,
    });
    for (((strategy, n), reps), out) in configs
        .into_iter()
        .zip(rounds.sampled_times)
        .zip(rounds.sampled)
    {
        let Some((stats, f)) = out else { continue };
        let times = PhaseTimes::median(&reps);
        let (err, pen) = errors(&f, &ref_frame, &penumbra);
        runs.push(Run {
            method: "sampled",
            strategy: Some(strategy),
            samples: Some(n),
            sectors: None,
            bands: None,
            speedup: ratio(times.shadow_s, a_times.shadow_s),
            times,
            rays: stats.rays,
            error: err,
            psnr: psnr(peak, err.rmse),
            penumbra: pen,
            stats,
            frame: f,
        });
    }

    let env = environment(scene, &shared, opts);
    Ok(CompareResult {
        runs,
        reference: ReferenceImage {
            kind: opts.reference,
            frame: ref_frame,
            shadow_s: ref_s,
            penumbra,
        },
        light_occluders,
        env,
        gbuffer: shared.g,
    })
}

/// What the timed rounds measured: every round's phase times, and the first round's
/// outputs.
struct Rounds {
    /// The analytic pass's times, one per round.
    analytic_times: Vec<PhaseTimes>,
    /// The analytic pass's result and image, from the first round.
    analytic: (ShadowResult, Frame),
    /// Each sampled configuration's times, one per round.
    sampled_times: Vec<Vec<PhaseTimes>>,
    /// Each sampled configuration's statistics and image, from the first round.
    sampled: Vec<Option<(ShadowStats, Frame)>>,
}

/// The timed runs, in `repeat` rounds after one untimed warm-up round. Each round runs the
/// analytic pass once and then every sampled configuration once, so that a change in the
/// machine's load during the command hits all of them alike and the speedups, ratios
/// taken in one run, stay meaningful (docs/performance-log.md, "How to measure"). The
/// warm-up runs the analytic pass and the first sampled configuration, their results
/// discarded: the first runs in the process pay for the allocator's first large blocks
/// (and glibc's mmap threshold that grows once they are freed), cold caches and page
/// faults, which made the first sampled run (N = 1) slower than the second (N = 2) in
/// every plot.
fn timed_rounds(
    shared: &Shared,
    analytic: &Method,
    configs: &[(Sampling, u32)],
    repeat: u32,
    progress: Progress<'_>,
) -> Result<Rounds, ReportError> {
    let warm = 1 + configs.len().min(1) as u64;
    progress("warm-up", 0, warm);
    timed_run(shared, analytic)?;
    progress("warm-up", 1, warm);
    if let Some(&(sampling, samples)) = configs.first() {
        timed_run(shared, &Method::Sampled { samples, sampling })?;
        progress("warm-up", 2, warm);
    }
    let total = repeat as u64 * (1 + configs.len() as u64);
    let mut done = 0;
    let mut a_reps = Vec::new();
    let mut analytic_out = None;
    let mut s_reps: Vec<Vec<PhaseTimes>> = vec![Vec::new(); configs.len()];
    let mut s_out: Vec<Option<(ShadowStats, Frame)>> = vec![None; configs.len()];
    for _ in 0..repeat {
        progress("timed runs", done, total);
        let (times, result, frame) = timed_run(shared, analytic)?;
        a_reps.push(times);
        if analytic_out.is_none() {
            analytic_out = Some((result, frame));
        }
        done += 1;
        for (k, &(strategy, n)) in configs.iter().enumerate() {
            progress("timed runs", done, total);
            let method = Method::Sampled {
                samples: n,
                sampling: strategy,
            };
            let (times, r, f) = timed_run(shared, &method)?;
            s_reps[k].push(times);
            if s_out[k].is_none() {
                s_out[k] = Some((r.stats, f));
            }
            done += 1;
        }
    }
    progress("timed runs", total, total);
    let Some(analytic) = analytic_out else {
        return Err(ReportError::Options("repeat must be at least 1".into()));
    };
    Ok(Rounds {
        analytic_times: a_reps,
        analytic,
        sampled_times: s_reps,
        sampled: s_out,
    })
}

/// The machine, the scene and the primary pass, as the report states them.
fn environment(scene: &Scene, shared: &Shared, opts: &CompareOptions) -> Environment {
    let g = &shared.g;
    Environment {
        cpu: crate::machine::cpu_model(),
        cores: crate::machine::cores(),
        threads: rayon::current_num_threads(),
        triangles: scene.triangle_count(),
        lights: scene.lights.len(),
        width: g.width,
        height: g.height,
        spp: g.spp,
        receivers: shared.receivers.len(),
        primary_s: shared.primary_s,
        repeat: opts.repeat,
        command_line: opts.command_line.clone(),
    }
}

/// `a / b` where both are positive and finite.
fn ratio(a: f64, b: f64) -> Option<f64> {
    let r = a / b;
    (a > 0.0 && b > 0.0 && r.is_finite()).then_some(r)
}

/// PSNR in dB, None where undefined (zero error or black reference).
fn psnr(peak: f64, rmse: f64) -> Option<f64> {
    let v = 20.0 * (peak / rmse).log10();
    (peak > 0.0 && rmse > 0.0 && v.is_finite()).then_some(v)
}

/// Penumbra pixels of the reference: some hit sample and light with a visible fraction
/// strictly inside (tol, 1 - tol).
fn penumbra_mask(g: &GBuffer, index: &[u32], r: &ShadowResult, tol: f64) -> Vec<bool> {
    let spp = g.spp as usize;
    let nl = r.lights;
    let mut mask = vec![false; (g.width * g.height) as usize];
    for (ri, &si) in index.iter().enumerate() {
        let pen = (0..nl).any(|li| {
            let f = r.visible_fraction[ri * nl + li];
            f > tol && f < 1.0 - tol
        });
        if pen {
            mask[si as usize / spp] = true;
        }
    }
    mask
}

/// Errors of `img` against `reference`, over all pixels and over the masked ones (None
/// when the mask is empty).
fn errors(img: &Frame, reference: &Frame, mask: &[bool]) -> (ErrorStats, Option<ErrorStats>) {
    #[derive(Default)]
    struct Acc {
        n: u64,
        sq: f64,
        abs: f64,
        max: f64,
    }
    let (mut all, mut pen) = (Acc::default(), Acc::default());
    for ((p, q), &m) in img.pixels.iter().zip(&reference.pixels).zip(mask) {
        for c in 0..3 {
            let d = (p[c] as f64 - q[c] as f64).abs();
            for a in [Some(&mut all), m.then_some(&mut pen)]
                .into_iter()
                .flatten()
            {
                a.n += 1;
                a.sq += d * d;
                a.abs += d;
                a.max = a.max.max(d);
            }
        }
    }
    let fin = |a: &Acc| {
        (a.n > 0).then(|| ErrorStats {
            rmse: (a.sq / a.n as f64).sqrt(),
            mean_abs: a.abs / a.n as f64,
            max_abs: a.max,
        })
    };
    (fin(&all).unwrap_or_default(), fin(&pen))
}
