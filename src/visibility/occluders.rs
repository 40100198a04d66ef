//! The occluders as the analytic side sees them: every scene triangle, converted exactly
//! from the f32 that Embree holds to f64, in one light's frame, with the back-face culling
//! decision of the cylindrical scan-conversion (the paper's Fig. 3.9, first step).

use glam::DVec3;
use rayon::prelude::*;

use super::frame::LightFrame;
use crate::light::LinearLight;
use crate::scene::{Mesh, Scene};

/// Scene triangles (f64, exact copies of the f32 vertices) relative to `origin`, with, per
/// mesh, whether it is a closed oriented surface and which way it faces.
///
/// The world triangle is `origin + t`. Keeping the vertices relative to the origin (as the
/// scene stores them) means that a scene far from the world origin keeps its precision:
/// the light frame is entered through `t + (origin - light centre)`, where the difference
/// of two nearby large numbers is exact, instead of through `origin + t`, which rounds the
/// vertex to the ulp of the origin (1.2e-10 at 1e6).
#[derive(Clone, Debug, Default)]
pub struct Occluders {
    /// Triangles, relative to `origin`.
    pub tris: Vec<[DVec3; 3]>,
    /// World position the triangles are relative to.
    pub origin: DVec3,
    /// Mesh index of each triangle.
    pub mesh_of: Vec<u32>,
    /// Per mesh: Some(outward) when closed and consistently oriented (outward = positive
    /// signed volume); None for open geometry.
    pub orientation: Vec<Option<bool>>,
    /// Per triangle, its index among all the scene's triangles (the order of
    /// `from_scene`), where gathered from a scene by `from_scene_where`: the face id of
    /// the scene's adjacency (`rob::topology`). None: no such index.
    pub face: Option<Vec<u32>>,
}

/// The triangles of `m`, each vertex the exact f64 of its f32, relative to the scene's
/// origin (origin + p is the world point Embree's triangle stands for), in order, in
/// parallel.
fn mesh_triangles(m: &Mesh) -> impl IndexedParallelIterator<Item = [DVec3; 3]> + '_ {
    (0..m.triangle_count())
        .into_par_iter()
        .map(move |i| m.triangle(i).map(to_d))
}

fn to_d(p: [f32; 3]) -> DVec3 {
    DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
}

impl Occluders {
    /// All triangles of the scene's meshes, in world space.
    pub fn from_scene(scene: &Scene) -> Self {
        Self::from_meshes(&scene.meshes, scene.origin)
    }

    /// The triangles of the meshes of `scene` that `keep` accepts, with each triangle's
    /// index among all the scene's triangles (`face`).
    pub fn from_scene_where(scene: &Scene, keep: impl Fn(&Mesh) -> bool) -> Self {
        let mut face = Vec::new();
        let mut base = 0u32;
        let kept: Vec<&Mesh> = scene
            .meshes
            .iter()
            .filter(|m| {
                let n = m.triangle_count() as u32;
                let k = keep(m);
                if k {
                    face.extend(base..base + n);
                }
                base += n;
                k
            })
            .collect();
        let mut o = Self::from_mesh_refs(kept.into_iter(), scene.origin);
        o.face = Some(face);
        o
    }

    /// Every mesh of `scene` as its positions relative to the origin (the f64 of the f32
    /// vertices, as `from_scene` holds them) and its triangles' indices into them, in the
    /// order of `from_scene`, without a copy (`Topology::of_indexed`).
    pub fn scene_meshes(
        scene: &Scene,
    ) -> impl Iterator<Item = (impl Iterator<Item = DVec3> + '_, &[[u32; 3]])> + '_ {
        scene
            .meshes
            .iter()
            .map(|m| (m.positions.iter().map(|&p| to_d(p)), m.indices.as_slice()))
    }

    /// All triangles of `meshes`, whose vertices are relative to `origin`.
    pub fn from_meshes(meshes: &[Mesh], origin: DVec3) -> Self {
        Self::from_mesh_refs(meshes.iter(), origin)
    }

    /// All triangles of the given meshes, whose vertices are relative to `origin`.
    pub fn from_mesh_refs<'m>(meshes: impl Iterator<Item = &'m Mesh>, origin: DVec3) -> Self {
        let mut o = Occluders {
            origin,
            ..Default::default()
        };
        for (mi, m) in meshes.enumerate() {
            o.orientation
                .push(m.closed.then(|| m.signed_volume() > 0.0));
            // In parallel, in order (an indexed extend keeps it): a light's gather copies
            // every triangle of the meshes it keeps.
            o.tris.par_extend(mesh_triangles(m));
            o.mesh_of
                .extend(std::iter::repeat_n(mi as u32, m.triangle_count()));
        }
        o
    }

