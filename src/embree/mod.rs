//! Safe wrapper over Debian's Embree 3.13.5 (`libembree3`).
//!
//! All the `unsafe` code of the crate lives in this module and in its private `sys` bindings.
//!
//! * [`Device`] owns an Embree device and collects its errors (the error callback records
//!   them; every fallible Embree call is followed by `rtcGetDeviceError`).
//! * [`SceneBuilder`] is a scene that has not been committed yet: triangle meshes are added
//!   (validated, then copied into Embree-owned buffers), then [`SceneBuilder::commit`] builds
//!   the BVH and yields a [`Scene`].
//! * [`Scene`] is committed and immutable; every query takes `&self` and may run from many
//!   threads at once. It keeps its device alive.
//!
//! # Ray validation
//!
//! Embree validates nothing: a NaN or an infinite origin gives garbage, a ray with mask 0 is
//! silently never hit. The wrapper fills the Embree structures itself (mask all ones,
//! `flags = 0`, `time = 0`, hit IDs invalid) and checks every ray: the plain queries
//! ([`Scene::intersect1`], [`Scene::occluded1`], the packets) **panic** on an invalid ray
//! (the check costs a few comparisons, negligible against a traversal: ray rates in
//! docs/performance-log.md, "Embree and the shadow rays"), and the `try_`
//! variants return [`EmbreeError::InvalidRay`] instead. A [`ShadowRay`] is checked once, when
//! it is built. A ray is valid when its origin and direction are finite, the direction is not
//! zero, `0 <= tnear <= tfar` and `tfar` is not NaN (it may be `+inf`).

#![allow(unsafe_code)]

mod sys;

use std::ffi::{c_char, c_void, CStr, CString};
use std::fmt;
use std::mem::MaybeUninit;
use std::sync::{Arc, Mutex};

/// The [`Scene::triangle_key`] of no triangle: a [`ShadowRay`] with it excludes nothing.
pub const NO_EXCLUSION: u32 = u32::MAX;

/// The geometry ID Embree reports for "no hit" (`RTC_INVALID_GEOMETRY_ID`, a macro bindgen
/// omits). A unit test checks it against the C shim's value.
pub const INVALID_GEOMETRY_ID: u32 = u32::MAX;

/// An Embree error code (`RTC_ERROR_*`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorCode {
    /// `RTC_ERROR_UNKNOWN`.
    Unknown,
    /// `RTC_ERROR_INVALID_ARGUMENT`.
    InvalidArgument,
    /// `RTC_ERROR_INVALID_OPERATION`.
    InvalidOperation,
    /// `RTC_ERROR_OUT_OF_MEMORY`.
    OutOfMemory,
    /// `RTC_ERROR_UNSUPPORTED_CPU`.
    UnsupportedCpu,
    /// `RTC_ERROR_CANCELLED`.
    Cancelled,
    /// A code this wrapper does not know.
    Other(u32),
}

impl ErrorCode {
    /// Maps a raw `RTCError`; `None` for `RTC_ERROR_NONE`.
    fn from_raw(code: sys::RTCError) -> Option<ErrorCode> {
        Some(match code {
            sys::RTC_ERROR_NONE => return None,
            sys::RTC_ERROR_UNKNOWN => ErrorCode::Unknown,
            sys::RTC_ERROR_INVALID_ARGUMENT => ErrorCode::InvalidArgument,
            sys::RTC_ERROR_INVALID_OPERATION => ErrorCode::InvalidOperation,
            sys::RTC_ERROR_OUT_OF_MEMORY => ErrorCode::OutOfMemory,
            sys::RTC_ERROR_UNSUPPORTED_CPU => ErrorCode::UnsupportedCpu,
            sys::RTC_ERROR_CANCELLED => ErrorCode::Cancelled,
            other => ErrorCode::Other(other),
        })
    }

    /// The C name of the code, e.g. `"RTC_ERROR_INVALID_ARGUMENT"`.
    pub fn name(self) -> &'static str {
        match self {
            ErrorCode::Unknown => "RTC_ERROR_UNKNOWN",
            ErrorCode::InvalidArgument => "RTC_ERROR_INVALID_ARGUMENT",
            ErrorCode::InvalidOperation => "RTC_ERROR_INVALID_OPERATION",
            ErrorCode::OutOfMemory => "RTC_ERROR_OUT_OF_MEMORY",
            ErrorCode::UnsupportedCpu => "RTC_ERROR_UNSUPPORTED_CPU",
            ErrorCode::Cancelled => "RTC_ERROR_CANCELLED",
            ErrorCode::Other(_) => "RTC_ERROR_<unknown code>",
        }
    }
}

impl fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ErrorCode::Other(c) => write!(f, "unknown Embree error code {c}"),
            known => f.write_str(known.name()),
        }
    }
}

/// Everything that can go wrong in this module.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EmbreeError {
    /// `rtcNewDevice` returned NULL.
    #[error("Embree device creation failed ({code}) with config {config:?}")]
    DeviceCreation {
        /// The code `rtcGetDeviceError(NULL)` reported.
        code: ErrorCode,
        /// The configuration string passed to `rtcNewDevice`.
        config: String,
    },
    /// An Embree call reported an error through the device.
    #[error("Embree {call} failed: {code}: {message}")]
    Device {
        /// The failing call, e.g. `"rtcCommitScene"`.
        call: &'static str,
        /// The error code.
        code: ErrorCode,
        /// The message Embree gave to the error callback (or a generic one).
        message: String,
    },
    /// A vertex position has a NaN or infinite coordinate.
    #[error("vertex {index} is not finite: {position:?}")]
    NonFiniteVertex {
        /// Index of the vertex in the `positions` slice.
        index: usize,
        /// Its value.
        position: [f32; 3],
    },
    /// A triangle refers to a vertex that does not exist.
    #[error(
        "triangle {triangle} refers to vertex {index}, but there are only {vertex_count} vertices"
    )]
    IndexOutOfRange {
        /// Index of the triangle in the `indices` slice.
        triangle: usize,
        /// The offending vertex index.
        index: u32,
        /// `positions.len()`.
        vertex_count: usize,
    },
    /// A ray failed validation (see the module documentation).
    #[error("invalid ray: {0}")]
    InvalidRay(&'static str),
    /// Some other input the wrapper refuses (empty mesh, oversize buffer, NUL in config...).
    #[error("invalid input: {0}")]
    InvalidInput(String),
}

/// The error slot the device's error callback writes into.
#[derive(Default)]
struct ErrorSlot {
    last: Mutex<Option<(sys::RTCError, String)>>,
}

