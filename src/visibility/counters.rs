//! What a shadow method reports: the per-query counters, summed over receivers, and the
//! statistics of building its candidate-selection structure. Every `VisibleSet` fills the
//! same types, so that the reports compare methods field by field; a field a method has no
//! use for stays 0.

/// What building a candidate-selection structure took. The ray-oriented buffer fills every
/// field; the conventional methods and the brute-force reference fill those that apply to
/// them (triangles, edge-on, entries, cells, bytes, build time).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BuildStats {
    /// Triangles offered.
    pub triangles: usize,
    /// Triangles removed by back-face culling.
    pub culled: usize,
    /// Triangles edge-on to the light (no shadow by convention).
    pub edge_on: usize,
    /// Trapezia and triangles after the cut at vertex angles and theta = 0 (the buffer).
    pub pieces: usize,
    /// Spans (pieces restricted to one sector) stored; a build filtered by receivers keeps
    /// only those some receiver can read (the buffer).
    pub spans: usize,
    /// Entries stored over all cells (for the buffer, a span in each band it may reach;
    /// for a conventional method, a triangle in each list that holds it).
    pub entries: usize,
    /// Entries the wedge filter left out (`rob::events`: in a cell, an edge that is a
    /// silhouette from none of the cell's receivers); 0 for other structures.
    pub thinned: usize,
    /// Edges left out before the scan because no point of the light sees them as a
    /// silhouette (`rob::events`: two faces whose planes keep fixed, opposite sides over
    /// the whole light); 0 for other structures.
    pub unseen: usize,
    /// Cells with at least one entry.
    pub cells_filled: usize,
    /// Bytes held by the structure (cells, entries, pieces); for a buffer laid out a range
    /// of sectors at a time, the most held at once (the plan and its largest range).
    pub bytes: usize,
    /// Sector ranges the buffer's cells were laid out in, one after the other (1: all at
    /// once; 0: no cells laid out).
    pub groups: usize,
    /// Wall time of the build, seconds.
    pub build_s: f64,
    /// Named parts of `build_s`, in the order they ran (seconds): what the build timed
    /// phase by phase (the buffers: gathering the occluders, culling, the edges, the
    /// receiver filter, the scan, the cells' layout); the rest of `build_s` is
    /// bookkeeping between them. Empty for a structure that times only its whole build.
    pub phases: Vec<(&'static str, f64)>,
    /// Where a row of collinear lights shares one structure (`shadows::groups`): for every
    /// light of the row but the first, the index of the first, whose statistics these are
    /// (counted once, there); None for a light with a structure of its own.
    pub shared_with: Option<usize>,
}

/// Per-query counters, summed over receivers by the caller.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct QueryCounters {
    /// Receivers queried.
    pub receivers: u64,
    /// Candidates read: for the buffer, span entries with r_min < r_P, sixteen at a time,
    /// up to the block in which the light became fully hidden; for the other methods, the
    /// triangles their selection gathered.
    pub tested: u64,
    /// Candidates that passed the selection's finest test and went on to the clip: for the
    /// buffer, the five formulas; for the whole-triangle clippers, which have no finer
    /// rejection, the clip itself (so passed = clipped).
    pub passed: u64,
    /// Candidates whose projection actually hid part of the still visible light.
    pub hid: u64,
    /// Candidates whose clip returned a hidden interval of positive length: the candidate
    /// meets the receiver's light triangle (the paper's "actually intersected the light
    /// triangle"), whether or not that part of the light was still visible. Counted up to
    /// the point where the light is fully hidden and the query stops.
    pub clipped: u64,
    /// Silhouette events (`rob::events`): edges whose faces' steps do not cancel, met inside
    /// the light triangle, and faces the light pierces there.
    pub events: u64,
    /// Occlusion rays the events method cast (one per receiver whose light is not wholly
    /// below its horizon, one more for its self-check where the light has two levels).
    pub rays: u64,
    /// Receivers the events method handed to the exact triangle path: a degenerate
    /// configuration (an edge on the light, a face seen edge-on) or a failed self-check.
    pub fallbacks: u64,
}

impl std::ops::AddAssign for QueryCounters {
    fn add_assign(&mut self, o: Self) {
        self.receivers += o.receivers;
        self.tested += o.tested;
        self.passed += o.passed;
        self.hid += o.hid;
        self.clipped += o.clipped;
        self.events += o.events;
        self.rays += o.rays;
        self.fallbacks += o.fallbacks;
    }
}

/// A build's phases timed one after another, for `BuildStats::phases`.
#[derive(Debug)]
pub struct Laps {
    at: std::time::Instant,
    phases: Vec<(&'static str, f64)>,
}

impl Laps {
    /// Starts the first phase now.
    pub fn start() -> Laps {
        Laps {
            at: std::time::Instant::now(),
            phases: Vec::new(),
        }
    }

    /// Ends the running phase as `name` and starts the next.
    pub fn lap(&mut self, name: &'static str) {
        let now = std::time::Instant::now();
        self.phases.push((name, (now - self.at).as_secs_f64()));
        self.at = now;
    }

    /// The phases ended so far.
    pub fn phases(self) -> Vec<(&'static str, f64)> {
        self.phases
    }
}
