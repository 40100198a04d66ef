//! The scene's mesh adjacency, light-independent and built once a pass: triangles welded
//! by their exact vertex coordinates, and each edge with the faces on it. The events
//! clipper (`rob::events`) takes a light's edges from it instead of welding that light's
//! occluders again (docs/design.md, "Silhouette events").
//!
//! Welding is by exact coordinates: the same f32 vertex, as every scene triangle holds it
//! relative to the scene's origin (`Occluders`), is one vertex, and so is its image in any
//! light's frame, since every vertex goes through one computation
//! (`LightFrame::to_frame_from`). Two points that differ are never welded; an edge whose
//! faces were not welded is then two edges of one face each, whose steps add up to the
//! welded edge's (the events' sum is over faces), so welding only saves work.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use glam::DVec3;
use rayon::prelude::*;

/// Welded triangles and their edges, in the triangles' own order (the face ids).
#[derive(Debug, Default)]
pub struct Topology {
    /// The welded vertices, in the order the faces first meet them.
    pub(super) pos: Vec<DVec3>,
    /// Per face, its welded vertices.
    pub(super) faces: Vec<[u32; 3]>,
    /// The edges' welded ends (lo < hi), sorted.
    pub(super) ends: Vec<(u32, u32)>,
    /// Edge k's faces are `sides[start[k]..start[k + 1]]`.
    pub(super) start: Vec<u32>,
    /// (face, its vertex opposite the edge), by edge, in (opposite vertex, face) order.
    pub(super) sides: Vec<(u32, u32)>,
}

/// The hasher of the weld's table: its keys are coordinate bits, so a multiply-rotate mix
/// of each word spreads them enough (std's SipHash costs several times more, and the table
/// is private to one build, so no input can choose its collisions to any gain: a collision
/// costs time, never a wrong weld, as the keys themselves are compared).
#[derive(Default)]
struct WeldHasher(u64);

impl Hasher for WeldHasher {
    fn finish(&self) -> u64 {
        (self.0 ^ (self.0 >> 32)).wrapping_mul(0x9E37_79B9_7F4A_7C15)
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_u64(&mut self, w: u64) {
        self.0 = (self.0 ^ w)
            .wrapping_mul(0xBF58_476D_1CE4_E5B9)
            .rotate_left(29);
    }
    fn write_usize(&mut self, w: usize) {
        self.write_u64(w as u64);
    }
}

/// Bit pattern of a point: welding is by exact coordinates.
fn key(p: DVec3) -> [u64; 3] {
    // +0 and -0 weld together.
    let b = |x: f64| (x + 0.0).to_bits();
    [b(p.x), b(p.y), b(p.z)]
}

impl Topology {
    /// The adjacency of `tris` (face id = position), welded by exact coordinates through a
    /// hash table read in face order, so the vertex ids, and everything after, do not
    /// depend on the thread count.
    pub fn of(tris: impl IntoIterator<Item = [DVec3; 3]>) -> Topology {
        let tris = tris.into_iter();
        let mut ids: HashMap<[u64; 3], u32, BuildHasherDefault<WeldHasher>> =
            HashMap::with_capacity_and_hasher(tris.size_hint().0, Default::default());
        let mut pos: Vec<DVec3> = Vec::new();
        let faces: Vec<[u32; 3]> = tris
            .map(|t| {
                t.map(|p| {
                    *ids.entry(key(p)).or_insert_with(|| {
                        pos.push(p);
                        pos.len() as u32 - 1
                    })
                })
            })
            .collect();
        drop(ids);
        // Half-edges (lo, hi, opposite, face), sorted: grouped by edge.
        let mut half: Vec<(u32, u32, u32, u32)> = faces
            .iter()
            .enumerate()
            .flat_map(|(f, &v)| {
                (0..3).map(move |k| {
                    let (a, b, c) = (v[k], v[(k + 1) % 3], v[(k + 2) % 3]);
                    (a.min(b), a.max(b), c, f as u32)
                })
            })
            .collect();
        half.par_sort_unstable();
        let runs = 1 + half
            .windows(2)
            .filter(|w| (w[0].0, w[0].1) != (w[1].0, w[1].1))
            .count();
        let mut topo = Topology {
            pos,
            faces,
            ends: Vec::with_capacity(runs),
            start: Vec::with_capacity(runs + 1),
            sides: Vec::with_capacity(half.len()),
        };
        for (k, h) in half.iter().enumerate() {
            if k == 0 || (half[k - 1].0, half[k - 1].1) != (h.0, h.1) {
                topo.ends.push((h.0, h.1));
                topo.start.push(k as u32);
            }
            topo.sides.push((h.3, h.2));
        }
        topo.start.push(half.len() as u32);
        topo
    }

    /// Number of faces (the ids are 0..faces()).
    pub fn faces(&self) -> usize {
        self.faces.len()
    }

    /// Number of edges.
    pub fn edges(&self) -> usize {
        self.ends.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quad_welds_to_four_vertices_and_five_edges() {
        let (p0, p1, p2) = (DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0));
        let (neg, pos) = (DVec3::new(-0.0, 1.0, 0.0), DVec3::new(0.0, 1.0, 0.0));
        // The third face repeats the second, reversed, with +0 where the second has -0.
        let t = Topology::of([[p0, p1, p2], [p0, p2, neg], [pos, p2, p0]]);
        assert_eq!((t.pos.len(), t.faces(), t.edges()), (4, 3, 5));
        let diagonal = t.ends.iter().position(|&e| e == (0, 2)).unwrap();
        let on = &t.sides[t.start[diagonal] as usize..t.start[diagonal + 1] as usize];
        assert_eq!(on, &[(0, 1), (1, 3), (2, 3)]);
        // A point one ulp off is not welded.
        let off = DVec3::new(f64::from_bits(1.0f64.to_bits() + 1), 0.0, 0.0);
        let t = Topology::of([[p0, p1, p2], [p0, off, p2]]);
        assert_eq!(t.pos.len(), 4);
    }
}
