//! Procedural meshes used by the shipped scenes.
//!
//! A scene names a generator `kind` and gives it a table of parameters; [`generate`] turns
//! them into a [`Mesh`]. Every kind has a parameter struct (documented below, with units
//! and defaults) deserialized with `deny_unknown_fields`, so a misspelt key is an error
//! rather than a silent default. All lengths are in scene units; z is up; each generator
//! builds its geometry in its own local frame (the loader applies the user transform).
//!
//! | kind       | default triangles | closed                         | normals |
//! |------------|-------------------|--------------------------------|---------|
//! | `plane`    | 2                 | no (open rectangle, faces +z)  | none    |
//! | `box`      | 12                | yes                            | none    |
//! | `sphere`   | 960               | yes                            | smooth  |
//! | `cylinder` | 256               | yes with `caps` (64, open, without) | smooth |
//! | `grid`     | 216               | yes (union of closed bars)     | none    |
//! | `blocks`   | 1200              | yes (union of closed columns)  | none    |
//! | `teapot`   | 5424              | yes (body, spout, handle each closed) | smooth |
//! | `airplane` | 404               | yes (union of closed parts)    | none    |
//!
//! Guarantees for every generated mesh: all coordinates finite in f32, no triangle of zero
//! area (checked after the conversion to f32; parameters too small to represent are an
//! error), at most [`MAX_TRIANGLES`] triangles (checked before anything is allocated),
//! solids oriented outward (counter-clockwise seen from outside). `closed` is set by
//! construction, and the tests check that it agrees with [`Mesh::is_closed_manifold`] and
//! that closed meshes have a positive [`Mesh::signed_volume`]. Meshes made of several closed
//! parts (bars, columns, teapot parts, airplane parts) keep the parts' vertices separate,
//! so the union is a closed manifold even where parts overlap or touch.

use std::f64::consts::{PI, TAU};

use glam::{DVec2, DVec3};
use serde::de::DeserializeOwned;
use serde::Deserialize;

use super::Mesh;
use crate::rng::Rng;

/// A generator's parameters were wrong.
#[derive(Debug, thiserror::Error)]
#[error("generator `{kind}`: {message}")]
pub struct GeneratorError {
    /// The generator kind as written in the scene.
    pub kind: String,
    /// What was wrong and what was expected.
    pub message: String,
}

/// The generator kinds that [`generate`] knows.
pub const KINDS: &[&str] = &[
    "plane", "box", "sphere", "cylinder", "grid", "blocks", "teapot", "airplane",
];

/// The most triangles one generated mesh may have.
pub const MAX_TRIANGLES: u64 = 20_000_000;

/// Bound on any single count parameter, checked before the triangle total (so that the
/// products below cannot overflow).
const MAX_COUNT: i64 = 1_000_000;

/// Default albedo; the scene usually overrides it.
const DEFAULT_ALBEDO: [f32; 3] = [0.8, 0.8, 0.8];

/// Builds the mesh of generator `kind` from its parameter table.
pub fn generate(kind: &str, params: &toml::Table) -> Result<Mesh, GeneratorError> {
    let built = match kind {
        "plane" => parse(params).and_then(|p| plane(&p)),
        "box" => parse(params).and_then(|p| box_mesh(&p)),
        "sphere" => parse(params).and_then(|p| sphere(&p)),
        "cylinder" => parse(params).and_then(|p| cylinder(&p)),
        "grid" => parse(params).and_then(|p| grid(&p)),
        "blocks" => parse(params).and_then(|p| blocks(&p)),
        "teapot" => parse(params).and_then(|p| teapot(&p)),
        "airplane" => parse(params).and_then(|p| airplane(&p)),
        _ => Err(format!(
            "unknown generator kind; known kinds: {}",
            KINDS
                .iter()
                .map(|k| format!("`{k}`"))
                .collect::<Vec<_>>()
                .join(", ")
        )),
    };
    built
        .and_then(|(b, closed)| b.finish(kind, closed))
        .map_err(|message| GeneratorError {
            kind: kind.to_string(),
            message,
        })
}

// ---------------------------------------------------------------------------------------
// Parameters
// ---------------------------------------------------------------------------------------

/// `plane`: a rectangle in z = 0, facing +z, split into `subdivisions` x `subdivisions`
/// quads of two triangles each (2 n^2 triangles; default 2). Open: `closed = false`.
/// Flat: no vertex normals.
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlaneParams {
    /// Extent `[sx, sy]` along x and y, scene units, each > 0. Default `[1.0, 1.0]`.
    pub size: [f64; 2],
    /// Center `[x, y]` of the rectangle (it lies in z = 0). Default `[0.0, 0.0]`.
    pub center: [f64; 2],
    /// Quads per side, 1 ..= 3162 (2 n^2 <= 20 million). Default 1.
    pub subdivisions: i64,
}

impl Default for PlaneParams {
    fn default() -> Self {
        PlaneParams {
            size: [1.0, 1.0],
            center: [0.0, 0.0],
            subdivisions: 1,
        }
    }
}

/// `box`: an axis-aligned box, 8 shared vertices and 12 triangles, closed, flat (no
/// vertex normals).
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BoxParams {
    /// Minimum corner, scene units. Default `[-0.5, -0.5, -0.5]`.
    pub min: [f64; 3],
    /// Maximum corner; each coordinate strictly greater than `min`'s. Default
    /// `[0.5, 0.5, 0.5]`.
    pub max: [f64; 3],
}

impl Default for BoxParams {
    fn default() -> Self {
        BoxParams {
            min: [-0.5; 3],
            max: [0.5; 3],
        }
    }
}

/// `sphere`: a UV sphere with smooth normals, closed. The poles are single vertices
/// joined to the first ring by triangle fans (no degenerate triangles):
/// 2 `segments` (`rings` - 1) triangles, 960 by default.
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SphereParams {
    /// Center, scene units. Default `[0.0, 0.0, 0.0]`.
    pub center: [f64; 3],
    /// Radius, scene units, > 0. Default 1.0.
    pub radius: f64,
    /// Divisions in longitude, >= 3. Default 32.
    pub segments: i64,
    /// Divisions in latitude (pole to pole), >= 2. Default 16.
    pub rings: i64,
}

impl Default for SphereParams {
    fn default() -> Self {
        SphereParams {
            center: [0.0; 3],
            radius: 1.0,
            segments: 32,
            rings: 16,
        }
    }
}

