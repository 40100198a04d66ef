//! Primary visibility: Embree 16-wide packets from the camera, turned into receiver points
//! (hit point in f64 from the triangle's own vertices, moved off the surface by the
//! receiver offset) with their shading normals and albedo.

use glam::DVec3;
use rayon::prelude::*;

use super::camera::PinholeCamera;
use crate::embree::{Hit, Ray, Scene as EmbreeScene};
use crate::rng;
use crate::scene::{Mesh, Scene};
use crate::shadows::Receiver;
use crate::specular::Gloss;

/// pbrt's gamma(n) = n u / (1 - n u), the relative bound of n roundings of unit roundoff u.
#[inline]
fn gamma(n: f64, u: f64) -> f64 {
    n * u / (1.0 - n * u)
}

/// Where the ray `eye + t dir` meets the plane of the triangle `v`, all in f64 (relative to
/// the scene origin); None when the ray is parallel to it. Exact to f64 rounding whatever the
/// triangle's size, where a point from Embree's f32 barycentrics is off by about 0.06 on a
/// triangle 1e6 across.
pub fn plane_hit(eye: DVec3, dir: DVec3, v: [DVec3; 3]) -> Option<DVec3> {
    let n = (v[1] - v[0]).cross(v[2] - v[0]);
    let t = n.dot(v[0] - eye) / n.dot(dir);
    let p = eye + t * dir;
    (t.is_finite() && p.is_finite()).then_some(p)
}

/// The receiver offset at a hit point, following pbrt-v4's floating-point error bound
/// rather than the size of the scene: the distance along the unit geometric normal `ng` that
/// the point `rel` (relative to the scene origin, computed in f64 from inputs of
/// componentwise magnitude at most `mag`: the triangle's vertices and the eye) must move so
/// that both shadow methods test it from the side its shadow rays leave.
///
/// Per axis, the point's error is bounded by pbrt's gamma(7) bound of its computation
/// (f64 here: `gamma(7) * mag`), plus the rounding of `origin + rel` to the f64
/// world point and back, plus Embree's copy of it: the f32 ray origin, within `gamma(7)` of
/// f32 of `|rel|` (pbrt's bound on an f32 hit point, taken of the point itself, 4e-7 of its
/// coordinates). The offset is that error vector's extent along `ng`: 0.04 at 1e5 from the
/// origin, 4e-7 at a point 1 unit from it, however large the triangle or the scene.
/// Embree's own error against the receiver's triangle, which grows with the triangle, is left
/// to the shadow rays' exclusion of that triangle ([`crate::shadows::Receiver::geom`]).
/// `4 f32::MIN_POSITIVE` keeps the f32 origin off the surface where the point underflows.
/// Last, the analytic side computes in f64 in each light's frame, whose coordinates span the
/// scene (`scene_size`, its bounding-box diagonal, lights included): 1024 f64 roundings of
/// that size (1.1e-13 of it) keep the receiver clear of its own plane there, and clear of
/// the 64-rounding margin by which `shadows::analytic::occluders_for` decides that a plane
/// cannot shadow a receiver. At 2e6 units that term is 2e-7.
pub fn hit_offset(mag: DVec3, rel: DVec3, origin: DVec3, ng: DVec3, scene_size: f64) -> f64 {
    let analytic = 1024.0 * (f64::EPSILON / 2.0) * scene_size;
    let interp = gamma(7.0, f64::EPSILON / 2.0) * mag + DVec3::splat(analytic);
    let world = gamma(3.0, f64::EPSILON / 2.0) * (origin.abs() + rel.abs());
    let embree = gamma(7.0, f32::EPSILON as f64 / 2.0) * rel.abs();
    let e = interp + world + embree + DVec3::splat(4.0 * f32::MIN_POSITIVE as f64);
    ng.abs().dot(e)
}

/// Along the camera ray, the receiver's lift is at least this many f32 ulps of the point's
/// largest coordinate: enough that the rounding to Embree's f32 origin (half an ulp an
/// axis) cannot carry it back onto a surface the ray met at a crease (see [`lift`]).
pub const RAY_LIFT_ULPS: f64 = 8.0;

/// Along the camera ray, the lift is at most this many times its base length; at grazing
/// views the rest of the clearance is taken along the normal (see [`lift`]).
pub const MAX_RAY_LIFT: f64 = 64.0;

