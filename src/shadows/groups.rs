//! Lights that share one clipper: rows of collinear lights (strip lights end to end along a
//! ceiling, a light bar of several tubes).
//!
//! Visibility from a receiver x along a line does not depend on which part of the line
//! emits: the visible set of a light that lies on the segment [A, B] is the visible set of
//! [A, B] restricted to it. So the lights of a row are answered by one clipper built for
//! the segment that covers them all (their union light), queried once per receiver; each
//! light then takes its own part of the visible intervals and integrates them with its own
//! emission, colour and horizon clip (`analytic::irradiance`). One build instead of one a
//! light, and one walk of the buffer instead of one a light: the clips are those of the
//! occluders that meet the union's light triangle, about the sum of what each light would
//! clip, so what a row saves is mostly the build (measured in docs/results.md).
//!
//! Exact: a point of a light is a point of the union, and the union's clipper is exact for
//! every point of it. What could differ from one clipper per light is settled before a row
//! is formed:
//! - the lights must lie on one line to [`COLLINEAR_TOL`] of the row's length, so that the
//!   union passes through every point of every light (a light off the line by 1e-12 of the
//!   row answers for points that far from its own: below the 1e-9 to which the clippers
//!   agree with brute force);
//! - the surfaces that hold a light (`mounted`) must be the same for the union as for
//!   each light (`mounted::same_holders`), checked by the caller, which otherwise queries
//!   the lights one by one;
//! - back-face culling of the union culls a face only if it faces away from both of the
//!   union's ends, hence from every point of the line between them and from every light
//!   of the row: a subset of what each light alone would cull. The occluders gathered for
//!   the union (`analytic::occluders_for`) are a superset of each light's for the same
//!   reason (a plane with both union ends on one side has the whole row on that side).
//!
//! A row is not formed across a gap longer than [`MAX_GAP_OVER_LENGTH`] times the shorter
//! of the two lights beside it: the union's light triangle would then cover occluders that
//! shadow no light of the row, and its buffer would hold them for nothing.

use glam::DVec3;

use crate::light::LinearLight;

/// Distance from the row's line, relative to the row's length, within which a light's
/// endpoints count as on it: 1e-12, thousands of f64 roundings of coordinates given in
/// decimal (a row along a diagonal is not exactly collinear in f64), and far below the 1e-9
/// in the light parameter to which every clipper agrees with brute force.
pub const COLLINEAR_TOL: f64 = 1e-12;

/// The longest gap a row bridges, relative to the shorter of the two lights beside it.
pub const MAX_GAP_OVER_LENGTH: f64 = 0.5;

/// A set of lights answered by one clipper: `union` covers them all, and light
/// `members[k]` is the part `span[k]` of it, in the union's light parameter (from its own a
/// to its own b: `span[k][0] > span[k][1]` when it points the other way).
#[derive(Clone, Debug, PartialEq)]
pub struct LightGroup {
    /// Indices of the lights, in the scene's order.
    pub members: Vec<usize>,
    /// The segment covering them (a light of the first member's emission and colour; only
    /// its geometry is used, by the clipper).
    pub union: LinearLight,
    /// Per member, the union's light parameter at its a and at its b.
    pub span: Vec<[f64; 2]>,
}

impl LightGroup {
    /// A group of one light: its own clipper.
    pub fn single(index: usize, light: &LinearLight) -> LightGroup {
        LightGroup {
            members: vec![index],
            union: light.clone(),
            span: vec![[0.0, 1.0]],
        }
    }

    /// The group's light parameter at the world point `p` (on its line).
    fn param(union: &LinearLight, p: DVec3) -> f64 {
        let d = union.b - union.a;
        (p - union.a).dot(d) / d.length_squared()
    }

