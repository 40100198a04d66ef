//! The paper's comparison (sections 3.2 and 3.4): the ray-oriented buffer against the light
//! buffer, the uniform 3D grid and their combination, measured on the same receivers.
//!
//! Work: the receivers of one primary pass (the scene's camera, one sample per pixel), every
//! light. Each method and resolution runs the renderer's own shadow pass over exactly those
//! receivers (lights streamed, `render::shadow_pass_with`), in one process, with the same
//! thread pool, timed by the one harness of `render::timing` (its module documents
//! `build_s`, `select_s`, `clip_s` and `shadow_s`). Medians over `repeat` rounds; each round
//! runs every method once, in turn, so that a drifting machine load hits all alike.
//!
//! Counters, per pixel (pixels of the image, hit or not, summed over lights, as the paper
//! counts them):
//!
//! - `tested`: candidates examined. The buffer: entries of the receiver's cell read with
//!   r_min < r_P. The conventional methods: the deduplicated candidate list they gather
//!   (for `combined`, the triangles common to both lists). Brute: every triangle.
//! - `selected`: candidates handed to the clipper. The buffer: entries that pass the five
//!   formulas. The conventional methods have no fine rejection after gathering, so
//!   `selected` = `tested` (the paper's Fig. 3.2 counts these as "candidate polygons").
//! - `intersecting`: candidates whose clip returned a hidden interval of positive length,
//!   i.e. that meet the receiver's light triangle (`QueryCounters::clipped`), counted until
//!   the light is fully hidden and the query stops.
//! - For `events` (the edge buffer, `rob::events`) the same columns count edges: entries
//!   read, edges that pass the five formulas, and edges that cross the light plane.
//!
//! Correctness on the fly: every row's irradiance is compared with the reference buffer's
//! (`max_abs_diff`, and `max_rel_diff` relative to the largest irradiance of the
//! reference); a row agrees when `max_rel_diff <= AGREE_TOL`.

use std::fmt::Write as _;

use crate::conventional::{check_grid, check_sectors, ResolutionError};
use crate::limits::{self, MAX_BUFFER_CELLS, MAX_SECTORS_OR_BANDS};
use crate::render::timing::{timed_run, PhaseTimes, Shared};
use crate::render::RenderError;
use crate::scene::Scene;
use crate::shadows::{Method, Selection, SelectionOptions};

/// The CSV header (the first eleven columns are the paper's measures and the ratio).
pub const CSV_HEADER: &str = "method,resolution,build_s,select_s,clip_s,shadow_s,tested_per_px,selected_per_px,intersecting_per_px,bytes,ratio_to_rob,max_abs_diff,max_rel_diff,agrees";

/// Largest irradiance difference, relative to the reference's largest irradiance, at which
/// two methods still agree. Every method clips with the same clipper family and subtracts
/// with the same interval code; they differ in the order of subtraction and in the
/// trapezium versus whole-triangle clip, so visible endpoints differ by rounding (the
/// tests bound them by 1e-9 in the light parameter, slivers included). An endpoint moved
/// by 1e-9 of the light changes E by at most 1e-9 of the light's largest contribution,
/// far below 1e-6; a selection that dropped a real occluder changes it by whole percent.
pub const AGREE_TOL: f64 = 1e-6;

/// One method at one resolution: the candidate selection and the options its resolution
/// lives in (`SelectionOptions::rob` sectors and bands, `grid`); culling and the points that
/// must lie outside a culled solid are the comparison's, the same for every run.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// The method.
    pub selection: Selection,
    /// Its resolution.
    pub opts: SelectionOptions,
}

impl Run {
    /// The buffer at `sectors` x `bands`.
    pub fn rob(sectors: u32, bands: u32) -> Run {
        let mut opts = SelectionOptions::default();
        (opts.rob.sectors, opts.rob.bands) = (sectors, bands);
        Run {
            selection: Selection::Rob,
            opts,
        }
    }

    /// The light buffer with `sectors`.
    pub fn light_buffer(sectors: u32) -> Run {
        let mut opts = SelectionOptions::default();
        opts.rob.sectors = sectors;
        Run {
            selection: Selection::LightBuffer,
            opts,
        }
    }

    /// The 3D grid with `g`^3 voxels.
    pub fn grid(g: u32) -> Run {
        Run {
            selection: Selection::Grid,
            opts: SelectionOptions {
                grid: g,
                ..Default::default()
            },
        }
    }

