//! `penumbra._native`: the Python face of the penumbra library (pyo3 + numpy). The Python
//! package `penumbra` (python/penumbra/__init__.py) re-exports it with typed wrappers;
//! docs/python.md documents both.
//!
//! Every call that does real work (loading, building, rendering, probing, comparing) runs
//! in a worker thread while the calling thread waits without the GIL, waking every few
//! milliseconds to check for signals (Ctrl-C) and to report progress: a render is stopped
//! through its cancel flag ([`penumbra::render::RenderOptions::cancel`]) and the call
//! raises `KeyboardInterrupt`; the other calls run to their end first.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyException, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use penumbra::lab::report::{self, Cell, CompareOptions, Reference};
use penumbra::light::Emission;
use penumbra::probe::{no_neg_zero, ProbeError, ProbeOptions, ProbePoint};
use penumbra::render::{self, RenderError, RenderOptions};
use penumbra::scene::overrides::Overrides;
use penumbra::scene::{Sampling, ShadowMode};
use penumbra::{limits, Method, SelectionOptions};

pyo3::create_exception!(
    penumbra,
    PenumbraError,
    PyException,
    "An error of the penumbra library. `file`, `line` and `column` say where in a scene \
     or points file the fault is, when the error has a place (else None)."
);
pyo3::create_exception!(
    penumbra,
    SceneError,
    PenumbraError,
    "A scene (file or built in code) was refused; `file`, `line`, `column` and `context` \
     (`light 2`, `mesh 1`, ...) say where."
);

/// The exception of a library error, with its file, line, column and context where known.
fn py_err(py: Python<'_>, e: impl Into<penumbra::Error>) -> PyErr {
    let e: penumbra::Error = e.into();
    let mut file: Option<PathBuf> = None;
    let (mut line, mut column, mut context) = (None, None, None);
    let scene = matches!(e, penumbra::Error::Scene(_));
    match &e {
        penumbra::Error::Scene(s) => {
            file = Some(s.file.clone());
            line = s.location.map(|l| l.line);
            column = s.location.map(|l| l.column);
            context = s.context.clone();
        }
        penumbra::Error::Probe(ProbeError::Parse { path, line: l, .. }) => {
            file = Some(path.clone());
            line = Some(*l);
        }
        penumbra::Error::Probe(ProbeError::Io { path, .. }) => file = Some(path.clone()),
        _ => {}
    }
    let err = if scene {
        SceneError::new_err(e.to_string())
    } else {
        PenumbraError::new_err(e.to_string())
    };
    let v = err.value(py);
    let file = file.map(|f| f.to_string_lossy().into_owned());
    // Setting attributes on a fresh exception instance cannot fail short of memory.
    let _ = v.setattr("file", file);
    let _ = v.setattr("line", line);
    let _ = v.setattr("column", column);
    let _ = v.setattr("context", context);
    err
}

/// What a worker reports: the stage (in words), units done, units in the stage.
type Progress = Mutex<Option<(String, u64, u64)>>;