    /// Writes into `out` member `k`'s visible intervals (its own light parameter, sorted,
    /// disjoint, within [0, 1]) from the union's `visible` ones (the same, of the union).
    pub fn restrict(&self, k: usize, visible: &[[f64; 2]], out: &mut Vec<[f64; 2]>) {
        out.clear();
        let [c, d] = self.span[k];
        if self.members.len() == 1 {
            out.extend_from_slice(visible);
            return;
        }
        let (lo, hi) = (c.min(d), c.max(d));
        let len = hi - lo;
        if !(len > 0.0) {
            return;
        }
        for &[a, b] in visible {
            let (a, b) = (a.max(lo), b.min(hi));
            if b > a {
                let (s0, s1) = if c <= d {
                    ((a - c) / len, (b - c) / len)
                } else {
                    ((c - b) / len, (c - a) / len)
                };
                out.push([s0.clamp(0.0, 1.0), s1.clamp(0.0, 1.0)]);
            }
        }
        if c > d {
            out.reverse();
        }
    }
}

/// The lights in groups: rows of collinear lights with no gap longer than
/// `MAX_GAP_OVER_LENGTH` of a neighbour, and every other light alone, each group's members in
/// the scene's order; groups ordered by their first member. Every light is in exactly one
/// group.
pub fn collinear_groups(lights: &[LinearLight]) -> Vec<LightGroup> {
    let mut taken = vec![false; lights.len()];
    let mut groups = Vec::new();
    for i in 0..lights.len() {
        if taken[i] {
            continue;
        }
        taken[i] = true;
        let li = &lights[i];
        // The lights on i's line, not yet in a group.
        let on_line: Vec<usize> = (i + 1..lights.len())
            .filter(|&j| !taken[j] && on_line_of(li, &lights[j]))
            .collect();
        if on_line.is_empty() {
            groups.push(LightGroup::single(i, li));
            continue;
        }
        // Along i's line, by the start of each light's extent, then split at long gaps.
        let extent = |j: usize| {
            let (c, d) = (
                LightGroup::param(li, lights[j].a),
                LightGroup::param(li, lights[j].b),
            );
            [c.min(d), c.max(d)]
        };
        let mut row: Vec<(usize, [f64; 2])> = std::iter::once(i)
            .chain(on_line.iter().copied())
            .map(|j| (j, extent(j)))
            .collect();
        row.sort_by(|x, y| x.1[0].total_cmp(&y.1[0]).then(x.0.cmp(&y.0)));
        let mut runs: Vec<Vec<(usize, [f64; 2])>> = vec![vec![row[0]]];
        for &(j, e) in &row[1..] {
            let run = runs.last_mut().expect("runs start with one");
            let reach = run.iter().map(|r| r.1[1]).fold(f64::NEG_INFINITY, f64::max);
            let shorter = (e[1] - e[0]).min(run.last().map_or(0.0, |r| r.1[1] - r.1[0]));
            if e[0] - reach <= MAX_GAP_OVER_LENGTH * shorter {
                run.push((j, e));
            } else {
                runs.push(vec![(j, e)]);
            }
        }
        for run in runs {
            let mut members: Vec<usize> = run.iter().map(|r| r.0).collect();
            members.sort_unstable();
            for &j in &members {
                taken[j] = true;
            }
            groups.push(group_of(lights, members));
        }
    }
    groups.sort_by_key(|g| g.members[0]);
    groups
}

/// The group of `members` (on one line, sorted): its union from the smallest to the largest
/// extent along the first member's direction, and each member's span in it.
fn group_of(lights: &[LinearLight], members: Vec<usize>) -> LightGroup {
    let first = &lights[members[0]];
    if members.len() == 1 {
        return LightGroup::single(members[0], first);
    }
    let ends = members
        .iter()
        .flat_map(|&j| [lights[j].a, lights[j].b])
        .map(|p| (LightGroup::param(first, p), p));
    let (mut lo, mut hi) = ((f64::INFINITY, first.a), (f64::NEG_INFINITY, first.b));
    for (t, p) in ends {
        if t < lo.0 {
            lo = (t, p);
        }
        if t > hi.0 {
            hi = (t, p);
        }
    }
    let union = LinearLight {
        a: lo.1,
        b: hi.1,
        ..first.clone()
    };
    let span = members
        .iter()
        .map(|&j| {
            [
                LightGroup::param(&union, lights[j].a),
                LightGroup::param(&union, lights[j].b),
            ]
        })
        .collect();
    LightGroup {
        members,
        union,
        span,
    }
}

