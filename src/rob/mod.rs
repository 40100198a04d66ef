//! The ray-oriented buffer for linear light sources (seed chapter 3), made exact.
//!
//! Phases, one file each: `frame` (the light's frame, cylindrical coordinates, sectors and
//! bands), `occluders` (scene triangles in f64 and back-face culling), `pieces` (trapezia
//! and their bounds), `buffer` (the cylindrical scan-conversion and the shadowing
//! algorithm), `clip` (the light clipper and the visible-interval set), `brute` (the
//! brute-force reference).

pub mod brute;
pub mod buffer;
pub mod clip;
pub mod frame;
pub mod occluders;
pub mod pieces;

pub use brute::Brute;
pub use buffer::{BuildStats, QueryCounters, Rob, RobOptions};
pub use occluders::Occluders;