/// `cylinder`: a cylinder along z with its base at z = 0 and its axis through the origin.
/// Side normals are smooth (radial). With `caps` (the default) it is closed: each cap is a
/// fan to the center plus a narrow annulus out to the side's rim, whose inner ring sits at
/// 0.99 `radius` and carries the cap's flat normal, so that the caps shade flat while the
/// mesh stays one closed manifold. Triangles: 8 `segments` with caps (256 by default),
/// 2 `segments` without (then open, `closed = false`).
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CylinderParams {
    /// Radius, scene units, > 0. Default 0.5.
    pub radius: f64,
    /// Height, scene units, > 0 (the cylinder spans z in [0, height]). Default 1.0.
    pub height: f64,
    /// Divisions around the axis, >= 3. Default 32.
    pub segments: i64,
    /// Close the ends with flat caps. Default true.
    pub caps: bool,
}

impl Default for CylinderParams {
    fn default() -> Self {
        CylinderParams {
            radius: 0.5,
            height: 1.0,
            segments: 32,
            caps: true,
        }
    }
}

/// `grid`: the square lattice of bars of the paper's Picture 3.4, centred on the z axis.
/// `cells` + 1 bars run along x and as many along y, each a closed box (12 triangles), so
/// 24 (`cells` + 1) triangles, 216 by default; closed (a union of closed boxes), flat.
/// Bars along x span z in [`z`, `z` + `thickness`]; bars along y are inset vertically by
/// 1 % of min(`bar_width`, `thickness`) on both sides, and all bars overhang the lattice by
/// that amount past the outermost bars, so no two bars have coplanar overlapping faces.
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GridParams {
    /// Distance between the outermost bar center lines, scene units, > 0. Default 1.5.
    pub size: f64,
    /// Cells per side, 1 ..= 100000 (and 24 (cells + 1) <= 20 million). Default 8.
    pub cells: i64,
    /// Width of a bar, scene units, > 0 and < `size` / `cells`. Default 0.03.
    pub bar_width: f64,
    /// Vertical thickness of a bar, scene units, > 0. Default 0.03.
    pub thickness: f64,
    /// Height of the bars' bottom faces. Default 1.3 (above a default teapot).
    pub z: f64,
}

impl Default for GridParams {
    fn default() -> Self {
        GridParams {
            size: 1.5,
            cells: 8,
            bar_width: 0.03,
            thickness: 0.03,
            z: 1.3,
        }
    }
}

/// `blocks`: Picture 3.3's square blocks randomly pulled up or pushed down: an `n` x `n`
/// array of square columns, centred on the z axis, standing on z = 0, each a closed box with
/// a height drawn uniformly from [`min_height`, `max_height`] by `rng::Rng::new(seed)` (row
/// by row, x fastest). 12 n^2 triangles (1200 by default; n = 300 gives 1.08 million);
/// closed (a union of closed boxes), flat. With `gap = 0` neighbouring columns touch along
/// coplanar faces (their vertices stay separate).
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BlocksParams {
    /// Columns per side, 1 ..= 1290 (12 n^2 <= 20 million). Default 10.
    pub n: i64,
    /// Side of a column's square footprint, scene units, > 0. Default 0.1.
    pub cell: f64,
    /// Gap between neighbouring columns, scene units, >= 0. Default 0.0.
    pub gap: f64,
    /// Lowest column height, scene units, > 0. Default 0.05.
    pub min_height: f64,
    /// Highest column height, scene units, >= `min_height`. Default 0.25.
    pub max_height: f64,
    /// Seed of the heights (any integer; the same seed gives the same mesh). Default 1.
    pub seed: i64,
}

impl Default for BlocksParams {
    fn default() -> Self {
        BlocksParams {
            n: 10,
            cell: 0.1,
            gap: 0.0,
            min_height: 0.05,
            max_height: 0.25,
            seed: 1,
        }
    }
}

/// `teapot`: a Utah-teapot-like pot standing on z = 0 with smooth normals, made of up to
/// three closed parts that interpenetrate (no CSG): the body, a surface of revolution of
/// the Utah teapot's profile curves (bottom, belly, shoulder, rim, a groove, the lid and
/// its knob; single pole vertices with triangle fans at the bottom and the knob), closed
/// by construction; the spout, a tapering tube swept along a curved path; and the handle,
/// a tube swept along a C-shaped path. The tube ends are capped (hidden inside the body at
/// the roots). The spout points along +x, the handle along -x.
///
/// Triangles: 5424 at `detail` = 1 (body 3456, spout 1104, handle 864); they grow as
/// `detail`^2 (about 1.1 million at `detail` = 14). Closed.
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TeapotParams {
    /// Overall height (bottom to top of the knob), scene units, > 0. Default 1.0; the
    /// belly's radius is then 0.635.
    pub scale: f64,
    /// Tessellation density, (0, 64]: divisions around and along every part scale
    /// linearly with it. Default 1.0.
    pub detail: f64,
    /// Include the spout. Default true.
    pub spout: bool,
    /// Include the handle. Default true.
    pub handle: bool,
}

impl Default for TeapotParams {
    fn default() -> Self {
        TeapotParams {
            scale: 1.0,
            detail: 1.0,
            spout: true,
            handle: true,
        }
    }
}

/// `airplane`: a low-poly airplane, nose toward +x, centred at the origin, flat-shaded,
/// 404 triangles, closed (a union of closed parts): a fuselage lofted from 9 twelve-sided
/// sections between pointed nose and tail (216 triangles), two engine nacelles
/// (eight-sided, pointed, 64 each), and two wings, two tailplane halves and a fin, each a
/// tapered closed hexahedron (12 each). The wings sit low with a little dihedral.
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AirplaneParams {
    /// Fuselage length along x, scene units, > 0 (the wingspan is about the same).
    /// Default 1.0.
    pub length: f64,
}

impl Default for AirplaneParams {
    fn default() -> Self {
        AirplaneParams { length: 1.0 }
    }
}

/// Deserializes `params` into `T`. On failure the message names the offending key: as
/// serde's message does for unknown fields, otherwise as a `parameter `key`:` prefix (the
/// key being the first one that fails on its own).
fn parse<T: DeserializeOwned>(params: &toml::Table) -> Result<T, String> {
    match toml::Value::Table(params.clone()).try_into::<T>() {
        Ok(v) => Ok(v),
        Err(e) => {
            let full = e.to_string();
            // toml appends "in `key`" on a line of its own; the prefix below says it.
            let first = full.lines().next().unwrap_or("").trim().to_string();
            for (key, value) in params {
                let mut single = toml::Table::new();
                single.insert(key.clone(), value.clone());
                if toml::Value::Table(single).try_into::<T>().is_err() {
                    if first.contains(&format!("`{key}`")) {
                        return Err(first);
                    }
                    return Err(format!("parameter `{key}`: {first}"));
                }
            }
            Err(full.lines().map(str::trim).collect::<Vec<_>>().join("; "))
        }
    }
}

