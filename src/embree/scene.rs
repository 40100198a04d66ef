//! The committed scene and its queries: single rays, 8- and 16-wide packets and ray
//! streams, with the context filter that excludes a receiver's own triangle.

#![allow(unsafe_code)]

use super::*;

/// Axis-aligned bounds of a scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Minimum corner.
    pub lower: [f32; 3],
    /// Maximum corner.
    pub upper: [f32; 3],
}

/// A committed scene: immutable, queryable from any number of threads at once. Keeps its
/// device alive.
pub struct Scene {
    pub(super) scene: RawScene,
    /// See [`SceneBuilder`]'s field of the same name.
    pub(super) geom_base: Vec<u32>,
    /// Triangles in all (below [`NO_EXCLUSION`], checked as they are added).
    pub(super) triangle_total: u32,
    /// Committed with `RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION`: Embree asserts (aborts)
    /// when a context filter meets a scene without it, so the filter is passed only then.
    pub(super) context_filter: bool,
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
pub(super) fn context(flags: sys::RTCIntersectContextFlags) -> sys::RTCIntersectContext {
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
pub(super) struct Valid8([i32; 8]);
#[repr(C, align(64))]
pub(super) struct Valid16([i32; 16]);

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