/// Embree's error callback. Never unwinds into C: everything runs under `catch_unwind`.
unsafe extern "C" fn error_callback(
    user: *mut c_void,
    code: sys::RTCError,
    message: *const c_char,
) {
    let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let text = if message.is_null() {
            String::new()
        } else {
            // SAFETY: Embree passes a NUL-terminated C string valid for this call.
            unsafe { CStr::from_ptr(message) }
                .to_string_lossy()
                .into_owned()
        };
        let name = ErrorCode::from_raw(code).map_or("RTC_ERROR_NONE", ErrorCode::name);
        log::error!("Embree error {name}: {text}");
        if user.is_null() {
            return;
        }
        // SAFETY: `user` is the address of the `ErrorSlot` boxed in `DeviceInner`, registered
        // with this callback; the box outlives the device (it is dropped only after
        // `rtcReleaseDevice` in `DeviceInner::drop`), and the slot is only read through `&`.
        let slot = unsafe { &*(user as *const ErrorSlot) };
        let mut last = slot.last.lock().unwrap_or_else(|e| e.into_inner());
        *last = Some((code, text));
    }));
}

struct DeviceInner {
    raw: sys::RTCDevice,
    /// Boxed so that its address, given to Embree as the callback's user pointer, is stable.
    errors: Box<ErrorSlot>,
}

// SAFETY: Embree devices are thread-safe: the API may be called on one device from any number
// of threads (Embree's own documentation; the device's state is internally synchronised, and
// errors are kept per thread). The only Rust state beside the handle is the Mutex-protected
// error slot.
unsafe impl Send for DeviceInner {}
// SAFETY: see `Send` above; nothing in `DeviceInner` is mutated through `&` except via the
// Mutex and Embree's own synchronisation.
unsafe impl Sync for DeviceInner {}

impl Drop for DeviceInner {
    fn drop(&mut self) {
        // SAFETY: `raw` is a valid device handle owned by this struct (one reference). Scenes
        // hold an `Arc<DeviceInner>`, so none is alive here. The error slot is freed only
        // after this call (fields drop after `drop` returns).
        unsafe { sys::rtcReleaseDevice(self.raw) };
    }
}

impl DeviceInner {
    /// Turns the device's pending error, if any, into `Err`.
    fn check(&self, call: &'static str) -> Result<(), EmbreeError> {
        // SAFETY: `raw` is a valid device handle.
        let raw_code = unsafe { sys::rtcGetDeviceError(self.raw) };
        let Some(code) = ErrorCode::from_raw(raw_code) else {
            return Ok(());
        };
        let recorded = self
            .errors
            .last
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take();
        let message = match recorded {
            Some((c, m)) if c == raw_code => m,
            _ => "(no message recorded)".to_string(),
        };
        Err(EmbreeError::Device {
            call,
            code,
            message,
        })
    }
}

/// The environment variable whose value [`Device::new`] passes to `rtcNewDevice`: Embree's
/// configuration string (`isa=sse4.2`, `threads=2`, `verbose=1`, comma-separated).
pub const CONFIG_ENV: &str = "PENUMBRA_EMBREE_CONFIG";

/// An Embree device. Cheap to clone (reference-counted); released when the last clone and the
/// last [`Scene`] made from it are dropped. `Send + Sync`.
#[derive(Clone)]
pub struct Device {
    inner: Arc<DeviceInner>,
}

impl fmt::Debug for Device {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Device")
            .field("raw", &self.inner.raw)
            .finish()
    }
}

impl Device {
    /// A device with Embree's default configuration, or with the configuration string in
    /// the environment variable [`CONFIG_ENV`] where it is set (for instance `isa=sse4.2`
    /// to pin the ISA Embree would otherwise pick at run time from the CPU; Debian's Embree
    /// 3.13.5 reads no `~/.embree3` file).
    pub fn new() -> Result<Device, EmbreeError> {
        match std::env::var(CONFIG_ENV) {
            Ok(config) => Device::with_config(&config),
            Err(std::env::VarError::NotPresent) => Device::with_config(""),
            Err(std::env::VarError::NotUnicode(_)) => Err(EmbreeError::InvalidInput(format!(
                "{CONFIG_ENV} is not valid UTF-8: expected an Embree configuration string \
                 such as isa=sse4.2"
            ))),
        }
    }

    /// A device with an Embree configuration string, e.g. `"threads=4,verbose=1"`.
    pub fn with_config(config: &str) -> Result<Device, EmbreeError> {
        let c_config = CString::new(config)
            .map_err(|_| EmbreeError::InvalidInput("device config contains a NUL byte".into()))?;
        // SAFETY: `c_config` is a valid NUL-terminated string for the duration of the call.
        let raw = unsafe { sys::rtcNewDevice(c_config.as_ptr()) };
        if raw.is_null() {
            // SAFETY: with a NULL device, rtcGetDeviceError reads the thread-local error of
            // device creation; always allowed.
            let code = unsafe { sys::rtcGetDeviceError(std::ptr::null_mut()) };
            return Err(EmbreeError::DeviceCreation {
                code: ErrorCode::from_raw(code).unwrap_or(ErrorCode::Unknown),
                config: config.to_string(),
            });
        }
        let inner = DeviceInner {
            raw,
            errors: Box::default(),
        };
        let user = &*inner.errors as *const ErrorSlot as *mut c_void;
        // SAFETY: `raw` is valid; the callback never unwinds and only reads `user` as an
        // `&ErrorSlot`, which lives as long as the device (see `DeviceInner::drop`).
        unsafe { sys::rtcSetDeviceErrorFunction(raw, Some(error_callback), user) };
        inner.check("rtcSetDeviceErrorFunction")?;
        Ok(Device {
            inner: Arc::new(inner),
        })
    }

    /// Starts a new, empty scene on this device.
    pub fn scene_builder(&self) -> Result<SceneBuilder, EmbreeError> {
        SceneBuilder::new(self)
    }
}

/// BVH build quality (`RTC_BUILD_QUALITY_*`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BuildQuality {
    /// Fast build, slower tracing.
    Low,
    /// Embree's default.
    Medium,
    /// Slowest build with spatial splits, fastest tracing; this wrapper's default.
    #[default]
    High,
}

impl BuildQuality {
    fn raw(self) -> sys::RTCBuildQuality {
        match self {
            BuildQuality::Low => sys::RTC_BUILD_QUALITY_LOW,
            BuildQuality::Medium => sys::RTC_BUILD_QUALITY_MEDIUM,
            BuildQuality::High => sys::RTC_BUILD_QUALITY_HIGH,
        }
    }
}

/// A scene handle owned by Rust: releases it on drop.
struct RawScene {
    raw: sys::RTCScene,
    device: Device,
}

impl Drop for RawScene {
    fn drop(&mut self) {
        // SAFETY: `raw` is a valid scene handle owned by this struct (one reference), and its
        // device is alive (held by `self.device`, dropped after this).
        unsafe { sys::rtcReleaseScene(self.raw) };
    }
}