/// Runs `job` on a worker thread (inside a pool of `threads` threads when given) while
/// this thread waits without the GIL; every 20 ms it takes the GIL to check for signals
/// and to call `progress(stage, done, total)` when the worker's progress moved. On a
/// signal's exception (Ctrl-C: `KeyboardInterrupt`), `cancel` is set, the worker is waited
/// for and the exception raised.
fn run_detached<T, F>(
    py: Python<'_>,
    threads: Option<usize>,
    progress: Option<&Bound<'_, PyAny>>,
    job: F,
) -> PyResult<T>
where
    T: Send,
    F: FnOnce(&AtomicBool, &Progress) -> T + Send,
{
    let pool = match threads {
        None => None,
        Some(n) if (1..=limits::MAX_THREADS).contains(&n) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| PenumbraError::new_err(format!("cannot start {n} threads: {e}")))?,
        ),
        Some(n) => {
            return Err(PyValueError::new_err(format!(
                "threads = {n}: expected a count from 1 to {} (or None: all cores)",
                limits::MAX_THREADS
            )))
        }
    };
    let cancel = AtomicBool::new(false);
    let done = AtomicBool::new(false);
    let state: Progress = Mutex::new(None);
    let mut shown: Option<(String, u64, u64)> = None;
    std::thread::scope(|s| {
        let worker = s.spawn(|| {
            let run = || job(&cancel, &state);
            let out = match &pool {
                Some(p) => p.install(run),
                None => run(),
            };
            done.store(true, Ordering::Release);
            out
        });
        let wait = |ms: u64| {
            let step = Duration::from_millis(2);
            for _ in 0..ms / 2 {
                if done.load(Ordering::Acquire) {
                    return;
                }
                std::thread::sleep(step);
            }
        };
        let mut raised = None;
        while !done.load(Ordering::Acquire) {
            py.detach(|| wait(20));
            if let Err(e) = py.check_signals() {
                cancel.store(true, Ordering::Relaxed);
                raised = Some(e);
                break;
            }
            if let Some(cb) = progress {
                let now = state.lock().ok().and_then(|g| g.clone());
                if now.is_some() && now != shown {
                    if let Some((stage, d, t)) = &now {
                        if let Err(e) = cb.call1((stage.as_str(), *d, *t)) {
                            cancel.store(true, Ordering::Relaxed);
                            raised = Some(e);
                            break;
                        }
                    }
                    shown = now;
                }
            }
        }
        // Stopped or finished: wait for the worker without the GIL.
        py.detach(|| {
            while !done.load(Ordering::Acquire) {
                wait(20);
            }
        });
        let out = worker
            .join()
            .map_err(|_| PyRuntimeError::new_err("penumbra: the worker thread panicked"));
        match raised {
            Some(e) => Err(e),
            None => out,
        }
    })
}

/// A validated scene: loaded from a file (`load`) or built in code (`Builder.build`).
#[pyclass(frozen, module = "penumbra._native")]
struct Scene {
    inner: Arc<penumbra::Scene>,
}

#[pymethods]
impl Scene {
    /// Image width in pixels.
    #[getter]
    fn width(&self) -> u32 {
        self.inner.camera.width
    }

    /// Image height in pixels.
    #[getter]
    fn height(&self) -> u32 {
        self.inner.camera.height
    }

    /// Number of lights.
    #[getter]
    fn lights(&self) -> usize {
        self.inner.lights.len()
    }

    /// Number of triangles, over all meshes (after welding and degenerate triangles).
    #[getter]
    fn triangles(&self) -> usize {
        self.inner.triangle_count()
    }

    /// The scene's own shadow method: "analytic", "sampled" or "none".
    #[getter]
    fn shadows(&self) -> &'static str {
        self.inner.render.shadows.name()
    }

    fn __repr__(&self) -> String {
        format!(
            "<penumbra.Scene {}x{}, {} lights, {} triangles, {} shadows>",
            self.width(),
            self.height(),
            self.lights(),
            self.triangles(),
            self.shadows()
        )
    }
}

/// Loads a TOML scene file (README, "Scene files").
#[pyfunction]
fn load(py: Python<'_>, path: PathBuf) -> PyResult<Scene> {
    let r = run_detached(py, None, None, |_, _| penumbra::load(&path))?;
    let scene = r.map_err(|e| py_err(py, e))?;
    Ok(Scene {
        inner: Arc::new(scene),
    })
}

/// Three finite numbers.
type V3 = [f64; 3];

/// The rows of an (N, K) float64 array.
fn rows<const K: usize>(a: &PyReadonlyArray2<'_, f64>, what: &str) -> PyResult<Vec<[f64; K]>> {
    let shape = a.shape();
    if shape[1] != K {
        return Err(PyValueError::new_err(format!(
            "{what}: shape ({}, {}): expected (N, {K})",
            shape[0], shape[1]
        )));
    }
    let v = a.as_array();
    Ok(v.rows()
        .into_iter()
        .map(|r| std::array::from_fn(|k| r[k]))
        .collect())
}

fn parse_shadows(s: &str) -> PyResult<ShadowMode> {
    ShadowMode::ALL
        .into_iter()
        .find(|m| m.name() == s)
        .ok_or_else(|| {
            PyValueError::new_err(format!(
                "shadows = {s:?}: expected \"analytic\", \"sampled\" or \"none\""
            ))
        })
}

fn parse_sampling(s: &str) -> PyResult<Sampling> {
    Sampling::ALL
        .into_iter()
        .find(|m| m.name() == s)
        .ok_or_else(|| {
            PyValueError::new_err(format!(
                "sampling = {s:?}: expected \"stratified\", \"regular\" or \"random\""
            ))
        })
}

