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
    distances(t, a, b).is_some_and(|(da, db, tol)| da.abs() <= tol && db.abs() <= tol)
}

/// The signed distances of `a` and `b` from the plane of `t`, and the hold tolerance of
/// the three (`holds`); None for a degenerate triangle, which holds nothing.
fn distances(t: &[DVec3; 3], a: DVec3, b: DVec3) -> Option<(f64, f64, f64)> {
    let n = (t[1] - t[0]).cross(t[2] - t[0]);
    let len = n.length();
    if !(len > 0.0) || !len.is_finite() {
        return None;
    }
    let n = n / len;
    let scale = t
        .iter()
        .chain([&a, &b])
        .map(|p| p.abs().max_element())
        .fold(0.0, f64::max);
    Some((n.dot(a - t[0]), n.dot(b - t[0]), HOLD_TOLERANCE * scale))
}

/// Whether the plane of `t` has both `a` and `b` strictly on one side, each farther than
/// four hold tolerances of the three: then it holds no light whose ends lie on the
/// segment [a, b] to `groups::COLLINEAR_TOL` of its length. Such a light's ends are within
/// the segment's bounding box (to that 1e-12), so their hold tolerance is at most the
/// segment's (`holds` scales it by the largest coordinate); their distances from the plane
/// are convex combinations of those of a and b, so at least the smaller, less the 1e-12
/// and a few f64 roundings of the coordinates, both far below the three tolerances of
/// margin. Nor does it hold [a, b] itself.
fn clear_of(t: &[DVec3; 3], a: DVec3, b: DVec3) -> bool {
    distances(t, a, b)
        .is_some_and(|(da, db, tol)| (da > 0.0) == (db > 0.0) && da.abs().min(db.abs()) > 4.0 * tol)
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
        // Most faces are far from the row: they hold neither it nor a light of it.
        if clear_of(t, ua, ub) {
            return true;
        }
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

    proptest::proptest! {
        /// A face that `same_holders` passes without the full test (`clear_of`) holds
        /// neither the row nor any light on it: faces tilted about a line near the row, at
        /// distances from 1e-9 to 1e-3 of the coordinates (the hold tolerance is 1e-6), the
        /// lights' ends anywhere along the row and off its line by up to COLLINEAR_TOL.
        #[test]
        fn a_face_clear_of_a_row_holds_none_of_its_lights(
            off in -9.0f64..-3.0,
            sign in proptest::bool::ANY,
            tilt in -1e-5f64..1e-5,
            turn in 0.0f64..std::f64::consts::TAU,
            cuts in proptest::collection::vec(0.0f64..1.0, 2..8),
            wobble in proptest::collection::vec(-1.0f64..1.0, 8),
        ) {
            let (ua, ub) = (DVec3::new(-3.0, 2.0, 1.0), DVec3::new(5.0, 2.0, 1.0));
            let d = if sign { 10f64.powf(off) } else { -(10f64.powf(off)) } * 5.0;
            // A plane through the line y = 2 + d, z = 1 (offset along its normal) turned
            // about it, tilted along x so that the distance varies along the row.
            let normal = DVec3::new(tilt, turn.cos(), turn.sin());
            let base = DVec3::new(1.0, 2.0, 1.0) + d * normal;
            let along = DVec3::new(1.0, -tilt * turn.cos(), -tilt * turn.sin());
            let across = normal.cross(along);
            let t = [base - 4.0 * along, base + 4.0 * along + across, base - across];
            let mut cuts = cuts;
            cuts.sort_by(f64::total_cmp);
            let slack = |k: usize| DVec3::new(0.0, wobble[k % 8], wobble[(k + 3) % 8]) * 8e-12;
            if clear_of(&t, ua, ub) {
                proptest::prop_assert!(!holds(&t, ua, ub));
                for (k, w) in cuts.windows(2).enumerate() {
                    let a = ua.lerp(ub, w[0]) + slack(2 * k);
                    let b = ua.lerp(ub, w[1]) + slack(2 * k + 1);
                    proptest::prop_assert!(!holds(&t, a, b));
                }
            }
        }
    }

    #[test]
    fn a_face_through_the_row_is_not_clear_of_it() {
        let t = [
            DVec3::new(-9.0, 2.0, 0.0),
            DVec3::new(9.0, 2.0, 0.0),
            DVec3::new(0.0, 2.0, 3.0),
        ];
        let (a, b) = (DVec3::new(-3.0, 2.0, 1.0), DVec3::new(5.0, 2.0, 1.0));
        assert!(!clear_of(&t, a, b));
        let up = DVec3::new(0.0, 1e-3, 0.0);
        assert!(clear_of(&t, a + up, b + up));
        // One end beyond the plane and one short of it: not clear, though both are far.
        assert!(!clear_of(&t, a + up, b - up));
    }
}