    /// Loose triangles in world space (no mesh is closed; origin at zero).
    pub fn from_triangles(tris: Vec<[DVec3; 3]>) -> Self {
        let n = tris.len();
        Occluders {
            tris,
            origin: DVec3::ZERO,
            mesh_of: vec![0; n],
            orientation: vec![None],
            face: None,
        }
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.tris.len()
    }

    /// True when there are no triangles.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    /// Per mesh, whether back-face culling is valid for `light`: the mesh is closed and
    /// oriented, the light segment crosses none of its triangles, and the light and every
    /// point of `outside` (the eye, for a render) are outside the solid. Then a light ray
    /// that enters the solid crosses a face whose front side sees some light point, and so
    /// sees at least one light end: faces that see neither end never shadow a receiver
    /// outside the solid.
    pub fn cullable(&self, light: &LinearLight, outside: &[DVec3]) -> Vec<bool> {
        let mut ok: Vec<bool> = self.orientation.iter().map(Option::is_some).collect();
        // Everything relative to the origin, as the triangles are.
        let (la, lb) = (light.a - self.origin, light.b - self.origin);
        let mid = light.center() - self.origin;
        let outside: Vec<DVec3> = outside.iter().map(|&p| p - self.origin).collect();
        let k = 1 + outside.len();
        let points: Vec<DVec3> = std::iter::once(mid)
            .chain(outside.iter().copied())
            .collect();
        // Per mesh, its bounds grown by `BOX_MARGIN`: a point outside them is outside the
        // solid (winding number 0, which the sum would give to within far less than the
        // 0.5 it is compared to), and a segment that misses them crosses none of its
        // triangles (the margin is many times what Moller-Trumbore's f64 rounding could
        // reach), so only the meshes whose bounds hold a point or meet the light segment
        // have their triangles summed, and only for those points.
        let bounds = self.mesh_bounds(&ok);
        let near: Vec<(bool, Vec<bool>)> = bounds
            .iter()
            .map(|b| match b {
                Some((lo, hi)) => (
                    segment_meets_box(la, lb, *lo, *hi),
                    points.iter().map(|&p| in_box(p, *lo, *hi)).collect(),
                ),
                None => (true, vec![true; k]),
            })
            .collect();
        // In parallel over fixed chunks of triangles, each chunk's meshes hit by the light
        // segment and its winding sums, then the chunks added in order: the same result
        // whatever the thread count.
        // Each chunk's sums cover only the meshes it holds (a mesh's triangles are
        // consecutive, so a few), not every mesh of the scene once a chunk.
        let want: Vec<bool> = ok
            .iter()
            .zip(&near)
            .map(|(&o, (seg, pts))| o && (*seg || pts.iter().any(|&p| p)))
            .collect();
        let want = &want;
        let near = &near;
        let parts: Vec<(usize, Vec<bool>, Vec<f64>)> = self.per_chunk(|lo, hi, tris, meshes| {
            let mut hit = vec![false; hi - lo];
            let mut winding = vec![0.0f64; (hi - lo) * k];
            for (t, &m) in tris.iter().zip(meshes) {
                let (m, i) = (m as usize, m as usize - lo);
                if !want[m] || hit[i] {
                    continue;
                }
                let (seg, pts) = &near[m];
                if *seg && segment_hits_triangle(la, lb, t) {
                    hit[i] = true;
                    continue;
                }
                for (j, &p) in points.iter().enumerate() {
                    if pts[j] {
                        winding[i * k + j] += solid_angle(t, p);
                    }
                }
            }
            (lo, hit, winding)
        });
        let mut winding = vec![0.0f64; ok.len() * k];
        for (lo, hit, w) in parts {
            for (o, h) in ok[lo..].iter_mut().zip(hit) {
                *o &= !h;
            }
            for (a, b) in winding[lo * k..].iter_mut().zip(w) {
                *a += b;
            }
        }
        for (m, ok) in ok.iter_mut().enumerate() {
            // Generalised winding number: ~0 outside a closed surface, ~+-1 inside.
            if *ok
                && winding[m * k..(m + 1) * k]
                    .iter()
                    .any(|w| (w / (4.0 * std::f64::consts::PI)).abs() > 0.5)
            {
                *ok = false;
            }
        }
        ok
    }