/// The displacement that turns the surface point `rel` (relative to the scene origin) into
/// its receiver: back along the camera ray `dir` toward the eye, far enough that the point
/// clears its own plane by `d` (the [`hit_offset`] bound, along the viewer-facing
/// geometric normal `ng`) and lies at least [`RAY_LIFT_ULPS`] f32 ulps of its coordinates
/// from the surface point.
///
/// Why along the ray and not the normal: the camera ray met nothing before the surface
/// point, so the points on it toward the eye lie in free space, on the viewer's side of
/// every surface, where a lift along the normal at a crease (a face leaning over a floor
/// that it stands sunk in) can cross the other surface: a point 6e-8 above the floor,
/// lifted along a down-facing normal and rounded to f32, lands on or under it, where the
/// analytic side sees the floor hide the light and Embree's rays, leaving the floor's plane,
/// see it all. The ray's own direction moves the point within the pixel it was traced for.
/// At grazing views (ray within 1/64 of the surface), d / cos would carry the point far
/// along the ray: the lift there stops at [`MAX_RAY_LIFT`] times its base and takes the rest
/// of `d` along `ng`, as before.
pub fn lift(rel: DVec3, ng: DVec3, dir: DVec3, d: f64) -> DVec3 {
    let w = -dir.normalize_or_zero();
    let c = w.dot(ng);
    if !(c > 0.0) || !d.is_finite() {
        return d * ng;
    }
    let base = d.max(RAY_LIFT_ULPS * f32::EPSILON as f64 * rel.abs().max_element());
    let t = (d / c).max(base).min(MAX_RAY_LIFT * base);
    t * w + (d - t * c).max(0.0) * ng
}

/// How far a hit point may stray within its plane from where it belongs, for [`inset`]:
/// the f32 rounding of Embree's copy of it (gamma(7) of f32 of its largest coordinate) and
/// the analytic side's f64 term of [`hit_offset`].
pub fn in_plane_error(rel: DVec3, scene_size: f64) -> f64 {
    gamma(7.0, f32::EPSILON as f64 / 2.0) * rel.abs().max_element()
        + 1024.0 * (f64::EPSILON / 2.0) * scene_size
}

/// The point `p` of the plane of triangle `v`, moved inside the triangle until it is at
/// least `eps` from each edge (to the centroid when the triangle is too small for that).
/// Embree's f32 intersection reports a hit a little beyond a triangle's edge; at a concave
/// crease (a floor meeting a wall along its edge, as in the Cornell box) that point lies a
/// hair behind the wall, where the analytic side sees it shadowed and Embree, unable to
/// resolve the wall at distance zero, sees it lit. Inside its triangle by more than the
/// rounding, the receiver is in front of the wall for both. A point already inside is
/// returned unchanged.
pub fn inset(p: DVec3, v: [DVec3; 3], eps: f64) -> DVec3 {
    let n = (v[1] - v[0]).cross(v[2] - v[0]);
    let n2 = n.length_squared();
    if !(n2 > 0.0) || !n2.is_finite() {
        return p;
    }
    let area2 = n2.sqrt();
    let mut b = [0.0; 3];
    let mut d = [0.0; 3];
    for i in 0..3 {
        let (a, c) = (v[(i + 1) % 3], v[(i + 2) % 3]);
        b[i] = (c - a).cross(p - a).dot(n) / n2;
        // The distance eps as a barycentric: eps over the height onto edge i.
        d[i] = eps * (c - a).length() / area2;
    }
    if (0..3).all(|i| b[i] >= d[i]) {
        return p;
    }
    let dsum = d[0] + d[1] + d[2];
    let b = if dsum >= 1.0 {
        [1.0 / 3.0; 3]
    } else {
        let c = b.map(|x| x.max(0.0));
        let c = [0, 1, 2].map(|i| c[i].max(d[i]) - d[i]);
        let csum = c[0] + c[1] + c[2];
        if !(csum > 0.0) {
            [1.0 / 3.0; 3]
        } else {
            [0, 1, 2].map(|i| d[i] + c[i] * (1.0 - dsum) / csum)
        }
    };
    b[0] * v[0] + b[1] * v[1] + b[2] * v[2]
}