/// A scene being assembled: geometry can be added, nothing can be traced yet.
pub struct SceneBuilder {
    scene: RawScene,
    quality: BuildQuality,
    robust: bool,
    compact: bool,
    context_filter: bool,
    geometry_count: u32,
    /// `geom_base[g]`: triangles in the geometries before geometry ID g (see
    /// [`Scene::triangle_key`]).
    geom_base: Vec<u32>,
    /// Triangles added so far.
    triangle_total: u64,
}

impl fmt::Debug for SceneBuilder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SceneBuilder")
            .field("quality", &self.quality)
            .field("robust", &self.robust)
            .field("compact", &self.compact)
            .field("geometry_count", &self.geometry_count)
            .finish()
    }
}

/// Releases a geometry handle on every exit path of `add_triangles`.
/// Allocates buffer slot 0 of `kind` (with `format`) of `geometry` for `data.len()`
/// elements of `size_of::<T>()` bytes, and copies `data` into it. `T` must be the element
/// layout Embree documents for `format` (the callers pass `[f32; 3]` for FLOAT3, `[u32; 3]`
/// for UINT3, `[f32; 4]` for FLOAT4, `u32` for UINT).
fn fill_new_buffer<T: Copy>(
    device: &DeviceInner,
    geometry: &GeometryGuard,
    (kind, format): (sys::RTCBufferType, sys::RTCFormat),
    data: &[T],
    call: &'static str,
) -> Result<(), EmbreeError> {
    // SAFETY: `geometry` is a valid geometry of `device`; the stride is T's size, which
    // matches `format` (see the doc).
    let ptr = unsafe {
        sys::rtcSetNewGeometryBuffer(
            geometry.0,
            kind,
            0,
            format,
            std::mem::size_of::<T>(),
            data.len(),
        )
    };
    device.check(call)?;
    if ptr.is_null() {
        return Err(EmbreeError::Device {
            call: "rtcSetNewGeometryBuffer",
            code: ErrorCode::OutOfMemory,
            message: "returned NULL".into(),
        });
    }
    // SAFETY: Embree allocated `data.len() * size_of::<T>()` bytes at `ptr` (checked
    // non-NULL, 16-byte aligned, so aligned for T), `data` is a valid slice of the same byte
    // length, and Embree's fresh buffer cannot overlap it.
    unsafe { std::ptr::copy_nonoverlapping(data.as_ptr(), ptr as *mut T, data.len()) };
    Ok(())
}

struct GeometryGuard(sys::RTCGeometry);

impl Drop for GeometryGuard {
    fn drop(&mut self) {
        // SAFETY: the handle came from a successful rtcNewGeometry and this guard holds the
        // creation reference; an attached scene keeps its own reference.
        unsafe { sys::rtcReleaseGeometry(self.0) };
    }
}

impl SceneBuilder {
    /// A new empty scene on `device`, with [`BuildQuality::High`] and no scene flags.
    pub fn new(device: &Device) -> Result<SceneBuilder, EmbreeError> {
        // SAFETY: the device handle is valid (kept alive by `device`).
        let raw = unsafe { sys::rtcNewScene(device.inner.raw) };
        device.inner.check("rtcNewScene")?;
        if raw.is_null() {
            return Err(EmbreeError::Device {
                call: "rtcNewScene",
                code: ErrorCode::Unknown,
                message: "returned NULL".into(),
            });
        }
        Ok(SceneBuilder {
            scene: RawScene {
                raw,
                device: device.clone(),
            },
            quality: BuildQuality::High,
            robust: false,
            compact: false,
            context_filter: false,
            geometry_count: 0,
            geom_base: Vec::new(),
            triangle_total: 0,
        })
    }

    /// Sets the BVH build quality (default [`BuildQuality::High`]).
    pub fn set_build_quality(&mut self, quality: BuildQuality) -> &mut Self {
        self.quality = quality;
        self
    }

    /// Opts in to `RTC_SCENE_FLAG_ROBUST` (watertight-ish traversal, at a cost in tracing
    /// speed: docs/performance-log.md, "Embree and the shadow rays"). Off by default.
    pub fn set_robust(&mut self, robust: bool) -> &mut Self {
        self.robust = robust;
        self
    }

    /// Opts in to `RTC_SCENE_FLAG_COMPACT` (less memory, slower tracing). Off by default.
    pub fn set_compact(&mut self, compact: bool) -> &mut Self {
        self.compact = compact;
        self
    }

    /// Opts in to `RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION`, which
    /// [`Scene::occluded_stream_excluding`] needs (without it Embree never calls the filter,
    /// and that call excludes nothing). Off by default.
    pub fn set_context_filter(&mut self, on: bool) -> &mut Self {
        self.context_filter = on;
        self
    }

    /// Adds a triangle mesh and returns its geometry ID (the `geom_id` of its hits).
    ///
    /// The data are validated (every position finite, every index `< positions.len()`, at
    /// least one triangle), then copied into buffers that Embree allocates and owns, so the
    /// slices need not outlive the call.
    pub fn add_triangles(
        &mut self,
        positions: &[[f32; 3]],
        indices: &[[u32; 3]],
    ) -> Result<u32, EmbreeError> {
        if indices.is_empty() {
            return Err(EmbreeError::InvalidInput(
                "a triangle mesh needs at least one triangle".into(),
            ));
        }
        if positions.len() > u32::MAX as usize || indices.len() > u32::MAX as usize {
            return Err(EmbreeError::InvalidInput(
                "more than 2^32 - 1 vertices or triangles".into(),
            ));
        }
        // Every triangle of the scene gets a number below NO_EXCLUSION (Scene::triangle_key).
        if self.triangle_total + indices.len() as u64 >= NO_EXCLUSION as u64 {
            return Err(EmbreeError::InvalidInput(format!(
                "more than {} triangles in one scene",
                NO_EXCLUSION - 1
            )));
        }
        if let Some((index, p)) = positions
            .iter()
            .enumerate()
            .find(|(_, p)| !p.iter().all(|c| c.is_finite()))
        {
            return Err(EmbreeError::NonFiniteVertex {
                index,
                position: *p,
            });
        }
        for (triangle, tri) in indices.iter().enumerate() {
            if let Some(&index) = tri.iter().find(|&&i| i as usize >= positions.len()) {
                return Err(EmbreeError::IndexOutOfRange {
                    triangle,
                    index,
                    vertex_count: positions.len(),
                });
            }
        }

        let device = &self.scene.device.inner;
        // SAFETY: the device handle is valid.
        let geometry = unsafe { sys::rtcNewGeometry(device.raw, sys::RTC_GEOMETRY_TYPE_TRIANGLE) };
        device.check("rtcNewGeometry")?;
        if geometry.is_null() {
            return Err(EmbreeError::Device {
                call: "rtcNewGeometry",
                code: ErrorCode::Unknown,
                message: "returned NULL".into(),
            });
        }
        let geometry = GeometryGuard(geometry);

        // Slot 0 with FLOAT3 and UINT3, 12-byte strides: the triangle layouts Embree
        // documents. Embree over-allocates vertex buffers so that the last element can be
        // read with a 16-byte load.
        fill_new_buffer(
            device,
            &geometry,
            (sys::RTC_BUFFER_TYPE_VERTEX, sys::RTC_FORMAT_FLOAT3),
            positions,
            "rtcSetNewGeometryBuffer(vertex)",
        )?;
        fill_new_buffer(
            device,
            &geometry,
            (sys::RTC_BUFFER_TYPE_INDEX, sys::RTC_FORMAT_UINT3),
            indices,
            "rtcSetNewGeometryBuffer(index)",
        )?;
        // SAFETY: a valid geometry whose buffers are set and filled.
        unsafe { sys::rtcCommitGeometry(geometry.0) };
        device.check("rtcCommitGeometry")?;
        // SAFETY: valid scene and committed geometry of the same device; the scene takes its
        // own reference, so the guard's release afterwards is correct.
        let geom_id = unsafe { sys::rtcAttachGeometry(self.scene.raw, geometry.0) };
        device.check("rtcAttachGeometry")?;
        self.geometry_count += 1;
        let g = geom_id as usize;
        if self.geom_base.len() <= g {
            self.geom_base.resize(g + 1, NO_EXCLUSION);
        }
        self.geom_base[g] = self.triangle_total as u32;
        self.triangle_total += indices.len() as u64;
        Ok(geom_id)
    }