    /// `f(lo, hi, triangles, their meshes)` of each chunk of `CULL_CHUNK` triangles, in
    /// parallel, in chunk order, where lo..hi are the meshes the chunk holds (a mesh's
    /// triangles are consecutive, so a few): per-mesh results of the chunks, merged in
    /// that order, do not depend on the thread count.
    fn per_chunk<R: Send>(
        &self,
        f: impl Fn(usize, usize, &[[DVec3; 3]], &[u32]) -> R + Sync,
    ) -> Vec<R> {
        self.tris
            .par_chunks(CULL_CHUNK)
            .zip(self.mesh_of.par_chunks(CULL_CHUNK))
            .map(|(tris, meshes)| {
                let lo = meshes.iter().min().map_or(0, |&m| m as usize);
                let hi = meshes.iter().max().map_or(0, |&m| m as usize + 1);
                f(lo, hi, tris, meshes)
            })
            .collect()
    }

    /// Per mesh that `want` marks, the bounds of its triangles grown by `BOX_MARGIN` of
    /// their size (None for the others, and for a mesh without a triangle or with a
    /// non-finite coordinate: no point or segment is then known to be apart from it).
    fn mesh_bounds(&self, want: &[bool]) -> Vec<Option<(DVec3, DVec3)>> {
        let nm = want.len();
        let parts: Vec<(usize, Vec<(DVec3, DVec3)>)> = self.per_chunk(|lo, hi, tris, meshes| {
            let mut b = vec![(DVec3::INFINITY, DVec3::NEG_INFINITY); hi - lo];
            for (t, &m) in tris.iter().zip(meshes) {
                if want.get(m as usize) == Some(&true) {
                    let e = &mut b[m as usize - lo];
                    for &p in t {
                        // A non-finite coordinate makes the bounds everything (min and
                        // max would pass over a NaN).
                        let (lo, hi) = if p.is_finite() {
                            (p, p)
                        } else {
                            (DVec3::NEG_INFINITY, DVec3::INFINITY)
                        };
                        *e = (e.0.min(lo), e.1.max(hi));
                    }
                }
            }
            (lo, b)
        });
        let mut all = vec![(DVec3::INFINITY, DVec3::NEG_INFINITY); nm];
        for (lo, b) in parts {
            for (a, b) in all[lo..].iter_mut().zip(b) {
                *a = (a.0.min(b.0), a.1.max(b.1));
            }
        }
        all.into_iter()
            .map(|(lo, hi)| {
                let finite = lo.is_finite() && hi.is_finite() && lo.cmple(hi).all();
                let grow = BOX_MARGIN * lo.abs().max(hi.abs()).max_element();
                finite.then(|| (lo - DVec3::splat(grow), hi + DVec3::splat(grow)))
            })
            .collect()
    }

    /// The triangles in `frame`, with those that back-face culling removes for `light`
    /// left out when `cull` says so for their mesh (`kept`), and those not `clippable`;
    /// returns (frame triangles, source index of each, number culled).
    pub fn in_frame(
        &self,
        frame: &LightFrame,
        light: &LinearLight,
        cull: Option<&[bool]>,
    ) -> (Vec<[DVec3; 3]>, Vec<u32>, usize) {
        let (mut idx, culled) = self.kept(light, cull);
        let mut out: Vec<[DVec3; 3]> = idx
            .par_iter()
            .map(|&i| self.tris[i as usize].map(|p| frame.to_frame_from(self.origin, p)))
            .collect();
        if !out.par_iter().all(clippable) {
            let keep: Vec<bool> = out.iter().map(clippable).collect();
            let mut k = keep.iter();
            idx.retain(|_| *k.next().unwrap_or(&false));
            out.retain(clippable);
        }
        (out, idx, culled)
    }

