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
        // A key's words arrive as one slice of bytes (std hashes an integer slice so):
        // mixed a word at a time.
        for w in bytes.chunks(8) {
            let mut b = [0u8; 8];
            b[..w.len()].copy_from_slice(w);
            self.write_u64(u64::from_le_bytes(b));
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
    /// The adjacency of the triangle soup `tris` (face id = position), each corner its own
    /// vertex until the weld (`of_indexed`).
    pub fn of(tris: impl IntoIterator<Item = [DVec3; 3]>) -> Topology {
        let corners: Vec<DVec3> = tris.into_iter().flatten().collect();
        let faces: Vec<[u32; 3]> = (0..corners.len() as u32 / 3)
            .map(|f| [3 * f, 3 * f + 1, 3 * f + 2])
            .collect();
        Topology::of_indexed([(corners, faces.as_slice())])
    }

    /// The adjacency of indexed meshes, each given as its positions and its triangles as
    /// indices into them (every index in range), the faces numbered mesh after mesh in
    /// triangle order. The positions are welded through a hash table read in order (each
    /// position once, however many triangles share it), and the half-edges are grouped by
    /// a counting sort on their lower vertex, so the vertex ids, and everything after, do
    /// not depend on the thread count.
    pub fn of_indexed<'i, P: IntoIterator<Item = DVec3>>(
        meshes: impl IntoIterator<Item = (P, &'i [[u32; 3]])>,
    ) -> Topology {
        let mut ids: HashMap<[u64; 3], u32, BuildHasherDefault<WeldHasher>> = HashMap::default();
        let mut pos: Vec<DVec3> = Vec::new();
        let mut faces: Vec<[u32; 3]> = Vec::new();
        let mut local: Vec<u32> = Vec::new();
        for (positions, tris) in meshes {
            local.clear();
            let positions = positions.into_iter();
            ids.reserve(positions.size_hint().0);
            local.extend(positions.map(|p| {
                *ids.entry(key(p)).or_insert_with(|| {
                    pos.push(p);
                    pos.len() as u32 - 1
                })
            }));
            faces.extend(tris.iter().map(|t| t.map(|i| local[i as usize])));
        }
        drop(ids);
        // Half-edges by their lower vertex (counting sort: `first[v]..first[v + 1]` holds
        // vertex v's), each as (higher vertex, opposite vertex, face), in face order within
        // a vertex; then each vertex's few sorted, which orders all of them by (lower,
        // higher, opposite, face) and groups them by edge.
        let lower = |t: &[u32; 3], k: usize| t[k].min(t[(k + 1) % 3]) as usize;
        let mut first = vec![0u32; pos.len() + 1];
        for t in &faces {
            for k in 0..3 {
                first[lower(t, k) + 1] += 1;
            }
        }
        for v in 0..pos.len() {
            first[v + 1] += first[v];
        }
        let mut next = first.clone();
        let mut half = vec![(0u32, 0u32, 0u32); 3 * faces.len()];
        for (f, t) in faces.iter().enumerate() {
            for k in 0..3 {
                let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                let slot = &mut next[a.min(b) as usize];
                half[*slot as usize] = (a.max(b), c, f as u32);
                *slot += 1;
            }
        }
        drop(next);
        let mut topo = Topology {
            pos,
            faces,
            ends: Vec::new(),
            start: Vec::new(),
            sides: Vec::with_capacity(half.len()),
        };
        for lo in 0..topo.pos.len() {
            let (b0, b1) = (first[lo] as usize, first[lo + 1] as usize);
            let bucket = &mut half[b0..b1];
            bucket.sort_unstable();
            for (k, h) in bucket.iter().enumerate() {
                if k == 0 || bucket[k - 1].0 != h.0 {
                    topo.ends.push((lo as u32, h.0));
                    topo.start.push((b0 + k) as u32);
                }
                topo.sides.push((h.2, h.1));
            }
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

    /// An edge as its ends' coordinate bits (lower first) and its (face, opposite corner)
    /// list.
    type Meant = ([u64; 6], Vec<(u32, [u64; 3])>);

    /// Each edge as `Meant`, sorted: what the adjacency means, whatever the vertex ids.
    fn meaning(t: &Topology) -> Vec<Meant> {
        let k = |v: u32| key(t.pos[v as usize]);
        let mut out: Vec<_> = (0..t.edges())
            .map(|e| {
                let (a, b) = t.ends[e];
                let (ka, kb) = (k(a).min(k(b)), k(a).max(k(b)));
                let mut on: Vec<(u32, [u64; 3])> = t.sides
                    [t.start[e] as usize..t.start[e + 1] as usize]
                    .iter()
                    .map(|&(f, o)| (f, k(o)))
                    .collect();
                on.sort();
                ([ka[0], ka[1], ka[2], kb[0], kb[1], kb[2]], on)
            })
            .collect();
        out.sort();
        out
    }

    proptest::proptest! {
        /// Indexed meshes (positions shared between triangles, the same coordinates at two
        /// indices or in two meshes) weld to the adjacency of their triangles as a soup,
        /// and the edges come sorted with their faces in (opposite, face) order.
        #[test]
        fn indexed_meshes_weld_as_their_triangle_soup(
            grid in proptest::collection::vec(0u8..6, 4..24),
            tris in proptest::collection::vec((0usize..24, 0usize..24, 0usize..24, 0usize..2), 1..40),
        ) {
            // Positions on a small lattice, so that equal coordinates recur.
            let at = |i: usize| {
                let g = grid[i % grid.len()] as f64;
                DVec3::new(g, (g * 7.0) % 3.0, (i % 2) as f64)
            };
            let mut meshes: [(Vec<DVec3>, Vec<[u32; 3]>); 2] = Default::default();
            for m in &mut meshes {
                m.0 = (0..24).map(at).collect();
            }
            let mut soup = Vec::new();
            for &(a, b, c, m) in &tris {
                meshes[m].1.push([a as u32, b as u32, c as u32]);
            }
            for m in &meshes {
                soup.extend(m.1.iter().map(|t| t.map(|i| m.0[i as usize])));
            }
            let indexed = Topology::of_indexed(
                meshes.iter().map(|m| (m.0.iter().copied(), m.1.as_slice())),
            );
            let loose = Topology::of(soup.iter().copied());
            proptest::prop_assert_eq!(meaning(&indexed), meaning(&loose));
            proptest::prop_assert!(indexed.ends.windows(2).all(|w| w[0] < w[1]));
            for e in 0..indexed.edges() {
                let on = &indexed.sides[indexed.start[e] as usize..indexed.start[e + 1] as usize];
                proptest::prop_assert!(on.windows(2).all(|w| (w[0].1, w[0].0) <= (w[1].1, w[1].0)));
            }
        }
    }
}