/// A scene made in code, validated by `build` exactly as a scene file is
/// (`penumbra::SceneBuilder`): the camera first, then lights and meshes.
#[pyclass(module = "penumbra._native")]
struct Builder {
    inner: Option<penumbra::SceneBuilder>,
}

impl Builder {
    fn with(
        &mut self,
        f: impl FnOnce(penumbra::SceneBuilder) -> penumbra::SceneBuilder,
    ) -> PyResult<()> {
        let b = self
            .inner
            .take()
            .ok_or_else(|| PyRuntimeError::new_err("this Builder was already built"))?;
        self.inner = Some(f(b));
        Ok(())
    }
}

#[pymethods]
impl Builder {
    /// A camera at `eye` looking at `look_at`, `width` x `height` pixels, `up` (default
    /// +z) and a vertical field of view `fov_deg` (default 40).
    #[new]
    #[pyo3(signature = (eye, look_at, width, height, up=None, fov_deg=None))]
    fn new(
        eye: V3,
        look_at: V3,
        width: u32,
        height: u32,
        up: Option<V3>,
        fov_deg: Option<f64>,
    ) -> Builder {
        let mut b = penumbra::SceneBuilder::new(eye, look_at, width, height);
        if let Some(u) = up {
            b = b.up(u);
        }
        if let Some(f) = fov_deg {
            b = b.fov_deg(f);
        }
        Builder { inner: Some(b) }
    }

    /// A linear light from `a` to `b`: intensity I0 per unit length, linear RGB colour,
    /// emission "isotropic" or "tube", lamp radius (0: not drawn).
    #[pyo3(signature = (a, b, intensity=1.0, color=None, emission=None, radius=None))]
    fn light(
        &mut self,
        a: V3,
        b: V3,
        intensity: f64,
        color: Option<V3>,
        emission: Option<&str>,
        radius: Option<f64>,
    ) -> PyResult<()> {
        let emission = match emission {
            None => None,
            Some("isotropic") => Some(Emission::Isotropic),
            Some("tube") => Some(Emission::Tube),
            Some(e) => {
                return Err(PyValueError::new_err(format!(
                    "emission = {e:?}: expected \"isotropic\" or \"tube\""
                )))
            }
        };
        self.with(|mut s| {
            s = s.light(a, b, intensity);
            if let Some(c) = color {
                s = s.light_color(c);
            }
            if let Some(e) = emission {
                s = s.light_emission(e);
            }
            if let Some(r) = radius {
                s = s.light_radius(r);
            }
            s
        })
    }