    /// The indices, in order, of the triangles that back-face culling keeps for `light`
    /// (all of a mesh `cull` does not mark), and the number it removes.
    pub fn kept(&self, light: &LinearLight, cull: Option<&[bool]>) -> (Vec<u32>, usize) {
        let (la, lb) = (light.a - self.origin, light.b - self.origin);
        let kept = |i: usize| -> bool {
            let (t, m) = (&self.tris[i], self.mesh_of[i] as usize);
            if let (Some(c), Some(outward)) = (cull, self.orientation[m]) {
                if c[m] {
                    let n = (t[1] - t[0]).cross(t[2] - t[0]);
                    let n = if outward { n } else { -n };
                    // Front side invisible from both ends (on the plane counts as invisible:
                    // such a face is edge-on to that end).
                    return !(n.dot(la - t[0]) <= 0.0 && n.dot(lb - t[0]) <= 0.0);
                }
            }
            true
        };
        // In parallel, in order (rayon's collect keeps it), sized exactly.
        let idx: Vec<u32> = (0..self.tris.len())
            .into_par_iter()
            .filter(|&i| kept(i))
            .map(|i| i as u32)
            .collect();
        let culled = self.tris.len() - idx.len();
        (idx, culled)
    }
}

/// Whether the clippers take frame triangle `t`: a triangle with a non-finite coordinate,
/// or one so far out (beyond 1e100 light half-lengths) that products of three
/// coordinates could overflow, is ignored: it cannot be clipped exactly, and hides nothing
/// from a finite receiver. (The loader never produces one: its vertices are finite f32.)
pub fn clippable(t: &[DVec3; 3]) -> bool {
    t.iter()
        .all(|p| p.is_finite() && p.abs().max_element() <= FAR)
}

/// Largest frame coordinate of a triangle the clippers accept (`clippable`).
const FAR: f64 = 1e100;

/// Triangles a chunk of `Occluders::cullable`'s parallel pass.
const CULL_CHUNK: usize = 4096;

/// How far `Occluders::cullable` grows a mesh's bounds, relative to their largest
/// coordinate: 1e-9, millions of f64 roundings, so that the f64 tests of a point or a
/// segment against the grown box never call apart what meets the true one.
const BOX_MARGIN: f64 = 1e-9;

/// Whether `p` is in the closed box [lo, hi] (false for a NaN coordinate: such a point is
/// in no box, and its winding sum would be NaN, which counts as outside too).
fn in_box(p: DVec3, lo: DVec3, hi: DVec3) -> bool {
    p.cmpge(lo).all() && p.cmple(hi).all()
}