fn positive(key: &str, x: f64) -> Result<f64, String> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(format!("`{key}` must be a finite number > 0 (got {x})"))
    }
}

fn finite(key: &str, x: f64) -> Result<f64, String> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(format!("`{key}` must be a finite number (got {x})"))
    }
}

fn finite_vec(key: &str, v: &[f64]) -> Result<(), String> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(format!("`{key}` must have finite components (got {v:?})"))
    }
}

fn count(key: &str, n: i64, min: i64, max: i64) -> Result<usize, String> {
    if (min..=max).contains(&n) {
        Ok(n as usize)
    } else {
        Err(format!(
            "`{key}` must be an integer in [{min}, {max}] (got {n})"
        ))
    }
}

fn triangle_limit(what: &str, n: u64) -> Result<(), String> {
    if n <= MAX_TRIANGLES {
        Ok(())
    } else {
        Err(format!(
            "{what} would make {n} triangles; the limit is {MAX_TRIANGLES} per generated mesh"
        ))
    }
}

// ---------------------------------------------------------------------------------------
// Mesh building
// ---------------------------------------------------------------------------------------

/// Geometry in f64 while it is built.
struct Builder {
    pos: Vec<DVec3>,
    nrm: Option<Vec<DVec3>>,
    idx: Vec<[u32; 3]>,
}

type Built = (Builder, bool);

impl Builder {
    fn new(smooth: bool, vertices: usize, triangles: usize) -> Self {
        Builder {
            pos: Vec::with_capacity(vertices),
            nrm: smooth.then(|| Vec::with_capacity(vertices)),
            idx: Vec::with_capacity(triangles),
        }
    }

    #[inline]
    fn vertex(&mut self, p: DVec3, n: DVec3) -> u32 {
        let i = self.pos.len() as u32;
        self.pos.push(p);
        if let Some(nrm) = &mut self.nrm {
            nrm.push(n.normalize_or(DVec3::Z));
        }
        i
    }

    #[inline]
    fn tri(&mut self, a: u32, b: u32, c: u32) {
        self.idx.push([a, b, c]);
    }

    /// Quad a b c d (counter-clockwise seen from its front) as two triangles.
    #[inline]
    fn quad(&mut self, a: u32, b: u32, c: u32, d: u32) {
        self.idx.push([a, b, c]);
        self.idx.push([a, c, d]);
    }

    fn scale(&mut self, k: f64) {
        for p in &mut self.pos {
            *p *= k;
        }
    }

    /// Converts to the f32 mesh, checking what f32 could break: finite coordinates and
    /// triangles of non-zero area.
    fn finish(self, kind: &str, closed: bool) -> Result<Mesh, String> {
        let positions: Vec<[f32; 3]> = self
            .pos
            .iter()
            .map(|p| [p.x as f32, p.y as f32, p.z as f32])
            .collect();
        if let Some(p) = positions.iter().find(|p| !p.iter().all(|x| x.is_finite())) {
            return Err(format!(
                "a vertex is not finite in f32 ({p:?}): the parameters are too large"
            ));
        }
        for (i, t) in self.idx.iter().enumerate() {
            let [a, b, c] = t.map(|k| {
                let p = positions[k as usize];
                DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
            });
            if (b - a).cross(c - a) == DVec3::ZERO {
                return Err(format!(
                    "triangle {i} has zero area in f32: the sizes are too small for f32 \
                     (relative to the coordinates' magnitude)"
                ));
            }
        }
        let normals = self.nrm.map(|n| {
            n.iter()
                .map(|v| [v.x as f32, v.y as f32, v.z as f32])
                .collect()
        });
        let mesh = Mesh {
            name: kind.to_string(),
            positions,
            normals,
            indices: self.idx,
            albedo: DEFAULT_ALBEDO,
            closed,
            ..Default::default()
        };
        debug_assert!(
            mesh.triangle_count() > 50_000 || mesh.is_closed_manifold() == closed,
            "generator `{kind}`: closed flag disagrees with is_closed_manifold"
        );
        Ok(mesh)
    }
}

/// Box corner order: corner `i` takes the max of x when bit 0 is set, of y for bit 1, of z
/// for bit 2. Faces as quads, counter-clockwise seen from outside.
const HEXA_FACES: [[usize; 4]; 6] = [
    [0, 4, 6, 2], // -x
    [1, 3, 7, 5], // +x
    [0, 1, 5, 4], // -y
    [2, 6, 7, 3], // +y
    [0, 2, 3, 1], // -z
    [4, 5, 7, 6], // +z
];

/// Adds a closed hexahedron (12 triangles) from 8 corners in box order (see
/// [`HEXA_FACES`]); a mirrored corner set is reordered so that the faces point outward.
fn hexa(b: &mut Builder, mut c: [DVec3; 8]) {
    let det = (c[1] - c[0]).dot((c[2] - c[0]).cross(c[4] - c[0]));
    if det < 0.0 {
        c = std::array::from_fn(|i| c[i ^ 1]);
    }
    let base = b.pos.len() as u32;
    for p in c {
        b.vertex(p, DVec3::Z);
    }
    for f in HEXA_FACES {
        let [p, q, r, s] = f.map(|k| base + k as u32);
        b.quad(p, q, r, s);
    }
}

fn box_corners(lo: DVec3, hi: DVec3) -> [DVec3; 8] {
    std::array::from_fn(|i| {
        DVec3::new(
            if i & 1 != 0 { hi.x } else { lo.x },
            if i & 2 != 0 { hi.y } else { lo.y },
            if i & 4 != 0 { hi.z } else { lo.z },
        )
    })
}

/// One cross-section of a swept surface: a circle of radius `r` about `c` in the plane
/// spanned by `n` and `b`, with `t` = `n` x `b` the direction of travel. The vertex normal
/// is `nr` * radial + `nt` * `t`.
#[derive(Clone, Copy, Debug)]
struct Section {
    c: DVec3,
    n: DVec3,
    b: DVec3,
    t: DVec3,
    r: f64,
    nr: f64,
    nt: f64,
}

impl Section {
    /// A section perpendicular to z (for surfaces of revolution about z).
    fn about_z(c: DVec3, r: f64, nr: f64, nt: f64) -> Self {
        Section {
            c,
            n: DVec3::X,
            b: DVec3::Y,
            t: DVec3::Z,
            r,
            nr,
            nt,
        }
    }
}

/// How a swept surface ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum End {
    /// The end section is a single point (its radius is ignored), joined by a fan.
    Pole,
    /// A flat cap (fan plus a narrow annulus, so that it can shade flat).
    Cap,
    /// Left open.
    Open,
}

