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
//! The kinds live by family: `shapes` (plane, box, sphere, cylinder), `lattices` (grid,
//! blocks), `teapot` and `airplane`, each with its parameter struct; `builder` holds the
//! f64 mesh builder, the hexahedron and the sweep they share, and this module the
//! dispatch, the parameter parsing and the checks every kind applies.
//!
//! Guarantees for every generated mesh: all coordinates finite in f32, no triangle of zero
//! area (checked after the conversion to f32; parameters too small to represent are an
//! error), at most [`MAX_TRIANGLES`] triangles (checked before anything is allocated),
//! solids oriented outward (counter-clockwise seen from outside). `closed` is set by
//! construction, and the tests check that it agrees with [`Mesh::is_closed_manifold`] and
//! that closed meshes have a positive [`Mesh::signed_volume`]. Meshes made of several closed
//! parts (bars, columns, teapot parts, airplane parts) keep the parts' vertices separate,
//! so the union is a closed manifold even where parts overlap or touch.

use serde::de::DeserializeOwned;

use super::Mesh;

mod airplane;
mod builder;
mod lattices;
mod shapes;
mod teapot;
#[cfg(test)]
mod tests;

use airplane::airplane;
pub use airplane::AirplaneParams;
use lattices::{blocks, grid};
pub use lattices::{BlocksParams, GridParams};
use shapes::{box_mesh, cylinder, plane, sphere};
pub use shapes::{BoxParams, CylinderParams, PlaneParams, SphereParams};
use teapot::teapot;
pub use teapot::TeapotParams;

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
pub(super) const MAX_COUNT: i64 = 1_000_000;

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

pub(super) fn positive(key: &str, x: f64) -> Result<f64, String> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(format!("`{key}` must be a finite number > 0 (got {x})"))
    }
}

pub(super) fn finite(key: &str, x: f64) -> Result<f64, String> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(format!("`{key}` must be a finite number (got {x})"))
    }
}

pub(super) fn finite_vec(key: &str, v: &[f64]) -> Result<(), String> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(format!("`{key}` must have finite components (got {v:?})"))
    }
}

pub(super) fn count(key: &str, n: i64, min: i64, max: i64) -> Result<usize, String> {
    if (min..=max).contains(&n) {
        Ok(n as usize)
    } else {
        Err(format!(
            "`{key}` must be an integer in [{min}, {max}] (got {n})"
        ))
    }
}

pub(super) fn triangle_limit(what: &str, n: u64) -> Result<(), String> {
    if n <= MAX_TRIANGLES {
        Ok(())
    } else {
        Err(format!(
            "{what} would make {n} triangles; the limit is {MAX_TRIANGLES} per generated mesh"
        ))
    }
}