    /// Adds a capsule (a round linear curve of one segment from `a` to `b` with radius
    /// `radius`, spherical at both ends: `RTC_GEOMETRY_TYPE_ROUND_LINEAR_CURVE` without a
    /// flags buffer, so that the lone segment has no neighbours) with geometry mask `mask`,
    /// and returns its geometry ID. With `LAMP_MASK` it is seen by primary rays (mask all
    /// ones) and by no shadow ray (`SHADOW_RAY_MASK`).
    pub fn add_capsule(
        &mut self,
        a: [f32; 3],
        b: [f32; 3],
        radius: f32,
        mask: u32,
    ) -> Result<u32, EmbreeError> {
        let finite = a.iter().chain(&b).all(|c| c.is_finite());
        if !(finite && radius.is_finite() && radius > 0.0) {
            return Err(EmbreeError::InvalidInput(
                "a capsule needs finite endpoints and a finite radius > 0".into(),
            ));
        }
        let device = &self.scene.device.inner;
        // SAFETY: the device handle is valid.
        let geometry =
            unsafe { sys::rtcNewGeometry(device.raw, sys::RTC_GEOMETRY_TYPE_ROUND_LINEAR_CURVE) };
        device.check("rtcNewGeometry(round linear curve)")?;
        if geometry.is_null() {
            return Err(EmbreeError::Device {
                call: "rtcNewGeometry",
                code: ErrorCode::Unknown,
                message: "returned NULL".into(),
            });
        }
        let geometry = GeometryGuard(geometry);
        let vertices: [[f32; 4]; 2] = [[a[0], a[1], a[2], radius], [b[0], b[1], b[2], radius]];
        let index: [u32; 1] = [0];
        // Slot 0 of the vertex buffer with FLOAT4 (x, y, z, radius) and a 16-byte stride,
        // and an index buffer of UINT (the first vertex of each segment) with a 4-byte
        // stride: the layouts Embree documents for linear curves.
        fill_new_buffer(
            device,
            &geometry,
            (sys::RTC_BUFFER_TYPE_VERTEX, sys::RTC_FORMAT_FLOAT4),
            &vertices,
            "rtcSetNewGeometryBuffer(curve vertex)",
        )?;
        fill_new_buffer(
            device,
            &geometry,
            (sys::RTC_BUFFER_TYPE_INDEX, sys::RTC_FORMAT_UINT),
            &index,
            "rtcSetNewGeometryBuffer(curve index)",
        )?;
        // SAFETY: a valid geometry; the mask is any 32-bit value.
        unsafe {
            sys::rtcSetGeometryMask(geometry.0, mask);
        }
        device.check("rtcSetGeometryMask")?;
        // SAFETY: a valid geometry whose buffers are set and filled.
        unsafe { sys::rtcCommitGeometry(geometry.0) };
        device.check("rtcCommitGeometry")?;
        // SAFETY: valid scene and committed geometry of the same device; the scene takes its
        // own reference.
        let geom_id = unsafe { sys::rtcAttachGeometry(self.scene.raw, geometry.0) };
        device.check("rtcAttachGeometry")?;
        self.geometry_count += 1;
        Ok(geom_id)
    }

    /// Builds the BVH and returns the queryable scene.
    pub fn commit(self) -> Result<Scene, EmbreeError> {
        let mut flags = if self.context_filter {
            sys::RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION
        } else {
            sys::RTC_SCENE_FLAG_NONE
        };
        if self.robust {
            flags |= sys::RTC_SCENE_FLAG_ROBUST;
        }
        if self.compact {
            flags |= sys::RTC_SCENE_FLAG_COMPACT;
        }
        let device = &self.scene.device.inner;
        // SAFETY: valid scene handle; the flag and quality values are Embree's constants.
        unsafe {
            sys::rtcSetSceneFlags(self.scene.raw, flags);
            sys::rtcSetSceneBuildQuality(self.scene.raw, self.quality.raw());
        }
        device.check("rtcSetSceneFlags/rtcSetSceneBuildQuality")?;
        // SAFETY: valid scene handle; committing from one thread, with no query in flight
        // (nobody else can reach the handle before `commit` returns).
        unsafe { sys::rtcCommitScene(self.scene.raw) };
        device.check("rtcCommitScene")?;
        Ok(Scene {
            scene: self.scene,
            geom_base: self.geom_base,
            triangle_total: self.triangle_total as u32,
            context_filter: self.context_filter,
        })
    }
}

/// A ray segment `org + t * dir`, `t` in `[tnear, tfar]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Origin.
    pub org: [f32; 3],
    /// Direction (need not be normalised; `t` is measured in its units).
    pub dir: [f32; 3],
    /// Start of the segment, `>= 0`.
    pub tnear: f32,
    /// End of the segment, `>= tnear`; may be `f32::INFINITY`.
    pub tfar: f32,
}

