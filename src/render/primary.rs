//! Primary visibility: Embree 16-wide packets from the camera, turned into receiver points
//! (hit point in f64 from the triangle's own vertices, moved off the surface by the
//! receiver offset) with their shading normals and albedo.

use glam::DVec3;
use rayon::prelude::*;

use super::camera::PinholeCamera;
use crate::embree::{Ray, Scene as EmbreeScene};
use crate::rng;
use crate::scene::{Mesh, Scene};
use crate::shadows::Receiver;
use crate::specular::Gloss;

/// The receiver offset of a scene: 1e-5 of its bounding-box diagonal, the same for both
/// shadow methods (light-model.md). At a point whose largest coordinate is |x|, it is raised
/// to at least 2^-19 |x| (16 f32 ulps), so that Embree's f32 ray origin stays on the lit side
/// of the surface.
pub fn receiver_offset(scene: &Scene) -> f64 {
    let (lo, hi) = scene.bounds();
    let d = (hi - lo).length();
    if d.is_finite() && d > 0.0 {
        1e-5 * d
    } else {
        1e-5
    }
}

/// The offset at a point whose coordinates relative to the scene origin (as Embree holds
/// them, in f32) are `rel`: `base` raised to 16 f32 ulps of the largest of them.
#[inline]
pub fn offset_at(base: f64, rel: DVec3) -> f64 {
    base.max(rel.abs().max_element() * (1.0 / (1u64 << 19) as f64))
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
    let cam = PinholeCamera::new(&scene.camera);
    let (w, h) = (scene.camera.width, scene.camera.height);
    let spp = spp.max(1);
    let offset = receiver_offset(scene);
    let row_len = (w * spp) as usize;
    let mut samples = vec![None; row_len * h as usize];
    let mut lamps = vec![0u32; row_len * h as usize];
    let origin = scene.origin;
    let eye = (cam.eye() - origin).as_vec3().to_array();
    samples
        .par_chunks_mut(row_len)
        .zip(lamps.par_chunks_mut(row_len))
        .enumerate()
        .for_each(|(y, (row, lamp_row))| {
            let mut rays = [Ray::new(eye, [0.0, 0.0, 1.0], 0.0, f32::INFINITY); 16];
            let mut dirs = [DVec3::ZERO; 16];
            for base in (0..row_len).step_by(16) {
                let count = (row_len - base).min(16);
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
                        lamp_row[base + j] = (gm - scene.meshes.len() + 1) as u32;
                        continue;
                    }
                    let mesh: &Mesh = &scene.meshes[gm];
                    let tri = hit.prim_id as usize;
                    let [v0, v1, v2] = mesh.triangle(tri).map(to_d);
                    let (u, v) = (hit.u as f64, hit.v as f64);
                    // The hit point from the triangle's own vertices, in f64: it lies on the
                    // triangle to rounding, which eye + t dir in f32 would not.
                    let rel = v0 + u * (v1 - v0) + v * (v2 - v0);
                    let point = origin + rel;
                    let mut ng = (v1 - v0).cross(v2 - v0).normalize_or_zero();
                    if ng == DVec3::ZERO {
                        continue;
                    }
                    if ng.dot(dirs[j]) > 0.0 {
                        ng = -ng;
                    }
                    let mut n = ng;
                    // Per-corner normals, interpolated with Embree's hit barycentrics; the
                    // geometric normal alone decides the receiver's side (the offset).
                    if let Some([na, nb, nc]) = mesh.corner_normals(tri) {
                        let ns = (1.0 - u - v) * to_d(na) + u * to_d(nb) + v * to_d(nc);
                        let ns = ns.normalize_or_zero();
                        // Interpolated normals are oriented like the geometry; follow the flip,
                        // and fall back to the geometric normal where they disagree with it.
                        let ns = if ns.dot(ng) < 0.0 { -ns } else { ns };
                        if ns != DVec3::ZERO {
                            n = ns;
                        }
                    }
                    let i = base + j;
                    let x = point + offset_at(offset, rel) * ng;
                    let gloss = if mesh.specular.iter().any(|&k| k > 0.0) {
                        Gloss::mirror(n, -dirs[j].normalize(), mesh.shininess as f64)
                    } else {
                        Gloss::NONE
                    };
                    row[i] = Some(Surface {
                        receiver: Receiver {
                            x,
                            n,
                            key: (y as u64 * w as u64) * spp as u64 + i as u64,
                            gloss,
                        },
                        point,
                        ng,
                        albedo: mesh.albedo_at(tri, u, v),
                        specular: mesh.specular,
                    });
                }
            }
            progress(1);
        });
    GBuffer {
        width: w,
        height: h,
        spp,
        samples,
        lamps,
    }
}