    /// The light buffer with `sectors` and the grid with `g`^3 voxels.
    pub fn combined(sectors: u32, g: u32) -> Run {
        let mut r = Run::light_buffer(sectors);
        r.selection = Selection::Combined;
        r.opts.grid = g;
        r
    }

    /// Every triangle, no structure.
    pub fn brute() -> Run {
        Run {
            selection: Selection::Brute,
            opts: SelectionOptions::default(),
        }
    }

    /// The resolution as the CSV writes it: `720x50`, `720`, `50^3`, `720+50^3`, `-`.
    pub fn label(&self) -> String {
        let (n, m, g) = (self.opts.rob.sectors, self.opts.rob.bands, self.opts.grid);
        match self.selection {
            Selection::Rob | Selection::Events => format!("{n}x{m}"),
            Selection::LightBuffer => format!("{n}"),
            Selection::Grid => format!("{g}^3"),
            Selection::Combined => format!("{n}+{g}^3"),
            Selection::Brute => "-".into(),
        }
    }

    /// Whether the method and its resolution are the same (culling aside).
    fn same(&self, o: &Run) -> bool {
        self.selection == o.selection && self.label() == o.label()
    }

    /// Checks the resolution against the limits the scene file and the structures accept
    /// (`limits`), before anything is allocated.
    fn check(&self) -> Result<(), StatsError> {
        let (n, m, g) = (self.opts.rob.sectors, self.opts.rob.bands, self.opts.grid);
        let bad = |what: String| Err(StatsError::Spec(what));
        match self.selection {
            Selection::Rob | Selection::Events => {
                if limits::count(n, MAX_SECTORS_OR_BANDS).is_err()
                    || limits::count(m, MAX_SECTORS_OR_BANDS).is_err()
                {
                    return bad(format!(
                        "rob {}: sectors and bands must be 1..={MAX_SECTORS_OR_BANDS}",
                        self.label()
                    ));
                }
                if limits::cells(n, m).is_err() {
                    return bad(format!(
                        "rob {}: more than {MAX_BUFFER_CELLS} cells",
                        self.label()
                    ));
                }
                Ok(())
            }
            // The structures' own checks, run before the primary pass rather than at the build.
            Selection::LightBuffer => check_sectors(n).map(drop).map_err(Into::into),
            Selection::Grid => check_grid(g).map(drop).map_err(Into::into),
            Selection::Combined => check_sectors(n)
                .and_then(|_| check_grid(g))
                .map(drop)
                .map_err(Into::into),
            Selection::Brute => Ok(()),
        }
    }
}