/// The barycentric coordinates `(u, v)` of `p` in triangle `v` (the weights of `v[1]` and
/// `v[2]`, Embree's convention), for a point in the triangle's plane; the centroid's for a
/// degenerate triangle.
pub fn barycentric(p: DVec3, v: [DVec3; 3]) -> (f64, f64) {
    let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
    let n = e1.cross(e2);
    let n2 = n.length_squared();
    if !(n2 > 0.0) || !n2.is_finite() {
        return (1.0 / 3.0, 1.0 / 3.0);
    }
    let d = p - v[0];
    (d.cross(e2).dot(n) / n2, e1.cross(d).dot(n) / n2)
}

/// The scene's size for [`hit_offset`]: its bounding-box diagonal, lights included (0 when
/// not finite).
pub fn scene_size(scene: &Scene) -> f64 {
    let (lo, hi) = scene.bounds();
    let d = (hi - lo).length();
    if d.is_finite() {
        d
    } else {
        0.0
    }
}

/// `rel` (relative to the scene origin) rounded to the f32 point Embree's shadow rays start
/// from, so that the analytic side tests the very point the sampled side traces from: at a
/// concave crease, a receiver a hair behind the adjacent wall in f64 may round to its front
/// in f32, and the two methods would disagree there at any sample count. [`hit_offset`]
/// keeps the rounded point on the side its shadow rays leave.
#[inline]
pub fn snap_f32(rel: DVec3) -> DVec3 {
    rel.as_vec3().as_dvec3()
}

/// The offset of a point `p` on no known triangle (probe points): [`hit_offset`] of the
/// point alone.
pub fn point_offset(scene: &Scene, p: DVec3, n: DVec3) -> f64 {
    let rel = p - scene.origin;
    hit_offset(rel.abs(), rel, scene.origin, n, scene_size(scene))
}

/// One visible surface sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    /// The receiver (offset point, shading normal, RNG key).
    pub receiver: Receiver,
    /// The surface point itself, before the offset.
    pub point: DVec3,
    /// Geometric normal, facing the viewer.
    pub ng: DVec3,
    /// Diffuse albedo (the texture's value here, where the mesh has one).
    pub albedo: [f32; 3],
    /// Specular colour ks of the glossy lobe (0: none; the lobe is in `receiver.gloss`).
    pub specular: [f32; 3],
}

/// Primary visibility of every pixel sample.
#[derive(Clone, Debug)]
pub struct GBuffer {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// `[(y * width + x) * spp + k]`: the surface seen by sample k of pixel (x, y).
    pub samples: Vec<Option<Surface>>,
    /// Per sample like `samples`: 1 + the light whose lamp the sample sees, or 0 (a
    /// surface or the background).
    pub lamps: Vec<u32>,
}

impl GBuffer {
    /// The receivers of all samples that hit a surface, in sample order, with the index of
    /// each sample.
    pub fn receivers(&self) -> (Vec<Receiver>, Vec<u32>) {
        let mut r = Vec::new();
        let mut idx = Vec::new();
        for (i, s) in self.samples.iter().enumerate() {
            if let Some(s) = s {
                r.push(s.receiver);
                idx.push(i as u32);
            }
        }
        (r, idx)
    }
}

/// Sub-pixel position of sample k of `spp`: the centres of a regular n x n grid when spp
/// is a perfect square n^2 (1 gives the pixel centre), else a jittered point keyed by
/// pixel and sample.
#[inline]
pub fn subpixel(spp: u32, k: u32, pixel: u64) -> (f64, f64) {
    let n = (spp as f64).sqrt().round() as u32;
    if n * n == spp {
        (
            ((k % n) as f64 + 0.5) / n as f64,
            ((k / n) as f64 + 0.5) / n as f64,
        )
    } else {
        let h = rng::hash(&[pixel, k as u64, 0x5B5]);
        (rng::unit_f64(h), rng::unit_f64(rng::splitmix64(h)))
    }
}

fn to_d(p: [f32; 3]) -> DVec3 {
    DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
}

/// Traces the primary rays. `geom_mesh[g]` is the scene mesh of Embree geometry g.
pub fn trace(
    scene: &Scene,
    embree: &EmbreeScene,
    geom_mesh: &[usize],
    spp: u32,
    progress: &(dyn Fn(u64) + Sync),
) -> GBuffer {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let spp = spp.max(1);
    let all = 0..w as usize * h as usize;
    let (samples, lamps) = trace_pixels(scene, embree, geom_mesh, spp, all, progress);
    GBuffer {
        width: w,
        height: h,
        spp,
        samples,
        lamps,
    }
}

