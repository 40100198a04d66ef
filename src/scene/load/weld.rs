//! A placed mesh made ready to render: welded vertices, degenerate triangles skipped,
//! normals generated with a crease angle.

use super::*;

/// The bits of an f32 position, with -0 folded onto +0, for welding.
fn weld_key(p: [f32; 3]) -> [u32; 3] {
    p.map(|x| (x + 0.0).to_bits())
}

/// True for a triangle with a non-finite vertex, zero area (in f64) or collinear vertices.
pub(super) fn degenerate(t: [[f32; 3]; 3]) -> bool {
    if t.iter().flatten().any(|x| !x.is_finite()) {
        return true;
    }
    let [a, b, c] = t.map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64));
    let area2 = (b - a).cross(c - a).length();
    let longest = (b - a)
        .length_squared()
        .max((c - a).length_squared())
        .max((c - b).length_squared());
    !above(area2, 0.0) || area2 <= 1e-12 * longest
}

/// The file's positions placed by `linear` and `translate`, its normals by the inverse
/// transpose (dropped, with a warning, where one is zero or not finite), and its texture
/// coordinates in f32.
fn placed(raw: &RawMesh, linear: DMat3, translate: DVec3) -> Placed {
    let mut warning = None;
    let positions: Vec<[f32; 3]> = raw
        .positions
        .iter()
        .map(|p| (linear * vec3(*p) + translate).as_vec3().to_array())
        .collect();
    let normal_matrix = linear.inverse().transpose();
    let mut normals: Option<Vec<[f32; 3]>> = raw.normals.as_ref().map(|ns| {
        ns.iter()
            .map(|n| (normal_matrix * vec3(*n)).normalize().as_vec3().to_array())
            .collect()
    });
    if normals
        .as_ref()
        .is_some_and(|ns| ns.iter().flatten().any(|x| !x.is_finite()))
    {
        normals = None;
        warning =
            Some("zero or non-finite normals in the file; normals generated instead".to_string());
    }
    let uvs: Option<Vec<[f32; 2]>> = raw
        .texcoords
        .as_ref()
        .map(|t| t.iter().map(|c| c.map(|x| x as f32)).collect());
    Placed {
        positions,
        normals,
        uvs,
        warning,
    }
}

/// What `placed` gives.
struct Placed {
    positions: Vec<[f32; 3]>,
    normals: Option<Vec<[f32; 3]>>,
    uvs: Option<Vec<[f32; 2]>>,
    warning: Option<String>,
}

/// Places, welds, cleans and classifies one mesh. Returns the mesh, the number of
/// degenerate triangles skipped and a warning about its normals.
///
/// Positions are welded (equal f32 positions become one vertex) for the topology, so that
/// closedness does not depend on how the file split vertices for normals or texture
/// coordinates; normals and texture coordinates stay per face corner, so that a hard
/// edge of the file stays hard. A mesh without normals gets generated ones
/// (`generate_normals`, crease angle `smooth_deg`; 0 keeps it flat).
pub(super) fn finish(
    raw: RawMesh,
    linear: DMat3,
    translate: DVec3,
    albedo: [f32; 3],
    smooth_deg: f64,
) -> (Mesh, usize, Option<String>) {
    let Placed {
        positions,
        normals,
        uvs,
        warning,
    } = placed(&raw, linear, translate);
    let flip = linear.determinant() < 0.0;

    let mut map: HashMap<[u32; 3], u32> = HashMap::new();
    let mut remap = Vec::with_capacity(positions.len());
    let mut welded: Vec<[f32; 3]> = Vec::new();
    for p in &positions {
        let fresh = welded.len() as u32;
        let idx = if p.iter().all(|x| x.is_finite()) {
            *map.entry(weld_key(*p)).or_insert(fresh)
        } else {
            fresh
        };
        if idx == fresh {
            welded.push(*p);
        }
        remap.push(idx);
    }

    // Each attribute compacted to the entries that kept triangles use, in first-use order.
    let compact = |slot: &mut Vec<u32>, k: u32, count: &mut u32| -> u32 {
        let s = &mut slot[k as usize];
        if *s == u32::MAX {
            *s = *count;
            *count += 1;
        }
        *s
    };
    let mut skipped = 0;
    let mut used = vec![u32::MAX; welded.len()];
    let mut used_raw = vec![u32::MAX; positions.len()];
    let (mut n_pos, mut n_raw) = (0u32, 0u32);
    let mut indices = Vec::with_capacity(raw.indices.len());
    let mut corner_indices = Vec::new();
    let keep_corners = normals.is_some() || uvs.is_some();
    for t in &raw.indices {
        let mut r = *t;
        if flip {
            r.swap(1, 2);
        }
        let w = r.map(|k| remap[k as usize]);
        if w[0] == w[1] || w[1] == w[2] || w[0] == w[2] || degenerate(w.map(|k| welded[k as usize]))
        {
            skipped += 1;
            continue;
        }
        indices.push(w.map(|k| compact(&mut used, k, &mut n_pos)));
        if keep_corners {
            corner_indices.push(r.map(|k| compact(&mut used_raw, k, &mut n_raw)));
        }
    }
    // The inverse of each compaction: the source entry of each new one.
    let gather = |src: &[u32], n: u32| {
        let mut order = vec![0u32; n as usize];
        for (k, &s) in src.iter().enumerate() {
            if s != u32::MAX {
                order[s as usize] = k as u32;
            }
        }
        order
    };
    let pos_order = gather(&used, n_pos);
    let raw_order = gather(&used_raw, n_raw);
    let out_positions: Vec<[f32; 3]> = pos_order.iter().map(|&k| welded[k as usize]).collect();
    let pick = |v: &Vec<[f32; 3]>| raw_order.iter().map(|&k| v[k as usize]).collect::<Vec<_>>();
    let out_normals = normals.as_ref().map(pick);
    let out_uvs = uvs.map(|v| raw_order.iter().map(|&k| v[k as usize]).collect::<Vec<_>>());

    let (normals, normal_indices) = match out_normals {
        Some(ns) => (Some(ns), corner_indices.clone()),
        None if smooth_deg > 0.0 => {
            let (ns, idx) = generate_normals(&out_positions, &indices, smooth_deg);
            (Some(ns), idx)
        }
        None => (None, Vec::new()),
    };
    let uv_indices = if out_uvs.is_some() {
        corner_indices
    } else {
        Vec::new()
    };
    let mut mesh = Mesh {
        name: raw.name,
        positions: out_positions,
        normals,
        normal_indices,
        uvs: out_uvs,
        uv_indices,
        indices,
        albedo,
        ..Default::default()
    };
    mesh.closed = mesh.is_closed_manifold();
    (mesh, skipped, warning)
}

