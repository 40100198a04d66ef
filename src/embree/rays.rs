//! Rays, hits and shadow rays, each validated when built or traced.

#![allow(unsafe_code)]

use super::*;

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

    pub(super) fn to_raw(self) -> sys::RTCRay {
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