/// The samples of the pixels `pixels` (row-major indices) alone, as [`trace`] would give
/// them: `[(p - pixels.start) * spp + k]`. The range must start and end at a whole row or
/// at a pixel whose first sample is a multiple of 16 within its row (see
/// [`super::tiles::plan`]), so that every ray meets Embree in the same 16-wide packet as in
/// a full trace and the result is the same bit for bit. `progress(1)` once per row ended.
///
/// # Panics
/// If the range breaks that rule or leaves the image.
pub fn trace_pixels(
    scene: &Scene,
    embree: &EmbreeScene,
    geom_mesh: &[usize],
    spp: u32,
    pixels: std::ops::Range<usize>,
    progress: &(dyn Fn(u64) + Sync),
) -> (Vec<Option<Surface>>, Vec<u32>) {
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    assert!(
        pixels.end <= w * h && pixels.start <= pixels.end,
        "pixels beyond the image"
    );
    let spans = spans(super::crop::Crop::full(w as u32, h as u32), pixels);
    let w = w as u32;
    trace_spans(scene, embree, geom_mesh, spp, &spans, &|i| {
        if spans[i].x1 == w {
            progress(1)
        }
    })
}

/// The pieces of image rows that the pixels `tile` of a crop's
/// `crop.width()` x `crop.height()` pixels cover (crop pixel indices, row-major, such as a
/// tile of [`super::tiles::plan`]), in image coordinates and in order.
pub fn spans(crop: super::crop::Crop, tile: std::ops::Range<usize>) -> Vec<Span> {
    let cw = crop.width().max(1) as usize;
    let mut v = Vec::new();
    let mut at = tile.start;
    while at < tile.end {
        let (r, x) = (at / cw, at % cw);
        let n = (cw - x).min(tile.end - at);
        v.push(Span {
            y: crop.y0 + r as u32,
            x0: crop.x0 + x as u32,
            x1: crop.x0 + (x + n) as u32,
        });
        at += n;
    }
    v
}

/// A piece of one image row: row `y`, pixels `x0..x1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Span {
    /// The row.
    pub y: u32,
    /// The first pixel.
    pub x0: u32,
    /// One past the last pixel.
    pub x1: u32,
}