/// What can go wrong in a comparison.
#[derive(Debug, thiserror::Error)]
pub enum StatsError {
    /// A `--resolutions` or `--methods` value that does not parse.
    #[error("{0}")]
    Spec(String),
    /// A structure's resolution out of range.
    #[error(transparent)]
    Resolution(#[from] ResolutionError),
    /// Embree or the shadow pass failed.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// The scene has no light or nothing to shadow.
    #[error("the scene has {0}: nothing to compare")]
    Empty(&'static str),
}

/// The default sweep of a method, like the paper's figures: sectors 90 to 1440, bands 10 to
/// 100, grids 10^3 to 100^3.
pub fn default_sweep(a: Selection) -> Vec<Run> {
    match a {
        Selection::Rob => [(90, 10), (360, 25), (720, 50), (1440, 100)]
            .map(|(n, m)| Run::rob(n, m))
            .to_vec(),
        Selection::LightBuffer => [90, 360, 720, 1440, 2880].map(Run::light_buffer).to_vec(),
        Selection::Grid => [10, 25, 50, 100].map(Run::grid).to_vec(),
        Selection::Combined => [(360, 25), (720, 50), (1440, 100)]
            .map(|(n, g)| Run::combined(n, g))
            .to_vec(),
        Selection::Brute => vec![Run::brute()],
        Selection::Events => default_sweep(Selection::Rob)
            .into_iter()
            .map(|r| Run {
                selection: Selection::Events,
                ..r
            })
            .collect(),
    }
}

/// The methods run when none are named (brute is left out: on the sample scenes it costs
/// minutes; name it to include it).
pub const DEFAULT_METHODS: [Selection; 4] = [
    Selection::Rob,
    Selection::LightBuffer,
    Selection::Grid,
    Selection::Combined,
];

fn count(s: &str, what: &str) -> Result<u32, StatsError> {
    s.trim()
        .parse::<u32>()
        .ok()
        .filter(|&v| v >= 1)
        .ok_or_else(|| StatsError::Spec(format!("`{s}`: expected a whole number >= 1 ({what})")))
}

fn grid_count(s: &str) -> Result<u32, StatsError> {
    count(s.trim().strip_suffix("^3").unwrap_or(s), "voxels per axis")
}

fn parse_one(a: Selection, s: &str) -> Result<Run, StatsError> {
    let s = s.trim();
    Ok(match a {
        Selection::Rob => {
            let (n, m) = s.split_once('x').ok_or_else(|| {
                StatsError::Spec(format!("rob resolution `{s}`: expected SECTORSxBANDS"))
            })?;
            Run::rob(count(n, "sectors")?, count(m, "bands")?)
        }
        Selection::Events => Run {
            selection: Selection::Events,
            ..parse_one(Selection::Rob, s)?
        },
        Selection::LightBuffer => Run::light_buffer(count(s, "sectors")?),
        Selection::Grid => Run::grid(grid_count(s)?),
        Selection::Combined => {
            let (n, g) = s.split_once('+').ok_or_else(|| {
                StatsError::Spec(format!("combined resolution `{s}`: expected SECTORS+G"))
            })?;
            Run::combined(count(n, "sectors")?, grid_count(g)?)
        }
        Selection::Brute => {
            if !s.is_empty() && s != "-" {
                return Err(StatsError::Spec(format!(
                    "brute resolution `{s}`: brute has none (write `brute` or `brute:-`)"
                )));
            }
            Run::brute()
        }
    })
}

/// Parses a `--resolutions` spec: `METHOD:RES,RES;METHOD:RES...`, where a rob resolution
/// is `SECTORSxBANDS`, a lightbuffer one `SECTORS`, a grid one `G` or `G^3`, a combined one
/// `SECTORS+G` (or `SECTORS+G^3`), and brute has none (`brute`). Example:
/// `rob:90x10,720x50;grid:10,50;lightbuffer:720;combined:720+50`.
pub fn parse_resolutions(s: &str) -> Result<Vec<(Selection, Vec<Run>)>, StatsError> {
    let mut out: Vec<(Selection, Vec<Run>)> = Vec::new();
    for part in s.split(';').map(str::trim).filter(|p| !p.is_empty()) {
        let (m, list) = part.split_once(':').unwrap_or((part, ""));
        let a: Selection = m.trim().parse().map_err(StatsError::Spec)?;
        let res = if a == Selection::Brute {
            vec![parse_one(a, list)?]
        } else {
            if list.trim().is_empty() {
                return Err(StatsError::Spec(format!(
                    "`{part}`: expected {m}:RES[,RES...]"
                )));
            }
            list.split(',')
                .map(|r| parse_one(a, r))
                .collect::<Result<Vec<_>, _>>()?
        };
        match out.iter_mut().find(|(b, _)| *b == a) {
            Some((_, v)) => v.extend(res),
            None => out.push((a, res)),
        }
    }
    if out.is_empty() {
        return Err(StatsError::Spec(
            "--resolutions: expected METHOD:RES[,RES...][;METHOD:...]".into(),
        ));
    }
    Ok(out)
}

/// The runs of a comparison: for each method of `methods` (or, when None, those named in
/// `spec`, or else `DEFAULT_METHODS`), its resolutions from `spec` or its default sweep.
/// A rob resolution is always included (the reference), the scene's `rob_default` when no
/// other is asked for.
pub fn plan(
    methods: Option<&[Selection]>,
    spec: Option<&[(Selection, Vec<Run>)]>,
    rob_default: Run,
) -> Vec<Run> {
    let mut methods: Vec<Selection> = match (methods, spec) {
        (Some(m), _) => m.to_vec(),
        (None, Some(s)) => s.iter().map(|(a, _)| *a).collect(),
        (None, None) => DEFAULT_METHODS.to_vec(),
    };
    if !methods.contains(&Selection::Rob) {
        methods.insert(0, Selection::Rob);
    }
    let mut out: Vec<Run> = Vec::new();
    for a in methods {
        let given = spec.and_then(|s| s.iter().find(|(b, _)| *b == a).map(|(_, v)| v.clone()));
        let list = match given {
            Some(v) => v,
            None if a == Selection::Rob && spec.is_some() => vec![rob_default.clone()],
            None => default_sweep(a),
        };
        for r in list {
            if !out.iter().any(|o| o.same(&r)) {
                out.push(r);
            }
        }
    }
    out
}

/// Options of a comparison.
#[derive(Clone, Debug)]
pub struct StatsOptions {
    /// The runs, in report order.
    pub runs: Vec<Run>,
    /// Timed repetitions of each run (medians reported), >= 1.
    pub repeat: usize,
    /// Back-face culling of closed meshes in the buffer, where valid (the conventional
    /// methods never cull).
    pub cull: bool,
}

/// One row of the report.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The method.
    pub selection: Selection,
    /// Its resolution (`label`).
    pub resolution: String,
    /// Median build time of all lights' structures, seconds.
    pub build_s: f64,
    /// Median candidate-selection pass, seconds.
    pub select_s: f64,
    /// Median clipping time (`render::timing`), seconds.
    pub clip_s: f64,
    /// Median shadowed-image time (`render::timing`), seconds.
    pub shadow_s: f64,
    /// Candidates examined per pixel.
    pub tested_per_px: f64,
    /// Candidates surviving selection per pixel.
    pub selected_per_px: f64,
    /// Candidates meeting the light triangle per pixel.
    pub intersecting_per_px: f64,
    /// Bytes held by the structures of all lights (0 for brute, which holds none).
    pub bytes: usize,
    /// `shadow_s` over the reference buffer's.
    pub ratio_to_rob: f64,
    /// Largest |E - E_ref| over receivers and lights.
    pub max_abs_diff: f64,
    /// `max_abs_diff` over the reference's largest E.
    pub max_rel_diff: f64,
}

impl Row {
    /// Whether the irradiance agrees with the reference (see `AGREE_TOL`).
    pub fn agrees(&self) -> bool {
        self.max_rel_diff <= AGREE_TOL
    }

