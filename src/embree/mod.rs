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
//! One Embree object a file: `error.rs` (error codes, [`EmbreeError`]), `device.rs`
//! ([`Device`] and its error callback), `builder.rs` ([`SceneBuilder`]: meshes, lamps,
//! commit), `rays.rs` ([`Ray`], [`Hit`], [`ShadowRay`] and their validation), `scene.rs`
//! ([`Scene`]: single rays, packets, streams, the context filter); `sys.rs` holds the
//! private bindgen bindings.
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

mod builder;
mod device;
mod error;
mod rays;
mod scene;
mod sys;

pub use builder::*;
pub use device::*;
pub use error::*;
pub use rays::*;
pub use scene::*;

use std::ffi::{c_char, c_void, CStr, CString};
use std::fmt;
use std::mem::MaybeUninit;
use std::sync::{Arc, Mutex};

/// The [`Scene::triangle_key`] of no triangle: a [`ShadowRay`] with it excludes nothing.
pub const NO_EXCLUSION: u32 = u32::MAX;

/// The geometry ID Embree reports for "no hit" (`RTC_INVALID_GEOMETRY_ID`, a macro bindgen
/// omits). A unit test checks it against the C shim's value.
pub const INVALID_GEOMETRY_ID: u32 = u32::MAX;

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