impl Span {
    /// The smallest span holding `self` whose ends are on the 16-sample packet boundaries
    /// of a full trace at `spp` (its start a multiple of 16 samples within the row, its end
    /// one too or the row's end, for a row of `width` pixels): traced, its rays meet Embree
    /// in the very packets of the full render.
    pub fn aligned(self, width: u32, spp: u32) -> Span {
        let spp = spp.max(1) as u64;
        // Pixels a packet boundary recurs every: 16 samples are g pixels' worth.
        let g = 16 / gcd(spp, 16);
        let x0 = self.x0 as u64 / g * g;
        let x1 = (self.x1 as u64).div_ceil(g) * g;
        Span {
            y: self.y,
            x0: x0 as u32,
            x1: x1.min(width as u64) as u32,
        }
    }
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// The samples of `spans`, one after another: `[(offset of the span) + (x - x0) * spp + k]`
/// for pixel x of a span, as [`trace`] would give them. Each span must start at a pixel
/// whose first sample is a multiple of 16 within its row, and end at its row's end or at a
/// multiple of 16 samples ([`Span::aligned`]), so that every ray meets Embree in the same
/// 16-wide packet as in a full trace and the result is the same bit for bit.
/// `progress(i)` once span `spans[i]` is traced.
///
/// # Panics
/// If a span breaks that rule or leaves the image.
pub fn trace_spans(
    scene: &Scene,
    embree: &EmbreeScene,
    geom_mesh: &[usize],
    spp: u32,
    spans: &[Span],
    progress: &(dyn Fn(usize) + Sync),
) -> (Vec<Option<Surface>>, Vec<u32>) {
    let cam = PinholeCamera::new(&scene.camera);
    let (w, h) = (scene.camera.width, scene.camera.height);
    let spp = spp.max(1);
    let row_len = (w * spp) as usize;
    let mut total = 0;
    for s in spans {
        assert!(
            s.y < h && s.x0 <= s.x1 && s.x1 <= w,
            "pixels beyond the image"
        );
        let (a, e) = ((s.x0 * spp) as usize, (s.x1 * spp) as usize);
        assert!(
            a.is_multiple_of(16) && (e == row_len || e.is_multiple_of(16)),
            "a tile must start and end on a packet boundary"
        );
        total += e - a;
    }
    let mut samples = vec![None; total];
    let mut lamps = vec![0u32; total];
    // The pieces of rows: (span index, row, first sample within the row, its samples, its lamp
    // entries).
    let mut pieces = Vec::new();
    let mut rest = samples.as_mut_slice();
    let mut rest_l = lamps.as_mut_slice();
    for (i, s) in spans.iter().enumerate() {
        let n = ((s.x1 - s.x0) * spp) as usize;
        let (piece, tail) = rest.split_at_mut(n);
        let (piece_l, tail_l) = rest_l.split_at_mut(n);
        pieces.push((i, s.y as usize, (s.x0 * spp) as usize, piece, piece_l));
        rest = tail;
        rest_l = tail_l;
    }
    let origin = scene.origin;
    let eye_d = cam.eye() - origin;
    let size = scene_size(scene);
    let eye = eye_d.as_vec3().to_array();
    pieces
        .into_par_iter()
        .for_each(|(span, y, a, row, lamp_row)| {
            let mut rays = [Ray::new(eye, [0.0, 0.0, 1.0], 0.0, f32::INFINITY); 16];
            let mut dirs = [DVec3::ZERO; 16];
            let row_end = a + row.len();
            for base in (a..row_end).step_by(16) {
                let count = (row_end - base).min(16);
                for j in 0..count {
                    let i = base + j;
                    let (px, k) = ((i / spp as usize) as u32, (i % spp as usize) as u32);
                    let pixel = y as u64 * w as u64 + px as u64;
                    let (jx, jy) = subpixel(spp, k, pixel);
                    let d = cam.direction(px as f64 + jx, y as f64 + jy);
                    dirs[j] = d;
                    rays[j] = Ray::new(eye, d.as_vec3().to_array(), 0.0, f32::INFINITY);
                }
                let hits = embree.intersect16(&rays[..count]);
                for j in 0..count {
                    let Some(hit) = hits[j] else { continue };
                    let gm = geom_mesh[hit.geom_id as usize];
                    if gm >= scene.meshes.len() {
                        // A lamp: emitted radiance only, no receiver.
                        lamp_row[base + j - a] = (gm - scene.meshes.len() + 1) as u32;
                        continue;
                    }
                    let key = (y as u64 * w as u64) * spp as u64 + (base + j) as u64;
                    let at = View {
                        eye: eye_d,
                        origin,
                        size,
                    };
                    row[base + j - a] = surface_at(&scene.meshes[gm], &hit, dirs[j], &at, key);
                }
            }
            progress(span);
        });
    (samples, lamps)
}

/// What a hit needs of the view: the eye (relative to the scene origin), the origin, and
/// the scene's size (for the rounding bounds).
struct View {
    eye: DVec3,
    origin: DVec3,
    size: f64,
}

/// The surface sample of Embree's `hit` on `mesh` along the camera ray `dir` (None on a
/// triangle of no area): the hit point, normals and receiver in f64 from the triangle's
/// own vertices, `key` seeding the receiver's random numbers.
fn surface_at(mesh: &Mesh, hit: &Hit, dir: DVec3, at: &View, key: u64) -> Option<Surface> {
    let (eye_d, origin, size) = (at.eye, at.origin, at.size);
    let tri = hit.prim_id as usize;
    let [v0, v1, v2] = mesh.triangle(tri).map(to_d);
    // The hit point from the triangle's own vertices, in f64: it lies on the triangle to
    // rounding, which eye + t dir in f32 would not. Of Embree's hit only the triangle is
    // used: its t, u and v bits depend on the ISA Embree picks at run time (rcp
    // approximations, FMA), and everything below is a function of the triangle and the
    // ray alone, so the image is the same on every host. Embree's barycentrics stand in
    // only where the ray runs in the triangle's plane.
    let (rel, (u, v)) = match plane_hit(eye_d, dir, [v0, v1, v2]) {
        Some(p) => {
            let p = inset(p, [v0, v1, v2], in_plane_error(p, size));
            (p, barycentric(p, [v0, v1, v2]))
        }
        None => {
            let (u, v) = (hit.u as f64, hit.v as f64);
            let p = v0 + u * (v1 - v0) + v * (v2 - v0);
            (inset(p, [v0, v1, v2], in_plane_error(p, size)), (u, v))
        }
    };
    let point = origin + rel;
    let mut ng = (v1 - v0).cross(v2 - v0).normalize_or_zero();
    if ng == DVec3::ZERO {
        return None;
    }
    if ng.dot(dir) > 0.0 {
        ng = -ng;
    }
    let mut n = ng;
    // Per-corner normals, interpolated with the hit's barycentrics; the geometric normal
    // alone decides the receiver's side (the offset).
    if let Some([na, nb, nc]) = mesh.corner_normals(tri) {
        let ns = (1.0 - u - v) * to_d(na) + u * to_d(nb) + v * to_d(nc);
        let ns = ns.normalize_or_zero();
        // Interpolated normals are oriented like the geometry; follow the flip, and fall
        // back to the geometric normal where they disagree with it.
        let ns = if ns.dot(ng) < 0.0 { -ns } else { ns };
        if ns != DVec3::ZERO {
            n = ns;
        }
    }
    let mag = v0.abs() + v1.abs() + v2.abs() + eye_d.abs();
    let d = hit_offset(mag, rel, origin, ng, size);
    let x = origin + snap_f32(rel + lift(rel, ng, dir, d));
    let gloss = if mesh.specular.iter().any(|&k| k > 0.0) {
        Gloss::mirror(n, -dir.normalize(), mesh.shininess as f64)
    } else {
        Gloss::NONE
    };
    Some(Surface {
        receiver: Receiver {
            x,
            n,
            key,
            gloss,
            geom: hit.geom_id,
            prim: hit.prim_id,
        },
        point,
        ng,
        albedo: mesh.albedo_at(tri, u, v),
        specular: mesh.specular,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `barycentric` inverts `v0 + u (v1 - v0) + v (v2 - v0)` to f64 rounding (a few ulps of
    /// the coordinates' size, here 1e3), inside and outside the triangle.
    #[test]
    fn barycentric_inverts_the_interpolation() {
        let t = [
            DVec3::new(1e3, -2.0, 5.0),
            DVec3::new(1e3 + 3.0, 1.0, 5.5),
            DVec3::new(1e3 - 1.0, 4.0, 4.0),
        ];
        for (u, v) in [(0.2, 0.3), (0.0, 0.0), (1.0, 0.0), (0.5, 0.5), (-0.1, 1.2)] {
            let p = t[0] + u * (t[1] - t[0]) + v * (t[2] - t[0]);
            let (bu, bv) = barycentric(p, t);
            assert!(
                (bu - u).abs() < 1e-12 && (bv - v).abs() < 1e-12,
                "{u} {v}: {bu} {bv}"
            );
        }
        let flat = [DVec3::ZERO, DVec3::X, 2.0 * DVec3::X];
        assert_eq!(barycentric(DVec3::X, flat), (1.0 / 3.0, 1.0 / 3.0));
    }

    /// The lift clears the receiver's own plane by at least `d`, whatever the view, and
    /// moves along the ray toward the eye where the view is not grazing.
    #[test]
    fn lift_clears_the_plane_along_the_ray() {
        let ng = DVec3::Z;
        let d = 1e-6;
        for dir in [
            DVec3::new(0.0, 0.0, -1.0),
            DVec3::new(0.0, 0.9, -0.4),
            DVec3::new(0.0, 1.0, -1e-3),
            DVec3::new(0.3, 1.0, -1e-9),
        ] {
            let l = lift(DVec3::new(1.0, 2.0, 0.0), ng, dir, d);
            assert!(l.dot(ng) >= d * (1.0 - 1e-12), "{dir}: {l}");
            if -dir.normalize().z > 1.0 / 64.0 {
                let w = -dir.normalize();
                assert!(
                    (l - l.dot(w) * w).length() < 1e-15,
                    "{dir}: {l} off the ray"
                );
            }
        }
        assert_eq!(lift(DVec3::ONE, ng, DVec3::Z, d), d * ng);
    }
}