/// Radius of a cap's inner ring, relative to the section's.
const CAP_RING: f64 = 0.99;

/// Triangles made by [`sweep`].
fn sweep_triangles(sections: usize, q: usize, start: End, end: End) -> u64 {
    let poles = (start == End::Pole) as usize + (end == End::Pole) as usize;
    let rings = sections.saturating_sub(poles) as u64;
    let q = q as u64;
    let mut n = 2 * q * rings.saturating_sub(1);
    for e in [start, end] {
        n += match e {
            End::Pole => q,
            End::Cap => 3 * q,
            End::Open => 0,
        };
    }
    n
}

/// Vertices made by [`sweep`].
fn sweep_vertices(sections: usize, q: usize, start: End, end: End) -> usize {
    let mut n = sections * q;
    for e in [start, end] {
        match e {
            End::Pole => n = n + 1 - q,
            End::Cap => n += q + 1,
            End::Open => {}
        }
    }
    n
}

/// Sweeps a circle with `q` divisions through `secs`, consecutive sections forming bands of
/// quads. Outward (counter-clockwise from outside) when the surface lies to the right of
/// its direction of travel, seen with the section's `n` x `b` = `t`: e.g. a profile going
/// up the outside of a solid of revolution about z, or a tube travelling along `t`.
/// Requires at least one ring section besides the poles.
fn sweep(b: &mut Builder, secs: &[Section], q: usize, start: End, end: End) {
    let trig: Vec<(f64, f64)> = (0..q)
        .map(|j| {
            let a = TAU * j as f64 / q as f64;
            (a.cos(), a.sin())
        })
        .collect();
    let first = usize::from(start == End::Pole);
    let last = secs.len() - usize::from(end == End::Pole);
    debug_assert!(last > first);
    let at = |base: u32, j: usize| base + (j % q) as u32;
    let mut prev: Option<u32> = None;
    let mut first_ring = 0;
    for s in &secs[first..last] {
        let base = b.pos.len() as u32;
        for &(c, sn) in &trig {
            let radial = s.n * c + s.b * sn;
            b.vertex(s.c + radial * s.r, radial * s.nr + s.t * s.nt);
        }
        match prev {
            Some(p) => {
                for j in 0..q {
                    b.quad(at(p, j), at(p, j + 1), at(base, j + 1), at(base, j));
                }
            }
            None => first_ring = base,
        }
        prev = Some(base);
    }
    let last_ring = prev.expect("a ring section");
    for (e, ring, s, forward) in [
        (start, first_ring, secs[0], false),
        (end, last_ring, secs[secs.len() - 1], true),
    ] {
        let outward = if forward { s.t } else { -s.t };
        match e {
            End::Open => {}
            End::Pole => {
                let nt = if s.nt != 0.0 { s.nt.signum() } else { 1.0 };
                let p = b.vertex(s.c, s.t * nt);
                for j in 0..q {
                    if forward {
                        b.tri(at(ring, j), at(ring, j + 1), p);
                    } else {
                        b.tri(p, at(ring, j + 1), at(ring, j));
                    }
                }
            }
            End::Cap => {
                let inner = b.pos.len() as u32;
                for &(c, sn) in &trig {
                    let radial = s.n * c + s.b * sn;
                    b.vertex(s.c + radial * (s.r * CAP_RING), outward);
                }
                let center = b.vertex(s.c, outward);
                for j in 0..q {
                    let (o0, o1) = (at(ring, j), at(ring, j + 1));
                    let (i0, i1) = (at(inner, j), at(inner, j + 1));
                    if forward {
                        b.quad(o0, o1, i1, i0);
                        b.tri(center, i0, i1);
                    } else {
                        b.quad(o0, i0, i1, o1);
                        b.tri(center, i1, i0);
                    }
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// The generators
// ---------------------------------------------------------------------------------------

fn plane(p: &PlaneParams) -> Result<Built, String> {
    let sx = positive("size[0]", p.size[0])?;
    let sy = positive("size[1]", p.size[1])?;
    finite_vec("center", &p.center)?;
    let n = count("subdivisions", p.subdivisions, 1, MAX_COUNT)?;
    let tris = 2 * (n as u64) * (n as u64);
    triangle_limit("`subdivisions`", tris)?;
    let mut b = Builder::new(false, (n + 1) * (n + 1), tris as usize);
    let lo = DVec2::new(p.center[0] - sx / 2.0, p.center[1] - sy / 2.0);
    for j in 0..=n {
        for i in 0..=n {
            let x = lo.x + sx * i as f64 / n as f64;
            let y = lo.y + sy * j as f64 / n as f64;
            b.vertex(DVec3::new(x, y, 0.0), DVec3::Z);
        }
    }
    let w = (n + 1) as u32;
    for j in 0..n as u32 {
        for i in 0..n as u32 {
            let a = j * w + i;
            b.quad(a, a + 1, a + w + 1, a + w);
        }
    }
    Ok((b, false))
}

fn box_mesh(p: &BoxParams) -> Result<Built, String> {
    finite_vec("min", &p.min)?;
    finite_vec("max", &p.max)?;
    if (0..3).any(|k| p.max[k] <= p.min[k]) {
        return Err(format!(
            "`max` must exceed `min` in every coordinate (got min {:?}, max {:?})",
            p.min, p.max
        ));
    }
    let mut b = Builder::new(false, 8, 12);
    hexa(
        &mut b,
        box_corners(DVec3::from_array(p.min), DVec3::from_array(p.max)),
    );
    Ok((b, true))
}

fn sphere(p: &SphereParams) -> Result<Built, String> {
    finite_vec("center", &p.center)?;
    let r = positive("radius", p.radius)?;
    let q = count("segments", p.segments, 3, MAX_COUNT)?;
    let rings = count("rings", p.rings, 2, MAX_COUNT)?;
    let (start, end) = (End::Pole, End::Pole);
    let tris = sweep_triangles(rings + 1, q, start, end);
    triangle_limit("`segments` x `rings`", tris)?;
    let c = DVec3::from_array(p.center);
    let secs: Vec<Section> = (0..=rings)
        .map(|i| {
            let th = PI * i as f64 / rings as f64;
            let (s, co) = th.sin_cos();
            Section::about_z(c - DVec3::Z * (r * co), r * s, s, -co)
        })
        .collect();
    let mut b = Builder::new(
        true,
        sweep_vertices(secs.len(), q, start, end),
        tris as usize,
    );
    sweep(&mut b, &secs, q, start, end);
    Ok((b, true))
}

fn cylinder(p: &CylinderParams) -> Result<Built, String> {
    let r = positive("radius", p.radius)?;
    let h = positive("height", p.height)?;
    let q = count("segments", p.segments, 3, MAX_COUNT)?;
    let e = if p.caps { End::Cap } else { End::Open };
    let tris = sweep_triangles(2, q, e, e);
    triangle_limit("`segments`", tris)?;
    let secs = [
        Section::about_z(DVec3::ZERO, r, 1.0, 0.0),
        Section::about_z(DVec3::Z * h, r, 1.0, 0.0),
    ];
    let mut b = Builder::new(true, sweep_vertices(2, q, e, e), tris as usize);
    sweep(&mut b, &secs, q, e, e);
    Ok((b, p.caps))
}

fn grid(p: &GridParams) -> Result<Built, String> {
    let size = positive("size", p.size)?;
    let cells = count("cells", p.cells, 1, 100_000)?;
    let w = positive("bar_width", p.bar_width)?;
    let t = positive("thickness", p.thickness)?;
    let z = finite("z", p.z)?;
    let pitch = size / cells as f64;
    if w >= pitch {
        return Err(format!(
            "`bar_width` ({w}) must be less than `size` / `cells` ({pitch}), or the bars merge"
        ));
    }
    let bars = 2 * (cells + 1);
    let tris = 12 * bars as u64;
    triangle_limit("`cells`", tris)?;
    let d = 0.01 * w.min(t);
    let half = size / 2.0;
    let reach = half + w / 2.0 + d;
    let mut b = Builder::new(false, 8 * bars, tris as usize);
    for k in 0..=cells {
        let y = -half + pitch * k as f64;
        hexa(
            &mut b,
            box_corners(
                DVec3::new(-reach, y - w / 2.0, z),
                DVec3::new(reach, y + w / 2.0, z + t),
            ),
        );
    }
    for k in 0..=cells {
        let x = -half + pitch * k as f64;
        hexa(
            &mut b,
            box_corners(
                DVec3::new(x - w / 2.0, -reach, z + d),
                DVec3::new(x + w / 2.0, reach, z + t - d),
            ),
        );
    }
    Ok((b, true))
}

fn blocks(p: &BlocksParams) -> Result<Built, String> {
    let n = count("n", p.n, 1, 100_000)?;
    let cell = positive("cell", p.cell)?;
    let gap = finite("gap", p.gap)?;
    if gap < 0.0 {
        return Err(format!("`gap` must be >= 0 (got {gap})"));
    }
    let h0 = positive("min_height", p.min_height)?;
    let h1 = finite("max_height", p.max_height)?;
    if h1 < h0 {
        return Err(format!(
            "`max_height` ({h1}) must be >= `min_height` ({h0})"
        ));
    }
    let tris = 12 * (n as u64) * (n as u64);
    triangle_limit("`n`", tris)?;
    let pitch = cell + gap;
    let start = -(n as f64 * cell + (n - 1) as f64 * gap) / 2.0;
    let mut rng = Rng::new(p.seed as u64);
    let mut b = Builder::new(false, 8 * n * n, tris as usize);
    for j in 0..n {
        let y = start + pitch * j as f64;
        for i in 0..n {
            let x = start + pitch * i as f64;
            let h = rng.range(h0, h1);
            hexa(
                &mut b,
                box_corners(DVec3::new(x, y, 0.0), DVec3::new(x + cell, y + cell, h)),
            );
        }
    }
    Ok((b, true))
}

/// Piece of the teapot body's profile, in the (r, z) half plane, Utah teapot units
/// (height 3.15).
enum Piece {
    /// Cubic Bezier with its base number of intervals.
    Bezier([[f64; 2]; 4], usize),
    /// Straight segment with its base number of intervals.
    Line([f64; 2], [f64; 2], usize),
}

impl Piece {
    fn intervals(&self) -> usize {
        match self {
            Piece::Bezier(_, n) | Piece::Line(_, _, n) => *n,
        }
    }

    /// Point and derivative at parameter `t` in [0, 1].
    fn eval(&self, t: f64) -> (DVec2, DVec2) {
        match self {
            Piece::Bezier(p, _) => bezier(p, t),
            Piece::Line(a, b, _) => {
                let (a, b) = (DVec2::from_array(*a), DVec2::from_array(*b));
                (a + (b - a) * t, b - a)
            }
        }
    }
}

/// The profile, from the bottom pole up the outside, over the rim, down into the groove
/// around the lid and over the lid to the knob's pole. The Bezier control points are the
/// Utah teapot's (Newell's) rotationally symmetric patches; the straight piece closes the
/// gap between the rim and the lid.
const TEAPOT_PROFILE: &[Piece] = &[
    Piece::Bezier([[0.0, 0.0], [1.425, 0.0], [1.5, 0.075], [1.5, 0.15]], 5),
    Piece::Bezier([[1.5, 0.15], [1.5, 0.225], [2.0, 0.45], [2.0, 0.9]], 6),
    Piece::Bezier([[2.0, 0.9], [2.0, 1.35], [1.75, 1.875], [1.5, 2.4]], 8),
    Piece::Bezier(
        [[1.5, 2.4], [1.4375, 2.53125], [1.3375, 2.53125], [1.4, 2.4]],
        4,
    ),
    Piece::Line([1.4, 2.4], [1.3, 2.4], 1),
    Piece::Bezier([[1.3, 2.4], [1.3, 2.55], [0.4, 2.55], [0.2, 2.7]], 6),
    Piece::Bezier([[0.2, 2.7], [0.0, 2.85], [0.8, 3.15], [0.0, 3.15]], 7),
];

const TEAPOT_HEIGHT: f64 = 3.15;

/// Spout center line (x, z) and radii at its root and tip, Utah units.
const SPOUT_PATH: [[f64; 2]; 4] = [[1.55, 0.75], [2.55, 0.8], [2.55, 1.8], [3.1, 2.35]];
const SPOUT_RADII: [f64; 2] = [0.38, 0.13];
/// Handle center line (x, z) and radius, Utah units.
const HANDLE_PATH: [[f64; 2]; 4] = [[-1.4, 2.05], [-2.9, 2.3], [-3.0, 0.75], [-1.6, 0.65]];
const HANDLE_RADIUS: f64 = 0.13;

fn bezier(p: &[[f64; 2]; 4], t: f64) -> (DVec2, DVec2) {
    let [a, b, c, d] = p.map(DVec2::from_array);
    let s = 1.0 - t;
    let pos = a * (s * s * s) + b * (3.0 * s * s * t) + c * (3.0 * s * t * t) + d * (t * t * t);
    let der = (b - a) * (3.0 * s * s) + (c - b) * (6.0 * s * t) + (d - c) * (3.0 * t * t);
    (pos, der)
}

fn scaled(base: usize, detail: f64) -> usize {
    ((base as f64 * detail).round() as usize).max(1)
}

/// Samples the body profile: points (r, z) and outward unit normals (nr, nz). Where two
/// pieces meet at a crease, the two one-sided normals are averaged.
fn teapot_profile(detail: f64) -> Vec<(DVec2, DVec2)> {
    let mut out: Vec<(DVec2, DVec2)> = Vec::new();
    let normal = |tangent: DVec2| DVec2::new(tangent.y, -tangent.x).normalize_or(DVec2::Y);
    for piece in TEAPOT_PROFILE {
        let n = scaled(piece.intervals(), detail);
        for k in 0..=n {
            let (pos, der) = piece.eval(k as f64 / n as f64);
            let nrm = normal(der);
            if k == 0 {
                if let Some(last) = out.last_mut() {
                    last.1 = (last.1 + nrm).normalize_or(nrm);
                    continue;
                }
            }
            out.push((pos, nrm));
        }
    }
    out
}

/// Sections of a tube along a planar (x, z) Bezier path with linearly varying radius.
fn tube_sections(path: &[[f64; 2]; 4], r0: f64, r1: f64, k: usize) -> Vec<Section> {
    (0..=k)
        .map(|i| {
            let t = i as f64 / k as f64;
            let (pos, der) = bezier(path, t);
            let tan = DVec3::new(der.x, 0.0, der.y);
            let speed = tan.length();
            let tan = tan / speed;
            let bn = DVec3::Y;
            let n = bn.cross(tan);
            // d r / d s, tilting the normal back on a widening tube.
            let slope = (r1 - r0) / speed;
            let len = (1.0 + slope * slope).sqrt();
            Section {
                c: DVec3::new(pos.x, 0.0, pos.y),
                n,
                b: bn,
                t: tan,
                r: r0 + (r1 - r0) * t,
                nr: 1.0 / len,
                nt: -slope / len,
            }
        })
        .collect()
}

fn teapot(p: &TeapotParams) -> Result<Built, String> {
    let scale = positive("scale", p.scale)?;
    let detail = positive("detail", p.detail)?;
    if detail > 64.0 {
        return Err(format!("`detail` must be at most 64 (got {detail})"));
    }
    let body_q = scaled(48, detail).max(3);
    let profile = teapot_profile(detail);
    let body: Vec<Section> = profile
        .iter()
        .map(|&(rz, n)| Section::about_z(DVec3::new(0.0, 0.0, rz.y), rz.x, n.x, n.y))
        .collect();
    let mut parts: Vec<(Vec<Section>, usize, End)> = vec![(body, body_q, End::Pole)];
    if p.spout {
        let secs = tube_sections(
            &SPOUT_PATH,
            SPOUT_RADII[0],
            SPOUT_RADII[1],
            scaled(20, detail),
        );
        parts.push((secs, scaled(24, detail).max(3), End::Cap));
    }
    if p.handle {
        let secs = tube_sections(
            &HANDLE_PATH,
            HANDLE_RADIUS,
            HANDLE_RADIUS,
            scaled(24, detail),
        );
        parts.push((secs, scaled(16, detail).max(3), End::Cap));
    }
    let tris: u64 = parts
        .iter()
        .map(|(s, q, e)| sweep_triangles(s.len(), *q, *e, *e))
        .sum();
    triangle_limit("`detail`", tris)?;
    let verts = parts
        .iter()
        .map(|(s, q, e)| sweep_vertices(s.len(), *q, *e, *e))
        .sum();
    let mut b = Builder::new(true, verts, tris as usize);
    for (secs, q, e) in &parts {
        sweep(&mut b, secs, *q, *e, *e);
    }
    b.scale(scale / TEAPOT_HEIGHT);
    Ok((b, true))
}

/// Airplane fuselage stations from tail to nose: (x, radius, z of the axis), length 1.
const FUSELAGE: [[f64; 3]; 11] = [
    [-0.5, 0.0, 0.03],
    [-0.48, 0.012, 0.03],
    [-0.4, 0.025, 0.025],
    [-0.25, 0.045, 0.012],
    [-0.1, 0.058, 0.0],
    [0.15, 0.062, 0.0],
    [0.32, 0.058, 0.0],
    [0.42, 0.045, -0.003],
    [0.47, 0.03, -0.006],
    [0.495, 0.014, -0.008],
    [0.5, 0.0, -0.01],
];
/// Nacelle stations from back to front, relative to the nacelle's center.
const NACELLE: [[f64; 2]; 6] = [
    [-0.09, 0.0],
    [-0.08, 0.015],
    [-0.04, 0.028],
    [0.1, 0.03],
    [0.12, 0.022],
    [0.125, 0.0],
];

/// A tapered slab: root and tip chords given as (leading x, trailing x), at the
/// span-wise points `root` and `tip` (3D centers of the chord line, the x of which is
/// ignored), with thicknesses. `thick_axis` is the direction of thickness.
fn slab(
    b: &mut Builder,
    root: DVec3,
    tip: DVec3,
    chords: [[f64; 2]; 2],
    thickness: [f64; 2],
    thick_axis: DVec3,
) {
    let mut c = [DVec3::ZERO; 8];
    for (s, (center, (chord, th))) in [root, tip]
        .into_iter()
        .zip(chords.into_iter().zip(thickness))
        .enumerate()
    {
        for (e, x) in [chord[1], chord[0]].into_iter().enumerate() {
            for (h, side) in [-0.5, 0.5].into_iter().enumerate() {
                let p = DVec3::new(x, center.y, center.z) + thick_axis * (side * th);
                c[e | (s << 1) | (h << 2)] = p;
            }
        }
    }
    hexa(b, c);
}

fn airplane(p: &AirplaneParams) -> Result<Built, String> {
    let length = positive("length", p.length)?;
    let mut b = Builder::new(false, 400, 404);
    // Fuselage, travelling along +x: n = y, b = z, t = x.
    let loft = |st: &[[f64; 2]], axis: DVec3| -> Vec<Section> {
        st.iter()
            .map(|s| Section {
                c: axis + DVec3::X * s[0],
                n: DVec3::Y,
                b: DVec3::Z,
                t: DVec3::X,
                r: s[1],
                nr: 1.0,
                nt: 0.0,
            })
            .collect()
    };
    let fus: Vec<Section> = FUSELAGE
        .iter()
        .map(|s| Section {
            c: DVec3::new(s[0], 0.0, s[2]),
            n: DVec3::Y,
            b: DVec3::Z,
            t: DVec3::X,
            r: s[1],
            nr: 1.0,
            nt: 0.0,
        })
        .collect();
    sweep(&mut b, &fus, 12, End::Pole, End::Pole);
    for side in [-1.0, 1.0] {
        let nac = loft(&NACELLE, DVec3::new(0.0, 0.2 * side, -0.04));
        sweep(&mut b, &nac, 8, End::Pole, End::Pole);
        // Wing: root inside the fuselage, tip with dihedral.
        slab(
            &mut b,
            DVec3::new(0.0, 0.01 * side, -0.02),
            DVec3::new(0.0, 0.5 * side, 0.01),
            [[0.12, -0.13], [-0.05, -0.15]],
            [0.03, 0.012],
            DVec3::Z,
        );
        // Tailplane.
        slab(
            &mut b,
            DVec3::new(0.0, 0.005 * side, 0.025),
            DVec3::new(0.0, 0.18 * side, 0.03),
            [[-0.36, -0.48], [-0.43, -0.49]],
            [0.012, 0.006],
            DVec3::Z,
        );
    }
    // Fin: "span" along z, thickness along y.
    slab(
        &mut b,
        DVec3::new(0.0, 0.0, 0.02),
        DVec3::new(0.0, 0.0, 0.2),
        [[-0.33, -0.49], [-0.44, -0.5]],
        [0.012, 0.006],
        DVec3::Y,
    );
    b.scale(length);
    Ok((b, true))
}

// ---------------------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;

    fn table(s: &str) -> toml::Table {
        s.parse().expect("valid toml")
    }

    fn gen(kind: &str, params: &str) -> Mesh {
        generate(kind, &table(params)).unwrap_or_else(|e| panic!("{e}"))
    }

    fn err(kind: &str, params: &str) -> String {
        match generate(kind, &table(params)) {
            Ok(m) => panic!(
                "{kind} {params}: expected an error, got {} triangles",
                m.triangle_count()
            ),
            Err(e) => e.to_string(),
        }
    }

    /// The invariants every generated mesh must have.
    fn check(m: &Mesh) {
        assert!(m.triangle_count() > 0, "{}", m.name);
        assert!(
            m.positions.iter().flatten().all(|x| x.is_finite()),
            "{}: non-finite coordinate",
            m.name
        );
        for i in 0..m.triangle_count() {
            for &k in &m.indices[i] {
                assert!((k as usize) < m.positions.len());
            }
            let [a, b, c] = m
                .triangle(i)
                .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64));
            assert!(
                (b - a).cross(c - a).length() > 0.0,
                "{}: triangle {i} degenerate",
                m.name
            );
        }
        if let Some(n) = &m.normals {
            assert_eq!(n.len(), m.positions.len(), "{}", m.name);
            for v in n {
                let l = (v[0] as f64).hypot(v[1] as f64).hypot(v[2] as f64);
                assert!((l - 1.0).abs() < 1e-5, "{}: normal length {l}", m.name);
            }
        }
        assert_eq!(m.closed, m.is_closed_manifold(), "{}: closed flag", m.name);
        if m.closed {
            assert!(
                m.signed_volume() > 0.0,
                "{}: volume {}",
                m.name,
                m.signed_volume()
            );
        }
        assert_eq!(m.albedo, [0.8, 0.8, 0.8]);
    }

    #[test]
    fn defaults_have_documented_counts_and_invariants() {
        let expect = [
            ("plane", 2, false, false),
            ("box", 12, true, false),
            ("sphere", 960, true, true),
            ("cylinder", 256, true, true),
            ("grid", 216, true, false),
            ("blocks", 1200, true, false),
            ("teapot", 5424, true, true),
            ("airplane", 404, true, false),
        ];
        assert_eq!(KINDS.len(), expect.len());
        for (kind, tris, closed, smooth) in expect {
            let m = gen(kind, "");
            assert_eq!(m.name, kind);
            check(&m);
            assert_eq!(m.triangle_count(), tris, "{kind}");
            assert_eq!(m.closed, closed, "{kind}");
            assert_eq!(m.normals.is_some(), smooth, "{kind}");
        }
    }

    #[test]
    fn non_default_parameters_keep_invariants() {
        for (kind, params, tris) in [
            (
                "plane",
                "subdivisions = 5\nsize = [2, 3]\ncenter = [1, -1]",
                50,
            ),
            ("sphere", "segments = 3\nrings = 2", 6),
            (
                "sphere",
                "segments = 7\nrings = 3\ncenter = [1, 2, 3]\nradius = 0.1",
                28,
            ),
            ("cylinder", "segments = 3", 24),
            ("cylinder", "caps = false", 64),
            ("grid", "cells = 1", 48),
            ("blocks", "n = 1", 12),
            (
                "blocks",
                "n = 7\ngap = 0.02\nmin_height = 1\nmax_height = 1",
                588,
            ),
            ("teapot", "detail = 0.01", 84),
            ("teapot", "spout = false\nhandle = false\nscale = 3", 3456),
            ("teapot", "detail = 2.5", 0),
            ("airplane", "length = 20", 404),
        ] {
            let m = gen(kind, params);
            check(&m);
            if tris > 0 {
                assert_eq!(m.triangle_count(), tris, "{kind} {params}");
            }
        }
    }

    #[test]
    fn plane_faces_up_and_spans_its_size() {
        let m = gen("plane", "size = [4, 2]\ncenter = [1, 0]\nsubdivisions = 3");
        for i in 0..m.triangle_count() {
            let [a, b, c] = m
                .triangle(i)
                .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64));
            assert!((b - a).cross(c - a).z > 0.0);
        }
        let area: f64 = (0..m.triangle_count())
            .map(|i| {
                let [a, b, c] = m
                    .triangle(i)
                    .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64));
                (b - a).cross(c - a).length() / 2.0
            })
            .sum();
        assert!((area - 8.0).abs() < 1e-5);
        let xs: Vec<f32> = m.positions.iter().map(|p| p[0]).collect();
        assert_eq!(xs.iter().cloned().fold(f32::MAX, f32::min), -1.0);
        assert_eq!(xs.iter().cloned().fold(f32::MIN, f32::max), 3.0);
    }

    #[test]
    fn box_volume_is_exact() {
        let m = gen("box", "min = [0, 0, 0]\nmax = [1, 2, 3]");
        check(&m);
        assert_eq!(m.signed_volume(), 6.0);
        let m = gen("box", "min = [-1.5, 2, -4]\nmax = [0.5, 2.5, 4]");
        assert_eq!(m.signed_volume(), 8.0);
    }

    #[test]
    fn sphere_volume_converges() {
        // The UV sphere is the convex hull of points on the sphere (its quads are planar
        // isosceles trapezoids), so its volume is below 4/3 pi r^3, and every face's plane
        // lies at a distance >= r cos(rho) from the center, rho being the angular
        // circumradius of a face, at most half the diagonal: rho^2 <= ((2 pi / segments)^2
        // + (pi / rings)^2) / 4. Hence 0 < 1 - V / V0 <= 1 - cos^3(rho) <= 1.5 rho^2.
        let r = 2.0;
        let v0 = 4.0 / 3.0 * PI * r * r * r;
        let mut last = f64::INFINITY;
        for (q, rings) in [(8, 4), (32, 16), (128, 64), (256, 128)] {
            let m = gen(
                "sphere",
                &format!("radius = {r}\nsegments = {q}\nrings = {rings}"),
            );
            let deficit = 1.0 - m.signed_volume() / v0;
            let rho2 = ((TAU / q as f64).powi(2) + (PI / rings as f64).powi(2)) / 4.0;
            // 1e-6: f32 rounding of the vertices.
            assert!(deficit > -1e-6, "{q}x{rings}: {deficit}");
            assert!(
                deficit <= 1.5 * rho2 + 1e-6,
                "{q}x{rings}: {deficit} vs {rho2}"
            );
            assert!(deficit < last);
            last = deficit;
        }
        assert!(last < 1e-3);
    }

    #[test]
    fn sphere_normals_are_radial() {
        let m = gen("sphere", "center = [1, 2, 3]\nradius = 0.5");
        let n = m.normals.as_ref().unwrap();
        for (p, n) in m.positions.iter().zip(n) {
            for k in 0..3 {
                let radial = (p[k] - [1.0, 2.0, 3.0][k]) / 0.5;
                assert!((radial - n[k]).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn cylinder_volume_is_the_prism_volume() {
        let (r, h, q) = (0.7, 2.0, 40);
        let m = gen(
            "cylinder",
            &format!("radius = {r}\nheight = {h}\nsegments = {q}"),
        );
        check(&m);
        let v = q as f64 / 2.0 * r * r * (TAU / q as f64).sin() * h;
        assert!((m.signed_volume() / v - 1.0).abs() < 1e-5);
        let zs = m.positions.iter().map(|p| p[2]);
        assert_eq!(zs.clone().fold(f32::MAX, f32::min), 0.0);
        assert_eq!(zs.fold(f32::MIN, f32::max), 2.0);
    }

    #[test]
    fn blocks_are_deterministic_and_seeded() {
        let a = gen("blocks", "seed = 5");
        let b = gen("blocks", "seed = 5");
        let c = gen("blocks", "seed = 6");
        assert_eq!(a.positions, b.positions);
        assert_eq!(a.indices, b.indices);
        assert_ne!(a.positions, c.positions);
        // Heights inside the range.
        let m = gen("blocks", "min_height = 0.2\nmax_height = 0.3\nseed = -3");
        let zmax = m.positions.iter().map(|p| p[2]).fold(0.0, f32::max);
        let zmin = m.positions.iter().map(|p| p[2]).fold(1.0, f32::min);
        assert!(zmax < 0.3 + 1e-6 && zmax > 0.2);
        assert_eq!(zmin, 0.0);
    }

    #[test]
    fn blocks_scale_to_a_million_triangles() {
        let t = std::time::Instant::now();
        let m = gen("blocks", "n = 300");
        assert_eq!(m.triangle_count(), 1_080_000);
        assert_eq!(m.positions.len(), 720_000);
        assert!(t.elapsed().as_secs_f64() < 1.0, "{:?}", t.elapsed());
    }

    #[test]
    fn teapot_is_about_one_unit_high_and_detailed() {
        let m = gen("teapot", "");
        assert!(m.triangle_count() > 3000);
        let zs = m.positions.iter().map(|p| p[2]);
        let (lo, hi) = (
            zs.clone().fold(f32::MAX, f32::min),
            zs.fold(f32::MIN, f32::max),
        );
        assert!(lo.abs() < 1e-6 && (hi - 1.0).abs() < 1e-6, "{lo} {hi}");
        let big = gen("teapot", "detail = 14");
        assert!(big.triangle_count() > 1_000_000);
    }

    #[test]
    fn grid_bars_span_the_size() {
        let m = gen(
            "grid",
            "size = 2\ncells = 4\nbar_width = 0.1\nthickness = 0.2\nz = 1",
        );
        check(&m);
        let xs = m.positions.iter().map(|p| p[0]);
        let hi = xs.fold(f32::MIN, f32::max);
        assert!((hi - (1.0 + 0.05 + 0.001)).abs() < 1e-6);
        assert_eq!(m.triangle_count(), 24 * 5);
    }

    #[test]
    fn bad_parameters_name_the_key() {
        let cases = [
            ("sphere", "radiu = 1", "radiu"),
            ("sphere", "radius = -1", "radius"),
            ("sphere", "radius = \"big\"", "radius"),
            ("sphere", "segments = 2", "segments"),
            ("sphere", "segments = 1000000000000", "segments"),
            ("sphere", "segments = 100000\nrings = 100000", "segments"),
            ("sphere", "segments = 2.5", "segments"),
            ("sphere", "center = [1, 2]", "center"),
            ("grid", "cells = 0", "cells"),
            ("grid", "bar_width = 1", "bar_width"),
            ("blocks", "n = 2000", "20000000"),
            ("blocks", "n = -1", "`n`"),
            ("blocks", "gap = -0.1", "gap"),
            ("blocks", "min_height = 0.5\nmax_height = 0.1", "max_height"),
            ("blocks", "seed = 1.5", "seed"),
            ("box", "min = [0, 0, 0]\nmax = [1, 0, 1]", "max"),
            ("plane", "size = [1, 0]", "size"),
            ("plane", "subdivisions = 5000", "20000000"),
            ("cylinder", "height = nan", "height"),
            ("cylinder", "caps = 1", "caps"),
            ("teapot", "detail = 1000", "detail"),
            ("teapot", "detail = 0", "detail"),
            ("airplane", "length = inf", "length"),
            ("airplane", "wings = 2", "wings"),
        ];
        for (kind, params, key) in cases {
            let e = err(kind, params);
            assert!(e.contains(key), "{kind} {params}: {e}");
            assert!(e.contains(kind), "{e}");
        }
        let e = err("torus", "");
        for k in KINDS {
            assert!(e.contains(k), "{e}");
        }
    }

    #[test]
    fn too_small_for_f32_is_an_error() {
        let e = err("sphere", "center = [1e6, 1e6, 1e6]\nradius = 1e-9");
        assert!(e.contains("f32"), "{e}");
        let e = err("box", "min = [0, 0, 0]\nmax = [1e39, 1, 1]");
        assert!(e.contains("f32"), "{e}");
    }
}