fn validate_ray(org: &[f32; 3], dir: &[f32; 3], tnear: f32, tfar: f32) -> Result<(), EmbreeError> {
    if !org.iter().all(|c| c.is_finite()) {
        return Err(EmbreeError::InvalidRay("origin is not finite"));
    }
    if !dir.iter().all(|c| c.is_finite()) {
        return Err(EmbreeError::InvalidRay("direction is not finite"));
    }
    if dir.iter().all(|&c| c == 0.0) {
        return Err(EmbreeError::InvalidRay("direction is zero"));
    }
    // `is_finite` and `is_nan` catch the NaNs that the comparisons would let through.
    if !tnear.is_finite() || tnear < 0.0 {
        return Err(EmbreeError::InvalidRay(
            "tnear is negative, infinite or NaN",
        ));
    }
    if tfar.is_nan() || tfar < tnear {
        return Err(EmbreeError::InvalidRay("tfar is NaN or less than tnear"));
    }
    Ok(())
}

impl Ray {
    /// A ray; no validation here (see [`Ray::validate`]).
    pub fn new(org: [f32; 3], dir: [f32; 3], tnear: f32, tfar: f32) -> Ray {
        Ray {
            org,
            dir,
            tnear,
            tfar,
        }
    }

    /// Checks the ray against the rules of the module documentation.
    pub fn validate(&self) -> Result<(), EmbreeError> {
        validate_ray(&self.org, &self.dir, self.tnear, self.tfar)
    }

    fn to_raw(self) -> sys::RTCRay {
        sys::RTCRay {
            org_x: self.org[0],
            org_y: self.org[1],
            org_z: self.org[2],
            tnear: self.tnear,
            dir_x: self.dir[0],
            dir_y: self.dir[1],
            dir_z: self.dir[2],
            time: 0.0,
            tfar: self.tfar,
            // Debian builds Embree with ray masks: a zero mask is never hit.
            mask: u32::MAX,
            id: 0,
            flags: 0,
        }
    }
}

/// Geometry mask of lamps (`SceneBuilder::add_capsule`): bit 1. Triangle meshes keep
/// Embree's default geometry mask, all ones.
pub const LAMP_MASK: u32 = 1 << 1;
/// Ray mask of every shadow ray (`ShadowRay`): bit 0 only, so that shadow rays meet the
/// triangles (mask all ones) and never a lamp (`LAMP_MASK`): a lamp casts no shadow, as the
/// light model states. Primary rays (`Ray`) keep the mask all ones and see both.
pub const SHADOW_RAY_MASK: u32 = 1 << 0;

/// The closest hit of a ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit.
    pub t: f32,
    /// Barycentric coordinate: the hit is `(1-u-v) p0 + u p1 + v p2`.
    pub u: f32,
    /// Barycentric coordinate (see `u`).
    pub v: f32,
    /// Geometric normal as Embree returns it, unnormalised: `(p1 - p0) x (p2 - p0)` for
    /// triangle `(p0, p1, p2)` (right-hand rule; its length is twice the triangle's area).
    pub ng: [f32; 3],
    /// Geometry ID (as returned by [`SceneBuilder::add_triangles`]).
    pub geom_id: u32,
    /// Index of the triangle within its mesh.
    pub prim_id: u32,
}

/// Axis-aligned bounds of a scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Minimum corner.
    pub lower: [f32; 3],
    /// Maximum corner.
    pub upper: [f32; 3],
}

/// A shadow ray for [`Scene::occluded_stream`]: Embree's own `RTCRay` (48 bytes, 16-byte
/// aligned), so that a `Vec<ShadowRay>` is passed to `rtcOccluded1M` without copying. Valid by
/// construction.
#[repr(transparent)]
#[derive(Clone, Copy)]
pub struct ShadowRay(sys::RTCRay);

impl fmt::Debug for ShadowRay {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = &self.0;
        f.debug_struct("ShadowRay")
            .field("org", &[r.org_x, r.org_y, r.org_z])
            .field("dir", &[r.dir_x, r.dir_y, r.dir_z])
            .field("tnear", &r.tnear)
            .field("tfar", &r.tfar)
            .finish()
    }
}

impl ShadowRay {
    /// A shadow ray over `[tnear, tfar]`.
    ///
    /// # Panics
    /// If the ray is invalid (see the module documentation); [`ShadowRay::try_new`] returns
    /// an error instead.
    pub fn new(org: [f32; 3], dir: [f32; 3], tnear: f32, tfar: f32) -> ShadowRay {
        match ShadowRay::try_new(org, dir, tnear, tfar) {
            Ok(r) => r,
            Err(e) => panic!("ShadowRay::new: {e}"),
        }
    }

    /// A shadow ray over `[tnear, tfar]`, or an error if it is invalid.
    pub fn try_new(
        org: [f32; 3],
        dir: [f32; 3],
        tnear: f32,
        tfar: f32,
    ) -> Result<ShadowRay, EmbreeError> {
        validate_ray(&org, &dir, tnear, tfar)?;
        let mut raw = Ray::new(org, dir, tnear, tfar).to_raw();
        raw.mask = SHADOW_RAY_MASK;
        raw.id = NO_EXCLUSION;
        Ok(ShadowRay(raw))
    }

    /// The same ray, made never to hit the triangle numbered `key` (from
    /// [`Scene::triangle_key`]) when traced with [`Scene::occluded_stream_excluding`].
    pub fn excluding(mut self, key: u32) -> ShadowRay {
        self.0.id = key;
        self
    }

    /// Whether the last [`Scene::occluded_stream`] call found an occluder (Embree sets `tfar`
    /// to `-inf`). `false` for a ray that has not been traced.
    pub fn is_occluded(&self) -> bool {
        self.0.tfar == f32::NEG_INFINITY
    }
}

/// A committed scene: immutable, queryable from any number of threads at once. Keeps its
/// device alive.
pub struct Scene {
    scene: RawScene,
    /// See [`SceneBuilder`]'s field of the same name.
    geom_base: Vec<u32>,
    /// Triangles in all (below [`NO_EXCLUSION`], checked as they are added).
    triangle_total: u32,
    /// Committed with `RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION`: Embree asserts (aborts)
    /// when a context filter meets a scene without it, so the filter is passed only then.
    context_filter: bool,
}

impl fmt::Debug for Scene {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Scene")
            .field("raw", &self.scene.raw)
            .finish()
    }
}

// SAFETY: a committed Embree scene is immutable here (no method modifies it after commit), and
// Embree documents rtcIntersect*/rtcOccluded*/rtcGetSceneBounds on a committed scene as
// thread-safe. The handle is released exactly once, on drop. The device is Send + Sync.
unsafe impl Send for Scene {}
// SAFETY: see `Send`.
unsafe impl Sync for Scene {}