    /// An indexed mesh: vertices (N, 3) float64, triangles (M, 3) int64 0-based indices,
    /// optional per-vertex normals (N, 3) and uvs (N, 2), and its material.
    #[pyo3(signature = (vertices, indices, normals=None, uvs=None, albedo=None, specular=None,
                        shininess=None, texture=None, smooth_angle_deg=None))]
    #[allow(clippy::too_many_arguments)]
    fn mesh(
        &mut self,
        vertices: PyReadonlyArray2<'_, f64>,
        indices: PyReadonlyArray2<'_, i64>,
        normals: Option<PyReadonlyArray2<'_, f64>>,
        uvs: Option<PyReadonlyArray2<'_, f64>>,
        albedo: Option<V3>,
        specular: Option<V3>,
        shininess: Option<f64>,
        texture: Option<PathBuf>,
        smooth_angle_deg: Option<f64>,
    ) -> PyResult<()> {
        let v = rows::<3>(&vertices, "vertices")?;
        let shape = indices.shape();
        if shape[1] != 3 {
            return Err(PyValueError::new_err(format!(
                "indices: shape ({}, {}): expected (M, 3)",
                shape[0], shape[1]
            )));
        }
        let mut tris = Vec::with_capacity(shape[0]);
        for (k, r) in indices.as_array().rows().into_iter().enumerate() {
            let t: [i64; 3] = [r[0], r[1], r[2]];
            match t.map(u32::try_from) {
                [Ok(a), Ok(b), Ok(c)] => tris.push([a, b, c]),
                _ => {
                    return Err(PyValueError::new_err(format!(
                        "indices[{k}] = {t:?}: expected indices from 0 to {}",
                        v.len().saturating_sub(1)
                    )))
                }
            }
        }
        let n = normals.map(|n| rows::<3>(&n, "normals")).transpose()?;
        let uv = uvs.map(|u| rows::<2>(&u, "uvs")).transpose()?;
        self.with(|mut s| {
            s = s.mesh(&v, &tris);
            if let Some(n) = &n {
                s = s.normals(n);
            }
            if let Some(u) = &uv {
                s = s.uvs(u);
            }
            if let Some(a) = albedo {
                s = s.albedo(a);
            }
            if let Some(k) = specular {
                s = s.specular(k);
            }
            if let Some(m) = shininess {
                s = s.shininess(m);
            }
            if let Some(t) = &texture {
                s = s.texture(t);
            }
            if let Some(d) = smooth_angle_deg {
                s = s.smooth_angle_deg(d);
            }
            s
        })
    }

    /// The `[render]` settings: shadows, samples and sampling (sampled shadows), spp,
    /// sectors and bands (analytic), ambient and background.
    #[pyo3(signature = (shadows=None, samples=None, sampling=None, spp=None, sectors=None,
                        bands=None, ambient=None, background=None))]
    #[allow(clippy::too_many_arguments)]
    fn settings(
        &mut self,
        shadows: Option<&str>,
        samples: Option<u32>,
        sampling: Option<&str>,
        spp: Option<u32>,
        sectors: Option<u32>,
        bands: Option<u32>,
        ambient: Option<V3>,
        background: Option<V3>,
    ) -> PyResult<()> {
        let shadows = shadows.map(parse_shadows).transpose()?;
        let sampling = sampling.map(parse_sampling).transpose()?;
        if (sectors.is_some()) != (bands.is_some()) {
            return Err(PyValueError::new_err(
                "sectors and bands: expected both or neither",
            ));
        }
        self.with(|mut s| {
            if let Some(m) = shadows {
                s = s.shadows(m);
            }
            if samples.is_some() || sampling.is_some() {
                s = s.samples(
                    samples.unwrap_or(limits::DEFAULT_SAMPLES),
                    sampling.unwrap_or(Sampling::Stratified),
                );
            }
            if let Some(n) = spp {
                s = s.spp(n);
            }
            if let (Some(a), Some(b)) = (sectors, bands) {
                s = s.resolution(a, b);
            }
            if let Some(c) = ambient {
                s = s.ambient(c);
            }
            if let Some(c) = background {
                s = s.background(c);
            }
            s
        })
    }

    /// The folder relative paths (textures) are read from.
    fn base_dir(&mut self, path: PathBuf) -> PyResult<()> {
        self.with(|s| s.base_dir(&path))
    }

    /// The scene file this builder describes (TOML): written into its base folder, it
    /// loads as the scene `build` gives.
    fn to_toml(&self) -> PyResult<String> {
        self.inner
            .as_ref()
            .map(|b| b.to_toml())
            .ok_or_else(|| PyRuntimeError::new_err("this Builder was already built"))
    }

    /// The scene, validated as a scene file is (raises SceneError).
    fn build(&mut self, py: Python<'_>) -> PyResult<Scene> {
        let b = self
            .inner
            .take()
            .ok_or_else(|| PyRuntimeError::new_err("this Builder was already built"))?;
        let r = run_detached(py, None, None, move |_, _| b.build())?;
        let scene = r.map_err(|e| py_err(py, e))?;
        Ok(Scene {
            inner: Arc::new(scene),
        })
    }
}

/// The scene with the call's overrides applied (a copy only when there are some).
fn overridden(py: Python<'_>, scene: &Scene, o: &Overrides) -> PyResult<Arc<penumbra::Scene>> {
    if *o == Overrides::default() {
        return Ok(scene.inner.clone());
    }
    let mut s = (*scene.inner).clone();
    o.apply(&mut s).map_err(|e| py_err(py, e))?;
    Ok(Arc::new(s))
}

/// A (rows, cols, ch) float32 array of `data`.
fn array3<'py>(py: Python<'py>, data: Vec<f32>, shape: [usize; 3]) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_vec(py, data).reshape(shape)?.into_any())
}

/// Renders `scene`; returns the image (H, W, 3) float32, linear RGB, and the passes (a
/// dict of arrays) when `aovs`.
#[pyfunction(name = "render")]
#[pyo3(signature = (scene, shadows=None, samples=None, sampling=None, spp=None, threads=None,
                    progress=None, aovs=false))]