    /// The resolution as the CSV writes it.
    pub fn label(&self) -> &str {
        &self.resolution
    }
}

/// A finished comparison.
#[derive(Clone, Debug)]
pub struct Report {
    /// Rows in run order.
    pub rows: Vec<Row>,
    /// Index of the reference row: the buffer at its fastest `shadow_s`.
    pub reference: usize,
    /// Image size.
    pub width: u32,
    /// Image size.
    pub height: u32,
    /// Receivers (pixels whose primary ray hit a surface).
    pub receivers: usize,
    /// Lights.
    pub lights: usize,
    /// Scene triangles.
    pub triangles: usize,
    /// Worker threads.
    pub threads: usize,
    /// CPU model.
    pub cpu: String,
    /// Repetitions.
    pub repeat: usize,
}

/// Runs the comparison over a shared primary pass (`pixels` of the image are the
/// denominator of the per-pixel counters); returns the rows and the reference row.
pub fn measure(shared: &Shared, opts: &StatsOptions) -> Result<(Vec<Row>, usize), StatsError> {
    let scene = shared.scene;
    if scene.lights.is_empty() {
        return Err(StatsError::Empty("no light"));
    }
    if scene.triangle_count() == 0 {
        return Err(StatsError::Empty("no triangle"));
    }
    for r in &opts.runs {
        r.check()?;
    }
    let base = SelectionOptions::for_camera(scene, opts.cull, SelectionOptions::default().grid);
    let methods: Vec<Method> = opts
        .runs
        .iter()
        .map(|r| {
            let mut o = base.clone();
            (o.rob.sectors, o.rob.bands, o.grid) =
                (r.opts.rob.sectors, r.opts.rob.bands, r.opts.grid);
            // The paper's comparison: one structure a light, as the paper builds them.
            o.light_rows = false;
            Method::Analytic {
                selection: r.selection,
                opts: o,
            }
        })
        .collect();
    let repeat = opts.repeat.max(1);
    let px = (shared.g.width as usize * shared.g.height as usize).max(1) as f64;
    // Rounds of every run in turn, rather than all repeats of one run and then the next:
    // on a shared machine the load drifts, and interleaving gives every method the same
    // conditions instead of favouring whichever runs in a quiet spell.
    let mut times: Vec<Vec<PhaseTimes>> = vec![Vec::new(); methods.len()];
    let mut results = Vec::with_capacity(methods.len());
    for round in 0..repeat {
        for (ri, m) in methods.iter().enumerate() {
            let (t, r, _) = timed_run(shared, m)?;
            times[ri].push(t);
            // Counters and irradiance do not depend on the round (nor on the thread
            // count): keep the first round's.
            if round == 0 {
                let bytes: usize = r
                    .stats
                    .builds
                    .iter()
                    .flatten()
                    .filter(|b| b.shared_with.is_none())
                    .map(|b| b.bytes)
                    .sum();
                results.push((r.irradiance, r.stats.counters, bytes));
            }
        }
    }
    let mut rows = Vec::new();
    let mut irr: Vec<Vec<f64>> = Vec::new();
    for ((run, (e, c, bytes)), reps) in opts.runs.iter().zip(results).zip(times) {
        let t = PhaseTimes::median(&reps);
        let selected_per_px = match run.selection {
            Selection::Rob | Selection::Events => c.passed as f64 / px,
            _ => c.tested as f64 / px,
        };
        rows.push(Row {
            selection: run.selection,
            resolution: run.label(),
            build_s: t.build_s.unwrap_or(0.0),
            select_s: t.select_s.unwrap_or(0.0),
            clip_s: t.clip_s.unwrap_or(0.0),
            shadow_s: t.shadow_s,
            tested_per_px: c.tested as f64 / px,
            selected_per_px,
            intersecting_per_px: c.clipped as f64 / px,
            bytes,
            ratio_to_rob: f64::NAN,
            max_abs_diff: f64::NAN,
            max_rel_diff: f64::NAN,
        });
        irr.push(e);
    }
    // The reference: the buffer at its fastest total shadow time.
    let reference = rows
        .iter()
        .enumerate()
        .filter(|(_, r)| r.selection == Selection::Rob)
        .min_by(|a, b| a.1.shadow_s.total_cmp(&b.1.shadow_s))
        .map(|(i, _)| i)
        .ok_or_else(|| StatsError::Spec("no rob resolution to compare against".into()))?;
    let e_ref = &irr[reference];
    let e_max = e_ref.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
    let t_ref = rows[reference].shadow_s;
    for (row, e) in rows.iter_mut().zip(&irr) {
        let d = e
            .iter()
            .zip(e_ref)
            .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
        row.max_abs_diff = d;
        row.max_rel_diff = if e_max > 0.0 { d / e_max } else { d };
        row.ratio_to_rob = row.shadow_s / t_ref;
    }
    Ok((rows, reference))
}

/// One primary pass (the scene's camera, one sample per pixel), then `measure`.
pub fn run(scene: &Scene, opts: &StatsOptions) -> Result<Report, StatsError> {
    // Refuse bad resolutions before the primary pass, not after it.
    for r in &opts.runs {
        r.check()?;
    }
    // Every run is analytic: no shadow rays, so no lamp-free Embree scene.
    let shared = Shared::new(scene, 1, false, &|_| {})?;
    let (rows, reference) = measure(&shared, opts)?;
    let g = &shared.g;
    Ok(Report {
        rows,
        reference,
        width: g.width,
        height: g.height,
        receivers: shared.receivers.len(),
        lights: scene.lights.len(),
        triangles: scene.triangle_count(),
        threads: rayon::current_num_threads(),
        cpu: crate::machine::cpu_model(),
        repeat: opts.repeat.max(1),
    })
}

impl Report {
    /// A description of the run: image, receivers, machine, threads.
    pub fn header(&self) -> String {
        format!(
            "{}x{} pixels, {} receivers, {} light(s), {} triangles; {} thread(s) on {}; median of {}",
            self.width,
            self.height,
            self.receivers,
            self.lights,
            self.triangles,
            self.threads,
            self.cpu,
            self.repeat
        )
    }