/// A fresh intersect context with the given `RTCIntersectContextFlags`.
fn context(flags: sys::RTCIntersectContextFlags) -> sys::RTCIntersectContext {
    let mut ctx = MaybeUninit::<sys::RTCIntersectContext>::uninit();
    // SAFETY: the shim runs rtcInitIntersectContext, which writes every field (flags, filter,
    // instID[..]; this Embree has no instStackSize/minWidth fields, as the bindgen layout
    // shows), then sets the flags; so the context is fully initialised afterwards.
    unsafe {
        sys::penumbra_init_context(ctx.as_mut_ptr(), flags);
        ctx.assume_init()
    }
}

/// Embree's packet valid masks must be aligned like the packet.
#[repr(C, align(32))]
struct Valid8([i32; 8]);
#[repr(C, align(64))]
struct Valid16([i32; 16]);

macro_rules! packet_queries {
    ($n:literal, $valid:ident, $rayhit:ident, $ray:ident, $isect:ident, $occl:ident,
     $intersect:ident, $try_intersect:ident, $occluded:ident, $try_occluded:ident) => {
        /// Closest hits of up to
        #[doc = concat!(stringify!($n), " rays as one packet (`rtcIntersect", stringify!($n), "`).")]
        /// Lanes past `rays.len()` are inactive and come back `None`.
        ///
        /// # Panics
        #[doc = concat!("If `rays.len() > ", stringify!($n), "` or a ray is invalid.")]
        pub fn $intersect(&self, rays: &[Ray]) -> [Option<Hit>; $n] {
            match self.$try_intersect(rays) {
                Ok(h) => h,
                Err(e) => panic!(concat!(stringify!($intersect), ": {}"), e),
            }
        }

        /// Like
        #[doc = concat!("[`Scene::", stringify!($intersect), "`]")]
        /// but returns an error for an invalid ray or too many rays.
        pub fn $try_intersect(&self, rays: &[Ray]) -> Result<[Option<Hit>; $n], EmbreeError> {
            if rays.len() > $n {
                return Err(EmbreeError::InvalidInput(format!(
                    "{} rays for a {}-wide packet",
                    rays.len(),
                    $n
                )));
            }
            if rays.is_empty() {
                return Ok([None; $n]);
            }
            let mut valid = $valid([0; $n]);
            // SAFETY: the packet is plain floats and integers, for which all-zero is valid.
            let mut rh: sys::$rayhit = unsafe { std::mem::zeroed() };
            for (i, ray) in rays.iter().enumerate() {
                ray.validate()?;
                let r = ray.to_raw();
                rh.ray.org_x[i] = r.org_x;
                rh.ray.org_y[i] = r.org_y;
                rh.ray.org_z[i] = r.org_z;
                rh.ray.tnear[i] = r.tnear;
                rh.ray.dir_x[i] = r.dir_x;
                rh.ray.dir_y[i] = r.dir_y;
                rh.ray.dir_z[i] = r.dir_z;
                rh.ray.tfar[i] = r.tfar;
                rh.ray.mask[i] = r.mask;
                rh.hit.geomID[i] = INVALID_GEOMETRY_ID;
                rh.hit.instID[0][i] = INVALID_GEOMETRY_ID;
                // Embree reads -1 as active; 1 would be ignored.
                valid.0[i] = -1;
            }
            let mut ctx = context(sys::RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT);
            // SAFETY: committed scene; `valid` and `rh` are aligned as Embree requires
            // (repr(align) on both), fully initialised, and live across the call; inactive
            // lanes are masked out by `valid`.
            unsafe { sys::$isect(valid.0.as_ptr(), self.scene.raw, &mut ctx, &mut rh) };
            let mut out = [None; $n];
            for (i, slot) in out.iter_mut().enumerate().take(rays.len()) {
                if rh.hit.geomID[i] != INVALID_GEOMETRY_ID {
                    *slot = Some(Hit {
                        t: rh.ray.tfar[i],
                        u: rh.hit.u[i],
                        v: rh.hit.v[i],
                        ng: [rh.hit.Ng_x[i], rh.hit.Ng_y[i], rh.hit.Ng_z[i]],
                        geom_id: rh.hit.geomID[i],
                        prim_id: rh.hit.primID[i],
                    });
                }
            }
            Ok(out)
        }

        /// Occlusion of up to
        #[doc = concat!(stringify!($n), " rays as one packet (`rtcOccluded", stringify!($n), "`):")]
        /// `out[i]` is set for `i < rays.len()`; the rest of `out` is left alone.
        ///
        /// # Panics
        #[doc = concat!("If `rays.len() > ", stringify!($n), "`, `out` is shorter than `rays`, or a ray is invalid.")]
        pub fn $occluded(&self, rays: &[Ray], out: &mut [bool]) {
            if let Err(e) = self.$try_occluded(rays, out) {
                panic!(concat!(stringify!($occluded), ": {}"), e);
            }
        }

        /// Like
        #[doc = concat!("[`Scene::", stringify!($occluded), "`]")]
        /// but returns an error instead of panicking (then `out` is unchanged).
        pub fn $try_occluded(&self, rays: &[Ray], out: &mut [bool]) -> Result<(), EmbreeError> {
            if rays.len() > $n || out.len() < rays.len() {
                return Err(EmbreeError::InvalidInput(format!(
                    "{} rays, {} outputs for a {}-wide packet",
                    rays.len(),
                    out.len(),
                    $n
                )));
            }
            if rays.is_empty() {
                return Ok(());
            }
            let mut valid = $valid([0; $n]);
            // SAFETY: plain floats and integers, for which all-zero is valid.
            let mut rp: sys::$ray = unsafe { std::mem::zeroed() };
            for (i, ray) in rays.iter().enumerate() {
                ray.validate()?;
                let r = ray.to_raw();
                rp.org_x[i] = r.org_x;
                rp.org_y[i] = r.org_y;
                rp.org_z[i] = r.org_z;
                rp.tnear[i] = r.tnear;
                rp.dir_x[i] = r.dir_x;
                rp.dir_y[i] = r.dir_y;
                rp.dir_z[i] = r.dir_z;
                rp.tfar[i] = r.tfar;
                rp.mask[i] = r.mask;
                valid.0[i] = -1;
            }
            let mut ctx = context(sys::RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT);
            // SAFETY: as for the intersect packet: aligned, initialised, live, masked.
            unsafe { sys::$occl(valid.0.as_ptr(), self.scene.raw, &mut ctx, &mut rp) };
            for (i, o) in out.iter_mut().enumerate().take(rays.len()) {
                *o = rp.tfar[i] == f32::NEG_INFINITY;
            }
            Ok(())
        }
    };
}

impl Scene {
    /// The device this scene was built on.
    pub fn device(&self) -> &Device {
        &self.scene.device
    }