/// Most incident faces of one vertex compared pairwise; above it a vertex's corners share
/// one crease decision against the vertex's mean normal (a fan of thousands of triangles
/// would otherwise cost millions of dot products for one vertex).
const PAIRWISE_VALENCE: usize = 256;

/// Angle-weighted vertex normals with a crease angle, per face corner: the normal at
/// corner (t, v) is the sum, over the faces around vertex v whose normal is within
/// `crease_deg` of face t's, of each face's unit normal times its angle at v (Thuermer and
/// Wuethrich 1998: independent of how the surface is triangulated), normalised. Faces that
/// meet at more than the crease angle keep a hard edge. Returns the distinct normals and
/// each triangle's corner indices into them.
pub fn generate_normals(
    positions: &[[f32; 3]],
    indices: &[[u32; 3]],
    crease_deg: f64,
) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let p = |k: u32| {
        let v = positions[k as usize];
        DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)
    };
    let cos_crease = crease_deg.min(180.0).to_radians().cos();
    let faces: Vec<(DVec3, [f64; 3])> = indices
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(p);
            let n = (b - a).cross(c - a).normalize_or_zero();
            let angle = |o: DVec3, x: DVec3, y: DVec3| (x - o).angle_between(y - o);
            let ang = [angle(a, b, c), angle(b, c, a), angle(c, a, b)];
            (n, ang.map(|x| if x.is_finite() { x } else { 0.0 }))
        })
        .collect();
    // Corners around each vertex (compressed rows).
    let mut start = vec![0u32; positions.len() + 1];
    for t in indices {
        for &v in t {
            start[v as usize + 1] += 1;
        }
    }
    for i in 0..positions.len() {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut around = vec![(0u32, 0u8); indices.len() * 3];
    for (ti, t) in indices.iter().enumerate() {
        for (k, &v) in t.iter().enumerate() {
            around[fill[v as usize] as usize] = (ti as u32, k as u8);
            fill[v as usize] += 1;
        }
    }
    let mut normals: Vec<[f32; 3]> = Vec::new();
    let mut corner = vec![[0u32; 3]; indices.len()];
    let mut local: Vec<([f32; 3], u32)> = Vec::new();
    for v in 0..positions.len() {
        let ring = &around[start[v] as usize..start[v + 1] as usize];
        local.clear();
        let weighted = |&(t, k): &(u32, u8)| faces[t as usize].0 * faces[t as usize].1[k as usize];
        let mean = (ring.len() > PAIRWISE_VALENCE)
            .then(|| ring.iter().map(weighted).sum::<DVec3>().normalize_or_zero());
        for &(t, k) in ring {
            let nt = faces[t as usize].0;
            let sum: DVec3 = match mean {
                Some(m) if nt.dot(m) >= cos_crease => m,
                Some(_) => nt,
                None => ring
                    .iter()
                    .filter(|(t2, _)| faces[*t2 as usize].0.dot(nt) >= cos_crease)
                    .map(weighted)
                    .sum(),
            };
            let n = sum.try_normalize().unwrap_or(nt);
            let n = n.as_vec3().to_array();
            let id = match local.iter().find(|(m, _)| *m == n) {
                Some(&(_, id)) => id,
                None => {
                    let id = normals.len() as u32;
                    normals.push(n);
                    local.push((n, id));
                    id
                }
            };
            corner[t as usize][k as usize] = id;
        }
    }
    (normals, corner)
}
