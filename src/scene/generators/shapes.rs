//! The simple solids and the plane: `plane`, `box`, `sphere`, `cylinder`, each a
//! parameter struct (its defaults and units) and the function that builds it.

use std::f64::consts::PI;

use glam::{DVec2, DVec3};
use serde::Deserialize;

use super::builder::{
    box_corners, hexa, sweep, sweep_triangles, sweep_vertices, Builder, Built, End, Section,
};
use super::{count, finite_vec, positive, triangle_limit, MAX_COUNT};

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

pub(super) fn plane(p: &PlaneParams) -> Result<Built, String> {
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

pub(super) fn box_mesh(p: &BoxParams) -> Result<Built, String> {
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

pub(super) fn sphere(p: &SphereParams) -> Result<Built, String> {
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

pub(super) fn cylinder(p: &CylinderParams) -> Result<Built, String> {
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