    /// Bounds of the whole scene (`rtcGetSceneBounds`).
    pub fn bounds(&self) -> Bounds {
        let mut b = sys::RTCBounds::default();
        // SAFETY: committed scene; `b` is a properly aligned RTCBounds (repr(align(16))).
        unsafe { sys::rtcGetSceneBounds(self.scene.raw, &mut b) };
        Bounds {
            lower: [b.lower_x, b.lower_y, b.lower_z],
            upper: [b.upper_x, b.upper_y, b.upper_z],
        }
    }

    /// The closest hit along `ray`, if any (`rtcIntersect1`).
    ///
    /// # Panics
    /// If the ray is invalid; see [`Scene::try_intersect1`].
    pub fn intersect1(&self, ray: &Ray) -> Option<Hit> {
        match self.try_intersect1(ray) {
            Ok(h) => h,
            Err(e) => panic!("intersect1: {e}"),
        }
    }

    /// Like [`Scene::intersect1`], but an invalid ray is an error.
    pub fn try_intersect1(&self, ray: &Ray) -> Result<Option<Hit>, EmbreeError> {
        ray.validate()?;
        let mut rh = sys::RTCRayHit {
            ray: ray.to_raw(),
            hit: sys::RTCHit {
                geomID: INVALID_GEOMETRY_ID,
                primID: INVALID_GEOMETRY_ID,
                instID: [INVALID_GEOMETRY_ID],
                ..Default::default()
            },
        };
        let mut ctx = context(sys::RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT);
        // SAFETY: committed scene; `rh` (16-byte aligned, fully initialised) and `ctx` live
        // across the call.
        unsafe { sys::rtcIntersect1(self.scene.raw, &mut ctx, &mut rh) };
        Ok((rh.hit.geomID != INVALID_GEOMETRY_ID).then_some(Hit {
            t: rh.ray.tfar,
            u: rh.hit.u,
            v: rh.hit.v,
            ng: [rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z],
            geom_id: rh.hit.geomID,
            prim_id: rh.hit.primID,
        }))
    }

    /// Whether anything lies on `ray` within `[tnear, tfar]` (`rtcOccluded1`).
    ///
    /// # Panics
    /// If the ray is invalid; see [`Scene::try_occluded1`].
    pub fn occluded1(&self, ray: &Ray) -> bool {
        match self.try_occluded1(ray) {
            Ok(o) => o,
            Err(e) => panic!("occluded1: {e}"),
        }
    }

    /// Like [`Scene::occluded1`], but an invalid ray is an error.
    pub fn try_occluded1(&self, ray: &Ray) -> Result<bool, EmbreeError> {
        ray.validate()?;
        let mut r = ray.to_raw();
        let mut ctx = context(sys::RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT);
        // SAFETY: committed scene; `r` (16-byte aligned, initialised) and `ctx` live across
        // the call.
        unsafe { sys::rtcOccluded1(self.scene.raw, &mut ctx, &mut r) };
        Ok(r.tfar == f32::NEG_INFINITY)
    }

    packet_queries!(
        8,
        Valid8,
        RTCRayHit8,
        RTCRay8,
        rtcIntersect8,
        rtcOccluded8,
        intersect8,
        try_intersect8,
        occluded8,
        try_occluded8
    );
    packet_queries!(
        16,
        Valid16,
        RTCRayHit16,
        RTCRay16,
        rtcIntersect16,
        rtcOccluded16,
        intersect16,
        try_intersect16,
        occluded16,
        try_occluded16
    );

    /// The number of triangle `prim` of geometry `geom`, unique in the scene, for
    /// [`ShadowRay::excluding`]; [`NO_EXCLUSION`] when there is no such triangle.
    pub fn triangle_key(&self, geom: u32, prim: u32) -> u32 {
        let Some(&base) = self.geom_base.get(geom as usize) else {
            return NO_EXCLUSION;
        };
        let next = self
            .geom_base
            .get(geom as usize + 1)
            .copied()
            .unwrap_or(self.triangle_total);
        match base.checked_add(prim) {
            Some(k) if base != NO_EXCLUSION && k < next => k,
            _ => NO_EXCLUSION,
        }
    }

    /// As [`Scene::occluded_stream`], but a ray made with [`ShadowRay::excluding`] never
    /// hits the triangle it names (an Embree context filter in the C shim): a shadow ray
    /// leaving a receiver must not be stopped by the receiver's own triangle, which Embree's
    /// f32 intersection reports near the ray's start when the triangle is large against f32
    /// precision. Other hits count as in `occluded_stream`. The scene must have been built
    /// with [`SceneBuilder::set_context_filter`], or nothing is excluded.
    pub fn occluded_stream_excluding(&self, rays: &mut [ShadowRay], coherent: bool) {
        let flags = if coherent {
            sys::RTC_INTERSECT_CONTEXT_FLAG_COHERENT
        } else {
            sys::RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT
        };
        let mut ext = sys::PenumbraExcludeContext {
            context: context(flags),
            geom_base: self.geom_base.as_ptr(),
            geom_count: self.geom_base.len() as u32,
        };
        if !self.context_filter {
            // No filter support in this scene: nothing can be excluded (see the doc).
            return self.occluded_stream(rays, coherent);
        }
        ext.context.filter = Some(sys::penumbra_exclude_filter);
        for chunk in rays.chunks_mut(u32::MAX as usize) {
            // SAFETY: as in `occluded_stream`. The context is the first field of the
            // repr(C) extension that the filter (plain C, never unwinds) casts it back to;
            // `geom_base` points at `geom_count` u32s owned by `self`, alive and unchanged
            // across the call. Embree calls the filter only where the scene was committed
            // with RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION (`set_context_filter`).
            unsafe {
                sys::rtcOccluded1M(
                    self.scene.raw,
                    &mut ext.context,
                    chunk.as_mut_ptr() as *mut sys::RTCRay,
                    chunk.len() as u32,
                    std::mem::size_of::<sys::RTCRay>(),
                )
            };
        }
    }

