//! Where the light's axis line meets the geometry: how a triangle meets it (the axis
//! crossings answer receivers on the axis, and edge-on triangles cast no shadow), how close
//! a segment comes to it, and the visible set of a receiver on the axis itself (the paper's
//! section 3.3.1 leaves theta undefined there).
//!
//! Frame: the light's (`frame`), light from z = -1 to z = +1 on the z axis. Convention for
//! triangles in a plane that contains the axis (edge-on to the light): they have zero width
//! in theta and cast no shadow. This agrees with Embree, whose watertight test misses a ray
//! lying in a triangle's plane, and differs from the exact answer only on the half-plane of
//! receivers at that one theta (a set of measure zero).

use glam::DVec3;

use super::intervals::subtract;

/// How a triangle meets the light's axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AxisContact {
    /// Its plane contains the axis: edge-on, no shadow by convention.
    EdgeOn,
    /// The axis line meets it at height z (pierced, through an edge, or at a vertex).
    At(f64),
    /// The axis line misses it.
    None,
}

/// Where on the triangle the axis point O of a contact lies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Contact {
    /// Strictly inside.
    Inside,
    /// On edge k (from vertex k to k + 1), strictly between its ends.
    Edge,
    /// At vertex k.
    Vertex,
}

/// The z component of the cross product of a and b: twice the signed area of the
/// projected triangle (origin, a, b), positive when b is counter-clockwise of a.
#[inline]
pub(crate) fn cross2(a: DVec3, b: DVec3) -> f64 {
    a.x * b.y - a.y * b.x
}

/// How triangle `t` (frame coordinates) meets the axis line.
pub fn axis_contact(t: &[DVec3; 3]) -> AxisContact {
    classify(t).0
}

/// The axis contact, and the point O on the axis with the kind of contact:
/// (contact, Some((O, k, kind))) where kind is strictly inside (k unused), on edge k
/// (from vertex k to k+1), or vertex k when O equals it.
pub(crate) fn classify(t: &[DVec3; 3]) -> (AxisContact, Option<(DVec3, usize, Contact)>) {
    let o = [cross2(t[0], t[1]), cross2(t[1], t[2]), cross2(t[2], t[0])];
    if o.iter().all(|&v| v == 0.0) {
        return (AxisContact::EdgeOn, None);
    }
    for (k, v) in t.iter().enumerate() {
        if v.x == 0.0 && v.y == 0.0 {
            return (AxisContact::At(v.z), Some((*v, k, Contact::Vertex)));
        }
    }
    let area2 = o[0] + o[1] + o[2];
    if (o[0] > 0.0 && o[1] > 0.0 && o[2] > 0.0) || (o[0] < 0.0 && o[1] < 0.0 && o[2] < 0.0) {
        // Barycentric coordinates of the origin in the projection: lambda_i = o_(i+1)/area2.
        let l = [o[1] / area2, o[2] / area2, o[0] / area2];
        let z = l[0] * t[0].z + l[1] * t[1].z + l[2] * t[2].z;
        let p = DVec3::new(0.0, 0.0, z);
        return (AxisContact::At(z), Some((p, 0, Contact::Inside)));
    }
    for k in 0..3 {
        let (a, b) = (t[k], t[(k + 1) % 3]);
        // Origin on the projected edge k, strictly between its ends, and the other two
        // orientations agreeing (so the origin is on the triangle's boundary).
        let others = [o[(k + 1) % 3], o[(k + 2) % 3]];
        let same = (others[0] >= 0.0 && others[1] >= 0.0) || (others[0] <= 0.0 && others[1] <= 0.0);
        if o[k] == 0.0 && same && a.x * b.x + a.y * b.y < 0.0 {
            let d = b - a;
            let tt = -(a.x * d.x + a.y * d.y) / (d.x * d.x + d.y * d.y);
            let z = a.z + tt * d.z;
            return (
                AxisContact::At(z),
                Some((DVec3::new(0.0, 0.0, z), k, Contact::Edge)),
            );
        }
    }
    (AxisContact::None, None)
}

/// The triangles of `tris` (frame coordinates) that can cast a shadow, in order, with the
/// heights where the axis line meets them (for receivers on the axis) and the number of
/// edge-on triangles dropped (no shadow, by the convention above): what every
/// whole-triangle clipper keeps of a light's occluders.
pub(crate) fn drop_edge_on(tris: Vec<[DVec3; 3]>) -> (Vec<[DVec3; 3]>, Vec<f64>, usize) {
    let mut kept = Vec::with_capacity(tris.len());
    let mut axis_hits = Vec::new();
    let mut edge_on = 0;
    for t in tris {
        match axis_contact(&t) {
            AxisContact::EdgeOn => {
                edge_on += 1;
                continue;
            }
            AxisContact::At(z) => axis_hits.push(z),
            AxisContact::None => {}
        }
        kept.push(t);
    }
    (kept, axis_hits, edge_on)
}

/// Distance from the axis of the closest point of segment a-b.
pub fn seg_r_min(a: DVec3, b: DVec3) -> f64 {
    seg_r2_min(a, b).sqrt()
}

/// Squared distance from the axis of the closest point of segment a-b.
#[inline]
pub fn seg_r2_min(a: DVec3, b: DVec3) -> f64 {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let dd = dx * dx + dy * dy;
    let t = if dd > 0.0 {
        (-(a.x * dx + a.y * dy) / dd).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (x, y) = (a.x + t * dx, a.y + t * dy);
    x * x + y * y
}

/// The receiver on the light's axis: the light is seen end-on, and an occluder crossing the
/// axis between the receiver and the light hides all of the light beyond the crossing.
/// `axis_hits` are the heights of the occluders' `AxisContact::At`; `out` gets the visible
/// frame z intervals.
pub(crate) fn visible_on_axis(
    z_p: f64,
    axis_hits: impl Iterator<Item = f64>,
    out: &mut Vec<[f64; 2]>,
) {
    out.clear();
    out.push([-1.0, 1.0]);
    if z_p.abs() <= 1.0 {
        // On the light itself: no meaningful shadow; the closed form gives 0 there.
        return;
    }
    for z in axis_hits {
        if out.is_empty() {
            break;
        }
        if z_p > 1.0 && z < z_p {
            subtract(out, -1.0, z.min(1.0));
        } else if z_p < -1.0 && z > z_p {
            subtract(out, z.max(-1.0), 1.0);
        }
    }
}
