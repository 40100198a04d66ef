//! Building a scene: triangle meshes and lamp capsules copied into Embree-owned buffers,
//! validated, then committed into a [`Scene`].

#![allow(unsafe_code)]

use super::*;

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
pub(super) struct RawScene {
    pub(super) raw: sys::RTCScene,
    pub(super) device: Device,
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