/// Whether both ends of `other` lie on the line of `light` within `COLLINEAR_TOL` of the
/// length of the two together.
fn on_line_of(light: &LinearLight, other: &LinearLight) -> bool {
    let d = light.b - light.a;
    let len = d.length();
    if !(len > 0.0) || !len.is_finite() {
        return false;
    }
    let u = d / len;
    let reach = [other.a, other.b]
        .iter()
        .map(|&p| (p - light.a).length())
        .fold(len, f64::max);
    let tol = COLLINEAR_TOL * reach;
    [other.a, other.b].iter().all(|&p| {
        let v = p - light.a;
        (v - u * v.dot(u)).length() <= tol
    }) && (other.b - other.a).length() > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::Emission;

    fn light(a: [f64; 3], b: [f64; 3]) -> LinearLight {
        LinearLight {
            a: DVec3::from(a),
            b: DVec3::from(b),
            color: [1.0; 3],
            intensity: 1.0,
            emission: Emission::Tube,
            radius: 0.0,
        }
    }

    #[test]
    fn a_row_end_to_end_is_one_group_and_a_parallel_row_another() {
        let lights = [
            light([0.0, 2.0, 0.0], [1.0, 2.0, 0.0]),
            light([0.0, 2.0, 1.0], [1.0, 2.0, 1.0]),
            // Reversed, and after a gap of 0.25 (shorter than half a light).
            light([2.25, 2.0, 0.0], [1.25, 2.0, 0.0]),
            light([1.25, 2.0, 1.0], [2.25, 2.0, 1.0]),
        ];
        let g = collinear_groups(&lights);
        assert_eq!(g.len(), 2, "{g:?}");
        assert_eq!(g[0].members, vec![0, 2]);
        assert_eq!(g[1].members, vec![1, 3]);
        assert_eq!(g[0].union.a, DVec3::new(0.0, 2.0, 0.0));
        assert_eq!(g[0].union.b, DVec3::new(2.25, 2.0, 0.0));
        let l = 2.25;
        assert_eq!(g[0].span[0], [0.0, 1.0 / l]);
        assert_eq!(g[0].span[1], [1.0, 1.25 / l]);
    }

    #[test]
    fn long_gaps_and_lines_apart_stay_apart() {
        let lights = [
            light([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
            // On the line but 0.6 beyond: more than half of either light.
            light([1.6, 0.0, 0.0], [2.6, 0.0, 0.0]),
            // Parallel, 1e-9 off the line: not collinear.
            light([3.0, 1e-9, 0.0], [4.0, 1e-9, 0.0]),
        ];
        let g = collinear_groups(&lights);
        assert_eq!(g.len(), 3, "{g:?}");
        assert!(g.iter().all(|g| g.members.len() == 1));
    }

    #[test]
    fn a_diagonal_row_given_in_decimals_is_collinear() {
        let lights = [
            light([0.1, 0.2, 0.3], [0.4, 0.5, 0.6]),
            light([0.5, 0.6, 0.7], [0.8, 0.9, 1.0]),
        ];
        let g = collinear_groups(&lights);
        assert_eq!(g.len(), 1, "{g:?}");
        assert_eq!(g[0].members, vec![0, 1]);
    }

    #[test]
    fn restrict_maps_each_member_its_own_part_in_its_own_direction() {
        let lights = [
            light([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
            light([2.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
        ];
        let g = collinear_groups(&lights);
        assert_eq!(g.len(), 1);
        // Visible on the union: [0.25, 0.75] (x in [0.5, 1.5]) and [0.875, 1] (x >= 1.75).
        let vis = [[0.25, 0.75], [0.875, 1.0]];
        let mut out = vec![];
        g[0].restrict(0, &vis, &mut out);
        assert_eq!(out, vec![[0.5, 1.0]]);
        // Light 1 runs from x = 2 (s = 0) to x = 1 (s = 1): visible x in [1.75, 2] is
        // s in [0, 0.25], x in [1, 1.5] is s in [0.5, 1].
        g[0].restrict(1, &vis, &mut out);
        assert_eq!(out, vec![[0.0, 0.25], [0.5, 1.0]]);
    }
}