#[allow(clippy::too_many_arguments)]
fn render_scene<'py>(
    py: Python<'py>,
    scene: &Scene,
    shadows: Option<&str>,
    samples: Option<u32>,
    sampling: Option<&str>,
    spp: Option<u32>,
    threads: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
    aovs: bool,
) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyDict>>)> {
    let o = Overrides {
        shadows: shadows.map(parse_shadows).transpose()?,
        samples,
        sampling: sampling.map(parse_sampling).transpose()?,
        spp,
        ..Default::default()
    };
    let sc = overridden(py, scene, &o)?;
    let r = run_detached(py, threads, progress.as_ref(), |cancel, state| {
        let opts = RenderOptions {
            passes: aovs,
            cancel: Some(cancel),
            ..Default::default()
        };
        let method = Method::of_scene(&sc);
        render::render_with(&sc, &method, sc.render.spp, &opts, &|stage, d, t| {
            if let Ok(mut g) = state.lock() {
                *g = Some((stage.describe().to_string(), d, t));
            }
        })
    })?;
    let r = match r {
        Ok(r) => r,
        Err(RenderError::Cancelled) => {
            return Err(PyRuntimeError::new_err(
                "penumbra: the render was cancelled",
            ))
        }
        Err(e) => return Err(py_err(py, e)),
    };
    let (w, h) = (r.frame.width as usize, r.frame.height as usize);
    let image = array3(
        py,
        r.frame.pixels.into_iter().flatten().collect(),
        [h, w, 3],
    )?;
    let passes = match r.passes {
        None => None,
        Some(p) => {
            let d = PyDict::new(py);
            let nl = p.lights;
            d.set_item("irradiance", array3(py, p.irradiance, [h, w, nl])?)?;
            d.set_item("visible", array3(py, p.visible, [h, w, nl])?)?;
            let flat = |v: Vec<[f32; 3]>| v.into_iter().flatten().collect::<Vec<f32>>();
            d.set_item("position", array3(py, flat(p.position), [h, w, 3])?)?;
            d.set_item("normal", array3(py, flat(p.normal), [h, w, 3])?)?;
            d.set_item("albedo", array3(py, flat(p.albedo), [h, w, 3])?)?;
            let cov = PyArray1::from_vec(py, p.coverage).reshape([h, w])?;
            d.set_item("coverage", cov)?;
            Some(d)
        }
    };
    Ok((image, passes))
}

/// Shadow queries at `points` ((N, 6) float64: x, y, z, nx, ny, nz); returns the
/// irradiance (N, lights), the visible fractions (N, lights) and, per point, per light,
/// the visible intervals (K, 2) of the light parameter (analytic only).
#[pyfunction]
#[pyo3(signature = (scene, points, shadows="analytic", samples=None, sampling=None,
                    offset=None, threads=None))]
#[allow(clippy::too_many_arguments)]
fn probe<'py>(
    py: Python<'py>,
    scene: &Scene,
    points: PyReadonlyArray2<'_, f64>,
    shadows: &str,
    samples: Option<u32>,
    sampling: Option<&str>,
    offset: Option<f64>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let mode = parse_shadows(shadows)?;
    let o = Overrides {
        shadows: Some(mode),
        samples,
        sampling: sampling.map(parse_sampling).transpose()?,
        ..Default::default()
    };
    let sc = overridden(py, scene, &o)?;
    if let Some(d) = offset.filter(|d| !d.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "offset = {d}: expected a finite distance"
        )));
    }
    let mut pts = Vec::new();
    for (i, r) in rows::<6>(&points, "points")?.into_iter().enumerate() {
        let n = glam::DVec3::new(r[3], r[4], r[5]);
        let len = n.length();
        if r.iter().any(|x| !x.is_finite()) || !(len > 0.0 && len.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "points[{i}] = {r:?}: expected finite numbers and a nonzero normal"
            )));
        }
        pts.push(ProbePoint {
            x: glam::DVec3::new(r[0], r[1], r[2]),
            n: n / len,
        });
    }
    let rows = run_detached(py, threads, None, |_, _| {
        // Probe points are not seen from the camera: no culling (as the CLI's probe).
        let sel = SelectionOptions::for_points(&sc, false, limits::DEFAULT_GRID);
        let method = Method::of_settings(&sc.render, penumbra::Selection::DEFAULT, sel);
        penumbra::probe(&sc, &pts, &ProbeOptions { method, offset })
    })?
    .map_err(|e| py_err(py, e))?;
    let nl = sc.lights.len();
    let n = pts.len();
    let e: Vec<f64> = rows.iter().map(|r| no_neg_zero(r.irradiance)).collect();
    let v: Vec<f64> = rows
        .iter()
        .map(|r| no_neg_zero(r.visible_fraction))
        .collect();
    let d = PyDict::new(py);
    d.set_item("irradiance", PyArray1::from_vec(py, e).reshape([n, nl])?)?;
    d.set_item("visible", PyArray1::from_vec(py, v).reshape([n, nl])?)?;
    let intervals = PyList::empty(py);
    for p in 0..n {
        let per_light = PyList::empty(py);
        for r in &rows[p * nl..(p + 1) * nl] {
            let k = r.intervals.len();
            let flat: Vec<f64> = r.intervals.iter().flatten().copied().collect();
            per_light.append(PyArray1::from_vec(py, flat).reshape([k, 2])?)?;
        }
        intervals.append(per_light)?;
    }
    d.set_item("intervals", intervals)?;
    Ok(d)
}