    /// Traces a stream of shadow rays in place (`rtcOccluded1M`); read the answers back with
    /// [`ShadowRay::is_occluded`]. `coherent` selects `RTC_INTERSECT_CONTEXT_FLAG_COHERENT`
    /// (rays with nearby origins and similar directions, e.g. one receiver point towards the
    /// samples of a light). Allocates nothing.
    ///
    /// An occluded ray's `tfar` becomes `-inf`, so tracing a stream twice without rebuilding
    /// its rays reports the occluded ones again and the others as before.
    pub fn occluded_stream(&self, rays: &mut [ShadowRay], coherent: bool) {
        let flags = if coherent {
            sys::RTC_INTERSECT_CONTEXT_FLAG_COHERENT
        } else {
            sys::RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT
        };
        let mut ctx = context(flags);
        // rtcOccluded1M takes a u32 count.
        for chunk in rays.chunks_mut(u32::MAX as usize) {
            // SAFETY: committed scene; `ShadowRay` is repr(transparent) over RTCRay, so the
            // chunk is `chunk.len()` contiguous, 16-byte aligned, initialised RTCRays with
            // stride size_of::<RTCRay>(), borrowed mutably for the call.
            unsafe {
                sys::rtcOccluded1M(
                    self.scene.raw,
                    &mut ctx,
                    chunk.as_mut_ptr() as *mut sys::RTCRay,
                    chunk.len() as u32,
                    std::mem::size_of::<sys::RTCRay>(),
                )
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_match_the_c_compiler() {
        let rust = [
            (
                std::mem::size_of::<sys::RTCIntersectContext>(),
                std::mem::align_of::<sys::RTCIntersectContext>(),
            ),
            (
                std::mem::size_of::<sys::RTCRay>(),
                std::mem::align_of::<sys::RTCRay>(),
            ),
            (
                std::mem::size_of::<sys::RTCRayHit>(),
                std::mem::align_of::<sys::RTCRayHit>(),
            ),
            (
                std::mem::size_of::<sys::RTCRay8>(),
                std::mem::align_of::<sys::RTCRay8>(),
            ),
            (
                std::mem::size_of::<sys::RTCRayHit8>(),
                std::mem::align_of::<sys::RTCRayHit8>(),
            ),
            (
                std::mem::size_of::<sys::RTCRay16>(),
                std::mem::align_of::<sys::RTCRay16>(),
            ),
            (
                std::mem::size_of::<sys::RTCRayHit16>(),
                std::mem::align_of::<sys::RTCRayHit16>(),
            ),
            (
                std::mem::size_of::<sys::RTCBounds>(),
                std::mem::align_of::<sys::RTCBounds>(),
            ),
        ];
        for (which, &(size, align)) in rust.iter().enumerate() {
            // SAFETY: a pure function of its integer arguments.
            let (c_size, c_align) = unsafe {
                (
                    sys::penumbra_layout(which as i32, 0),
                    sys::penumbra_layout(which as i32, 1),
                )
            };
            assert_eq!((size, align), (c_size, c_align), "structure #{which}");
        }
        assert_eq!(std::mem::align_of::<sys::RTCRay>(), 16);
        assert_eq!(std::mem::align_of::<sys::RTCRayHit8>(), 32);
        assert_eq!(std::mem::align_of::<sys::RTCRayHit16>(), 64);
        assert_eq!(std::mem::size_of::<ShadowRay>(), 48);
        assert_eq!(std::mem::align_of::<ShadowRay>(), 16);
        assert_eq!(std::mem::align_of::<Valid8>(), 32);
        assert_eq!(std::mem::align_of::<Valid16>(), 64);
    }

    #[test]
    fn invalid_geometry_id_matches_c() {
        // SAFETY: a pure function.
        assert_eq!(
            unsafe { sys::penumbra_invalid_geometry_id() },
            INVALID_GEOMETRY_ID
        );
    }

    #[test]
    fn context_flags_are_set() {
        let c = context(sys::RTC_INTERSECT_CONTEXT_FLAG_COHERENT);
        assert_eq!(c.flags, sys::RTC_INTERSECT_CONTEXT_FLAG_COHERENT);
        assert!(c.filter.is_none());
        assert_eq!(c.instID, [INVALID_GEOMETRY_ID]);
    }

    #[test]
    fn error_codes_have_names() {
        assert_eq!(ErrorCode::from_raw(sys::RTC_ERROR_NONE), None);
        assert_eq!(
            ErrorCode::from_raw(sys::RTC_ERROR_INVALID_ARGUMENT)
                .unwrap()
                .to_string(),
            "RTC_ERROR_INVALID_ARGUMENT"
        );
        assert_eq!(ErrorCode::from_raw(77), Some(ErrorCode::Other(77)));
    }

    #[test]
    fn device_errors_reach_the_callback_and_check() {
        let device = Device::new().unwrap();
        // Provoke an error through the raw API: an index buffer in a float format. (Not an
        // out-of-range geometry ID: Debian's Embree keeps its assertions and aborts on that.)
        // SAFETY: valid device; the geometry is released below; Embree rejects the buffer with
        // a device error and allocates nothing.
        unsafe {
            let g = sys::rtcNewGeometry(device.inner.raw, sys::RTC_GEOMETRY_TYPE_TRIANGLE);
            device.inner.check("rtcNewGeometry").unwrap();
            sys::rtcSetNewGeometryBuffer(
                g,
                sys::RTC_BUFFER_TYPE_INDEX,
                0,
                sys::RTC_FORMAT_FLOAT3,
                12,
                1,
            );
            sys::rtcReleaseGeometry(g);
        }
        let err = device.inner.check("rtcSetNewGeometryBuffer").unwrap_err();
        match err {
            EmbreeError::Device { code, message, .. } => {
                // Embree 3.13.5 says RTC_ERROR_INVALID_OPERATION ("invalid index buffer
                // format"); either code would be reasonable.
                assert!(
                    matches!(
                        code,
                        ErrorCode::InvalidOperation | ErrorCode::InvalidArgument
                    ),
                    "{code}"
                );
                assert!(!message.is_empty());
            }
            other => panic!("unexpected {other:?}"),
        }
        // The error is consumed.
        device.inner.check("nothing").unwrap();
    }

    #[test]
    fn ray_validation() {
        let ok = Ray::new([0.0; 3], [0.0, 0.0, 1.0], 0.0, f32::INFINITY);
        assert!(ok.validate().is_ok());
        let bad = [
            Ray {
                org: [f32::NAN, 0.0, 0.0],
                ..ok
            },
            Ray {
                org: [f32::INFINITY, 0.0, 0.0],
                ..ok
            },
            Ray {
                dir: [0.0, f32::NAN, 0.0],
                ..ok
            },
            Ray {
                dir: [0.0; 3],
                ..ok
            },
            Ray { tnear: -1.0, ..ok },
            Ray {
                tnear: f32::NAN,
                ..ok
            },
            Ray {
                tfar: f32::NAN,
                ..ok
            },
            Ray {
                tnear: 2.0,
                tfar: 1.0,
                ..ok
            },
        ];
        for r in bad {
            assert!(
                matches!(r.validate(), Err(EmbreeError::InvalidRay(_))),
                "{r:?}"
            );
        }
        assert!(ShadowRay::try_new([0.0; 3], [0.0; 3], 0.0, 1.0).is_err());
        assert!(!ShadowRay::new([0.0; 3], [1.0, 0.0, 0.0], 0.0, 1.0).is_occluded());
    }

    #[test]
    fn device_and_scene_are_send_sync() {
        fn check<T: Send + Sync>() {}
        check::<Device>();
        check::<Scene>();
        check::<ShadowRay>();
    }
}
