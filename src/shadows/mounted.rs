//! Lights mounted on surfaces (docs/design.md, "Receivers, their offset and surfaces
//! that hold a light"): a triangle whose plane holds the light
//! (a strip flush with a ceiling, lying in a floor, set into a box face) does not hide it.
//!
//! Sampled shadow rays end [`super::sampled::SHADOW_EPSILON`] short of the light, so they never
//! meet such a surface; the analytic side drops the triangle from the light's occluders.
//! "Holds" allows for the f32 vertices: a face meant to contain the light lies within a few
//! f32 ulps of it, on either side, and would otherwise hide all of it or none of it by the
//! chance of rounding.

use glam::DVec3;
use rayon::prelude::*;

use crate::light::LinearLight;
use crate::visibility::Occluders;

/// Distance, relative to the largest coordinate involved, within which a triangle's plane
/// holds a light endpoint: 16 f32 roundings (1e-6), many times the rounding of an f32 vertex
/// (6e-8 of its coordinates), far below any deliberate gap between a light and a surface.
pub const HOLD_TOLERANCE: f64 = 16.0 * f32::EPSILON as f64 / 2.0;

/// Whether the plane of `t` (relative to the same origin as `a` and `b`) holds both light
/// endpoints `a` and `b` to within [`HOLD_TOLERANCE`].
pub fn holds(t: &[DVec3; 3], a: DVec3, b: DVec3) -> bool {
    let n = (t[1] - t[0]).cross(t[2] - t[0]);
    let len = n.length();
    if !(len > 0.0) || !len.is_finite() {
        return false;
    }
    let n = n / len;
    let scale = t
        .iter()
        .chain([&a, &b])
        .map(|p| p.abs().max_element())
        .fold(0.0, f64::max);
    let tol = HOLD_TOLERANCE * scale;
    n.dot(a - t[0]).abs() <= tol && n.dot(b - t[0]).abs() <= tol
}

/// `occ` without the triangles whose plane holds `light`. A closed mesh that loses a
/// triangle is marked open, so that back-face culling does not rely on the missing face.
pub fn without_holders(mut occ: Occluders, light: &LinearLight) -> Occluders {
    let (a, b) = (light.a - occ.origin, light.b - occ.origin);
    let keep: Vec<bool> = occ.tris.par_iter().map(|t| !holds(t, a, b)).collect();
    if keep.iter().all(|&k| k) {
        return occ;
    }
    let mut k = keep.iter();
    let mut m = keep.iter();
    for (t, &kept) in occ.mesh_of.iter().zip(&keep) {
        if !kept {
            if let Some(o) = occ.orientation.get_mut(*t as usize) {
                *o = None;
            }
        }
    }
    occ.tris.retain(|_| *k.next().unwrap_or(&true));
    occ.mesh_of.retain(|_| *m.next().unwrap_or(&true));
    if let Some(face) = occ.face.as_mut() {
        let mut f = keep.iter();
        face.retain(|_| *f.next().unwrap_or(&true));
    }
    occ
}

/// Whether every triangle of `occ` holds `union` exactly when it holds each of `members`
/// (see `holds`): then dropping the union's holders drops each member's, and one clipper
/// of the union answers for them all (`groups`). Each test's tolerance is relative to its
/// own coordinates, so a face tilted through one light of a row can hold that light and not
/// the whole row: such a row is answered light by light.
pub fn same_holders(occ: &Occluders, union: &LinearLight, members: &[&LinearLight]) -> bool {
    let o = occ.origin;
    let (ua, ub) = (union.a - o, union.b - o);
    let ends: Vec<(DVec3, DVec3)> = members.iter().map(|l| (l.a - o, l.b - o)).collect();
    occ.tris.par_iter().all(|t| {
        let u = holds(t, ua, ub);
        ends.iter().all(|&(a, b)| holds(t, a, b) == u)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_face_through_the_light_holds_it_and_a_gap_does_not() {
        let t = [
            DVec3::new(-2.0, -0.3f32 as f64, 0.0),
            DVec3::new(2.0, -0.3f32 as f64, 0.0),
            DVec3::new(0.0, -0.3f32 as f64, 3.0),
        ];
        let (a, b) = (DVec3::new(-0.2, -0.3, 0.4), DVec3::new(0.2, -0.3, 0.4));
        assert!(holds(&t, a, b));
        let gap = DVec3::new(0.0, 1e-4, 0.0);
        assert!(!holds(&t, a + gap, b + gap));
        assert!(!holds(&t, a, b + gap));
    }
}