/// `penumbra compare` without its files: the rows of compare.csv as a dict of columns
/// (numbers as float64 arrays, NaN where the CSV is empty; text as lists of str).
#[pyfunction]
#[pyo3(signature = (scene, samples=None, sampling=None, repeat=1, reference="analytic",
                    threads=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn compare<'py>(
    py: Python<'py>,
    scene: &Scene,
    samples: Option<Vec<u32>>,
    sampling: Option<Vec<String>>,
    repeat: u32,
    reference: &str,
    threads: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut opts = CompareOptions {
        repeat,
        reference: reference
            .parse::<Reference>()
            .map_err(|e| PyValueError::new_err(format!("reference = {reference:?}: {e}")))?,
        ..Default::default()
    };
    if let Some(s) = samples {
        for &n in &s {
            limits::count(n, limits::MAX_SAMPLES)
                .map_err(|exp| PyValueError::new_err(format!("samples {n}: expected {exp}")))?;
        }
        opts.samples = s;
    }
    if let Some(s) = sampling {
        opts.strategies = s
            .iter()
            .map(|x| parse_sampling(x))
            .collect::<PyResult<_>>()?;
    }
    let sc = scene.inner.clone();
    let result = run_detached(py, threads, progress.as_ref(), |_, state| {
        report::compare(&sc, &opts, &|stage, d, t| {
            if let Ok(mut g) = state.lock() {
                *g = Some((stage.to_string(), d, t));
            }
        })
    })?
    .map_err(|e| PenumbraError::new_err(format!("comparison failed: {e}")))?;
    let table: Vec<Vec<Cell>> = result.runs.iter().map(report::row).collect();
    let d = PyDict::new(py);
    for (c, name) in report::COLUMNS.iter().enumerate() {
        let cells: Vec<&Cell> = table.iter().map(|r| &r[c]).collect();
        let text = cells.iter().any(|x| matches!(x, Cell::Text(_)));
        if text {
            let v: Vec<String> = cells
                .iter()
                .map(|x| match x {
                    Cell::Text(s) => s.clone(),
                    Cell::Empty => String::new(),
                    other => other.csv(),
                })
                .collect();
            d.set_item(*name, v)?;
        } else {
            let v: Vec<f64> = cells
                .iter()
                .map(|x| match x {
                    Cell::Int(i) => *i as f64,
                    Cell::Real(r) => *r,
                    _ => f64::NAN,
                })
                .collect();
            d.set_item(*name, PyArray1::from_vec(py, v))?;
        }
    }
    Ok(d)
}

/// The native module of the `penumbra` package.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scene>()?;
    m.add_class::<Builder>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(render_scene, m)?)?;
    m.add_function(wrap_pyfunction!(probe, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add("PenumbraError", m.py().get_type::<PenumbraError>())?;
    m.add("SceneError", m.py().get_type::<SceneError>())?;
    m.add("PASS_NAMES", render::passes::PASS_NAMES.to_vec())?;
    Ok(())
}