    /// The rows as CSV, `CSV_HEADER` first.
    pub fn csv(&self) -> String {
        let mut w = ::csv::Writer::from_writer(Vec::new());
        let mut rows = vec![CSV_HEADER.split(',').map(String::from).collect::<Vec<_>>()];
        for r in &self.rows {
            rows.push(vec![
                r.selection.name().to_string(),
                r.label().to_string(),
                format!("{:.6}", r.build_s),
                format!("{:.6}", r.select_s),
                format!("{:.6}", r.clip_s),
                format!("{:.6}", r.shadow_s),
                format!("{:.4}", r.tested_per_px),
                format!("{:.4}", r.selected_per_px),
                format!("{:.4}", r.intersecting_per_px),
                r.bytes.to_string(),
                format!("{:.4}", r.ratio_to_rob),
                format!("{:e}", r.max_abs_diff),
                format!("{:e}", r.max_rel_diff),
                r.agrees().to_string(),
            ]);
        }
        for row in rows {
            // Writing into a Vec cannot fail.
            let _ = w.write_record(&row);
        }
        w.into_inner()
            .ok()
            .and_then(|b| String::from_utf8(b).ok())
            .unwrap_or_default()
    }

    /// A fixed-width table, the run's description above it and the best of each method
    /// below it.
    pub fn table(&self) -> String {
        let mut s = format!("# {}\n", self.header());
        let _ = writeln!(
            s,
            "{:<12} {:>11} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8} {:>9}",
            "method",
            "resolution",
            "build_s",
            "select_s",
            "clip_s",
            "shadow_s",
            "tested/px",
            "select/px",
            "inters/px",
            "MiB",
            "x rob",
            "max_rel_E"
        );
        for (i, r) in self.rows.iter().enumerate() {
            let _ = writeln!(
                s,
                "{:<12} {:>11} {:>9.3} {:>9.3} {:>9.3} {:>9.3} {:>9.2} {:>9.2} {:>9.3} {:>9.2} {:>8.2} {:>9.1e}{}{}",
                r.selection.name(),
                r.label(),
                r.build_s,
                r.select_s,
                r.clip_s,
                r.shadow_s,
                r.tested_per_px,
                r.selected_per_px,
                r.intersecting_per_px,
                r.bytes as f64 / (1 << 20) as f64,
                r.ratio_to_rob,
                r.max_rel_diff,
                if r.agrees() { "" } else { "  DISAGREES" },
                if i == self.reference { "  (reference)" } else { "" }
            );
        }
        for a in [
            Selection::LightBuffer,
            Selection::Grid,
            Selection::Combined,
            Selection::Brute,
        ] {
            if let Some(b) = self.best(a) {
                let _ = writeln!(
                    s,
                    "best {:<11} {:>11}: {:.3} s, {:.2}x the buffer's {:.3} s",
                    a.name(),
                    b.label(),
                    b.shadow_s,
                    b.ratio_to_rob,
                    self.rows[self.reference].shadow_s
                );
            }
        }
        s
    }

