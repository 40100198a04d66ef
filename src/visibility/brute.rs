//! The brute-force reference: the light clip of `light_plane` against every triangle of
//! the scene, with no candidate selection and no culling. It is the oracle of the buffer's
//! and the conventional methods' tests and the "no acceleration" row of the comparisons;
//! its triangle clipper is the one the conventional methods share.

use glam::DVec3;

use super::axis::{drop_edge_on, visible_on_axis};
use super::counters::QueryCounters;
use super::frame::{to_light_parameter, LightFrame};
use super::intervals::subtract_within;
use super::light_plane::LightPlane;
use super::occluders::Occluders;
use crate::light::LinearLight;

/// The occluders of one light as the brute-force reference and every conventional method
/// see them: frame triangles (edge-on ones dropped: they cast no shadow by the convention
/// of `axis`), and the heights where the axis meets the rest.
#[derive(Debug)]
pub(crate) struct FrameTriangles {
    pub frame: LightFrame,
    pub tris: Vec<[DVec3; 3]>,
    pub axis_hits: Vec<f64>,
    /// Triangles offered before dropping.
    pub offered: usize,
    pub edge_on: usize,
}

impl FrameTriangles {
    /// The triangles of `occ` in the frame of `light`.
    pub fn new(light: &LinearLight, occ: &Occluders) -> FrameTriangles {
        let frame = LightFrame::new(light);
        let (all, _, _) = occ.in_frame(&frame, light, None);
        let (tris, axis_hits, edge_on) = drop_edge_on(all);
        FrameTriangles {
            frame,
            tris,
            axis_hits,
            offered: occ.len(),
            edge_on,
        }
    }
}

/// Every occluder of one light, in its frame.
#[derive(Debug)]
pub struct Brute(FrameTriangles);

impl Brute {
    /// Prepares the triangles of `occ` for `light` (edge-on ones dropped: they cast no
    /// shadow by the convention of `axis`).
    pub fn new(light: &LinearLight, occ: &Occluders) -> Brute {
        Brute(FrameTriangles::new(light, occ))
    }

    /// Prepares triangles already in `frame` (edge-on ones dropped).
    pub fn of_frame(frame: LightFrame, tris: Vec<[DVec3; 3]>) -> Brute {
        let offered = tris.len();
        let (tris, axis_hits, edge_on) = drop_edge_on(tris);
        Brute(FrameTriangles {
            frame,
            tris,
            axis_hits,
            offered,
            edge_on,
        })
    }

    /// The triangles it clips against (frame coordinates, edge-on ones dropped).
    pub fn triangles(&self) -> &[[DVec3; 3]] {
        &self.0.tris
    }

    /// Number of triangles it clips against (edge-on ones excluded).
    pub fn triangle_count(&self) -> usize {
        self.0.tris.len()
    }

    /// Visible intervals of the light parameter s in [0, 1] from world point `x` (see
    /// `VisibleSet::visible`). `tested` counts every triangle, `passed` those the light plane
    /// crosses.
    pub fn visible(&self, x: DVec3, out: &mut Vec<[f64; 2]>, c: &mut QueryCounters) {
        let t = &self.0;
        let p = t.frame.to_frame(x);
        c.receivers += 1;
        match LightPlane::of(p) {
            None => visible_on_axis(p.z, t.axis_hits.iter().copied(), out),
            Some(lp) => {
                c.tested += t.tris.len() as u64;
                clip_triangles(&lp, t.tris.iter(), out, c);
            }
        }
        to_light_parameter(out);
    }
}

/// The exact segment test against one light's occluders (`Occlusion` where no Embree
/// scene is at hand: probes, tests): the open segment against every frame triangle, edge-on
/// ones excepted as the clippers except them. O(triangles) a ray.
pub struct SegmentTest<'t> {
    pub frame: LightFrame,
    pub tris: &'t [[DVec3; 3]],
}

impl super::Occlusion for SegmentTest<'_> {
    fn occluded(&self, from: DVec3, to: DVec3, _own: (u32, u32)) -> Option<bool> {
        let (p, q) = (self.frame.to_frame(from), self.frame.to_frame(to));
        Some(self.tris.iter().any(|t| {
            !matches!(
                super::axis::axis_contact(t),
                super::axis::AxisContact::EdgeOn
            ) && super::occluders::segment_hits_triangle(p, q, t)
        }))
    }
}

/// Light clipping of whole triangles (frame z intervals in `out`, which starts as the whole
/// light), in order, stopping once the light is fully hidden: the clipper shared by the
/// brute-force reference and the conventional methods. Counts passed (= clipped: a whole
/// triangle has no finer rejection) and hid.
pub(crate) fn clip_triangles<'t>(
    lp: &LightPlane,
    tris: impl Iterator<Item = &'t [DVec3; 3]>,
    out: &mut Vec<[f64; 2]>,
    c: &mut QueryCounters,
) {
    out.clear();
    out.push([-1.0, 1.0]);
    for t in tris {
        let Some([lo, hi]) = clip_triangle(lp, t) else {
            continue;
        };
        c.passed += 1;
        c.clipped += 1;
        if subtract_within(out, lo, hi, lp.sliver()) > 0.0 {
            c.hid += 1;
            if out.is_empty() {
                break;
            }
        }
    }
}

/// The light interval (frame z) that triangle `t` hides from the receiver of `lp`: the
/// triangle's section by the plane through the axis and P, clipped and projected.
#[inline]
pub fn clip_triangle(lp: &LightPlane, t: &[DVec3; 3]) -> Option<[f64; 2]> {
    let d = [lp.delta(t[0]), lp.delta(t[1]), lp.delta(t[2])];
    if (d[0] > 0.0 && d[1] > 0.0 && d[2] > 0.0) || (d[0] < 0.0 && d[1] < 0.0 && d[2] < 0.0) {
        return None;
    }
    let mut pts = [[0.0f64; 2]; 3];
    let mut k = 0;
    for i in 0..3 {
        let j = (i + 1) % 3;
        if d[i] == 0.0 {
            pts[k] = lp.in_plane(t[i]);
            k += 1;
        } else if ((d[i] < 0.0 && d[j] > 0.0) || (d[i] > 0.0 && d[j] < 0.0)) && k < 3 {
            pts[k] = lp.in_plane(lp.edge_point(t[i], t[j]));
            k += 1;
        }
    }
    if k < 2 {
        return None;
    }
    lp.hidden(pts[0], pts[1])
}