/// Whether the closed segment p-q can meet the closed box [lo, hi] (slabs in f64; true
/// unless shown apart, so a NaN gives true).
fn segment_meets_box(p: DVec3, q: DVec3, lo: DVec3, hi: DVec3) -> bool {
    let d = q - p;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..3 {
        if d[k] == 0.0 {
            if p[k] < lo[k] || p[k] > hi[k] {
                return false;
            }
            continue;
        }
        let (a, b) = ((lo[k] - p[k]) / d[k], (hi[k] - p[k]) / d[k]);
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        t0 = t0.max(a);
        t1 = t1.min(b);
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// Solid angle of triangle t seen from p (Van Oosterom and Strackee 1983), signed by
/// orientation.
fn solid_angle(t: &[DVec3; 3], p: DVec3) -> f64 {
    let (a, b, c) = (t[0] - p, t[1] - p, t[2] - p);
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let num = a.dot(b.cross(c));
    let den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    2.0 * num.atan2(den)
}

/// Whether the closed segment p-q meets triangle t (Moller-Trumbore in f64).
pub(crate) fn segment_hits_triangle(p: DVec3, q: DVec3, t: &[DVec3; 3]) -> bool {
    let d = q - p;
    let e1 = t[1] - t[0];
    let e2 = t[2] - t[0];
    let h = d.cross(e2);
    let det = e1.dot(h);
    if det == 0.0 {
        return false;
    }
    let s = p - t[0];
    let u = s.dot(h) / det;
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let qv = s.cross(e1);
    let v = d.dot(qv) / det;
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    let tt = e2.dot(qv) / det;
    (0.0..=1.0).contains(&tt)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::light::Emission;

    fn light(a: DVec3, b: DVec3) -> LinearLight {
        LinearLight::new(a, b, [1.0; 3], 1.0, Emission::Isotropic).unwrap()
    }

    /// The 12 triangles of an axis-aligned box, outward (the other modules' tests use it
    /// too).
    pub(crate) fn cube(lo: DVec3, hi: DVec3) -> Vec<[DVec3; 3]> {
        let p = |i: usize| {
            DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        };
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        quads
            .iter()
            .flat_map(|q| [[p(q[0]), p(q[1]), p(q[2])], [p(q[0]), p(q[2]), p(q[3])]])
            .collect()
    }

    /// One closed outward mesh of two unit cubes with a gap between them (its bounds hold
    /// points outside its solid), and an open sheet as a second mesh.
    fn two_cubes_and_a_sheet() -> Occluders {
        let mut tris = cube(DVec3::ZERO, DVec3::ONE);
        tris.extend(cube(DVec3::new(2.0, 0.0, 0.0), DVec3::new(3.0, 1.0, 1.0)));
        let sheet = [
            DVec3::new(-5.0, -1.0, -5.0),
            DVec3::new(5.0, -1.0, -5.0),
            DVec3::new(0.0, -1.0, 5.0),
        ];
        let mut mesh_of = vec![0; tris.len()];
        tris.push(sheet);
        mesh_of.push(1);
        Occluders {
            tris,
            origin: DVec3::ZERO,
            mesh_of,
            orientation: vec![Some(true), None],
            face: None,
        }
    }

    #[test]
    fn culling_holds_for_a_closed_mesh_only_with_the_light_and_eye_outside_its_solid() {
        let occ = two_cubes_and_a_sheet();
        let eye = [DVec3::new(1.5, 0.5, 9.0)];
        let cull = |a: DVec3, b: DVec3, outside: &[DVec3]| occ.cullable(&light(a, b), outside);
        let z = |x: f64, y: f64, z0: f64, z1: f64| (DVec3::new(x, y, z0), DVec3::new(x, y, z1));
        // Above both cubes: cullable (the open sheet never is).
        let (a, b) = z(1.5, 3.0, 0.2, 0.8);
        assert_eq!(cull(a, b, &eye), vec![true, false]);
        // In the gap between the cubes, inside the mesh's bounds but outside its solid:
        // the winding sums decide, and say outside.
        let (a, b) = z(1.5, 0.5, 0.2, 0.8);
        assert_eq!(cull(a, b, &eye), vec![true, false]);
        // Inside a cube.
        let (a, b) = z(0.5, 0.5, 0.2, 0.8);
        assert_eq!(cull(a, b, &eye), vec![false, false]);
        // Through a face, the light's middle outside.
        let (a, b) = z(2.5, 0.5, -3.0, 0.6);
        assert_eq!(cull(a, b, &eye), vec![false, false]);
        // Just clear of a face, beside the bounds: cullable.
        let (a, b) = z(3.0 + 1e-6, 0.5, -3.0, 0.6);
        assert_eq!(cull(a, b, &eye), vec![true, false]);
        // The eye inside the second cube, or in the gap.
        let (a, b) = z(1.5, 3.0, 0.2, 0.8);
        assert_eq!(cull(a, b, &[DVec3::new(2.5, 0.5, 0.5)]), vec![false, false]);
        assert_eq!(cull(a, b, &[DVec3::new(1.5, 0.5, 0.5)]), vec![true, false]);
    }

    #[test]
    fn a_segment_meets_a_box_unless_a_slab_parts_them() {
        let (lo, hi) = (DVec3::ZERO, DVec3::ONE);
        let meets =
            |p: [f64; 3], q: [f64; 3]| segment_meets_box(DVec3::from(p), DVec3::from(q), lo, hi);
        assert!(meets([-1.0, 0.5, 0.5], [2.0, 0.5, 0.5]));
        assert!(meets([0.5, 0.5, 0.5], [0.6, 0.6, 0.6]));
        // Along an axis through a corner: closed box.
        assert!(meets([1.0, 1.0, -1.0], [1.0, 1.0, 2.0]));
        assert!(!meets([1.0 + 1e-12, 1.0, -1.0], [1.0 + 1e-12, 1.0, 2.0]));
        // Short of the box, and a diagonal past its corner.
        assert!(!meets([-1.0, 0.5, 0.5], [-0.1, 0.5, 0.5]));
        assert!(!meets([-1.0, 1.0, 0.5], [1.0, 3.0, 0.5]));
        assert!(meets([-1.0, -0.1, 0.5], [1.0, 1.9, 0.5]));
        assert!(meets([f64::NAN, 0.5, 0.5], [2.0, 0.5, 0.5]));
        assert!(!in_box(DVec3::new(f64::NAN, 0.5, 0.5), lo, hi));
    }
}