    /// The fastest row (total shadow time) of method `a`.
    pub fn best(&self, a: Selection) -> Option<&Row> {
        self.rows
            .iter()
            .filter(|r| r.selection == a)
            .min_by(|x, y| x.shadow_s.total_cmp(&y.shadow_s))
    }

    /// Whether every row agrees with the reference.
    pub fn all_agree(&self) -> bool {
        self.rows.iter().all(Row::agrees)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_resolutions() {
        let v = parse_resolutions(
            "rob:90x10,720x50;grid:10,50^3;lightbuffer:720;combined:720+50;brute",
        )
        .unwrap();
        assert_eq!(v.len(), 5);
        assert_eq!(v[0].1, vec![Run::rob(90, 10), Run::rob(720, 50)]);
        assert_eq!(v[1].1, vec![Run::grid(10), Run::grid(50)]);
        assert_eq!(v[3].1, vec![Run::combined(720, 50)]);
        assert_eq!(v[4].1, vec![Run::brute()]);
        assert_eq!(v[3].1[0].label(), "720+50^3");
        for bad in [
            "rob:90",
            "grid:0",
            "foo:1",
            "lightbuffer:",
            "combined:720",
            "rob:ax5",
            "",
        ] {
            assert!(parse_resolutions(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn plan_always_has_a_rob() {
        let def = Run::rob(720, 50);
        let spec = parse_resolutions("grid:10").unwrap();
        let p = plan(None, Some(&spec), def.clone());
        assert_eq!(p, vec![def.clone(), Run::grid(10)]);
        let p = plan(Some(&[Selection::Grid]), None, def);
        assert_eq!(p[0].selection, Selection::Rob);
        assert!(p.iter().filter(|r| r.selection == Selection::Grid).count() >= 3);
        assert!(Run::rob(65536, 65536).check().is_err());
        assert!(Run::grid(513).check().is_err());
        assert!(Run::combined(360, 513).check().is_err());
        assert!(Run::combined(360, 50).check().is_ok());
    }

    #[test]
    fn median_of_even_and_odd() {
        use crate::render::timing::median;
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0]), 2.5);
    }
}
