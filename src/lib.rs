//! penumbra: exact soft shadows from linear light sources (tubes, strip lights, light
//! bars), cross-checked against Embree point sampling.
//!
//! The analytic side is the ray-oriented buffer of T. Tanaka and T. Takahashi, "Fast
//! Shadowing Algorithm for Linear Light Sources" (Computer Graphics Forum 14(3), 1995),
//! cited in these docs as "the paper" (`rob`; docs/light-model.md states the light model
//! both sides implement), which
//! computes, for every receiver point, the exact set of visible light segments; the closed
//! forms of `light` integrate the irradiance over that set. The conventional side
//! (`shadows::sampled`) samples the light with point lights and traces one Embree shadow
//! ray to each. Both implement the same light model, so that the sampled result converges
//! to the analytic one as the sample count rises.
//!
//! One pipeline serves every command: a [`Scene`] (loaded with [`load()`], or made in code
//! with [`SceneBuilder`]) is handed to Embree (`render::prepare`), its camera's primary
//! rays give the receivers, one shadow [`Method`] gives each receiver's irradiance from
//! each light (`render::shadow_pass_with`, the one receiver x light loop of
//! `shadows::analytic`, or Embree shadow rays), and Lambert and glossy shading give the
//! [`Frame`]. [`render()`] runs it all; [`probe()`] asks the same pass at given points.
//!
//! The example below is the README's "As a library" program: it needs `penumbra` (with
//! `default-features = false` when the lab is not wanted) and `toml = "0.8"` (the
//! generators' parameters are TOML tables) in the user's `Cargo.toml`.
//!
//! ```
//! use penumbra::{render, Method, SceneBuilder};
//!
//! fn main() -> Result<(), penumbra::Error> {
//!     // A floor and a box under one tube light, seen by a 48 x 36 camera.
//!     let scene = SceneBuilder::new([3.0, -4.0, 3.0], [0.0, 0.0, 0.3], 48, 36)
//!         .light([-1.0, 0.0, 2.0], [1.0, 0.0, 2.0], 3.0)
//!         .generator("plane", toml::toml! { size = [6, 6] })
//!         .generator("box", toml::toml! { min = [-0.4, -0.4, 0.0] max = [0.4, 0.4, 0.8] })
//!         .build()?;
//!     // The scene's own shadow method (analytic unless its [render] says otherwise).
//!     let method = Method::of_scene(&scene);
//!     let (frame, report) = render(&scene, &method, 1, &|_| {})?;
//!     assert_eq!(frame.pixels.len(), 48 * 36);
//!     // The box stands in receivers' light: candidates passed the buffer's five formulas.
//!     assert!(report.shadows.counters.passed > 0);
//!     // PNG (8-bit sRGB) or EXR (linear float), by the extension; exposure 0 stops.
//!     let path = std::env::temp_dir().join("penumbra-example.png");
//!     frame.write(&path, 0.0)?;
//!     print!("{}", report.summary());
//!     # assert!(path.exists());
//!     # std::fs::remove_file(&path).ok();
//!     Ok(())
//! }
//! ```
//!
//! The measurement lab (the stability cases, the paper's comparison `stats`, the compare
//! report with its plots and HTML) lives beside the core in `lab`, behind the cargo feature
//! `lab` (on by default, needed by the binary).
#![warn(missing_docs)]
#![deny(unsafe_code)]
// `!(a > b)` is the NaN-safe test used throughout the geometry: it is true when either side
// is NaN, so a non-finite value takes the rejecting branch instead of slipping through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

// The documented face: the modules a renderer's user reaches into, and the re-exports
// below. The others are the house (the buffer, the conventional methods, the shared
// visibility geometry, the Embree wrapper, files, limits, the machine, the CLI's stdio):
// public so that the tests, the benches and the binary can reach them, hidden from the
// documentation because they are not a promise to a library user.
pub mod error;
pub mod farm;
#[cfg(feature = "lab")]
pub mod lab;
pub mod light;
pub mod probe;
pub mod render;
pub mod scene;
pub mod shadows;

#[doc(hidden)]
pub mod conventional;
#[doc(hidden)]
pub mod embree;
#[doc(hidden)]
pub mod files;
#[doc(hidden)]
pub mod limits;
#[doc(hidden)]
pub mod machine;
#[doc(hidden)]
pub mod rng;
#[doc(hidden)]
pub mod rob;
#[doc(hidden)]
pub mod specular;
#[doc(hidden)]
pub mod stdio;
#[doc(hidden)]
pub mod visibility;

pub use error::{Error, Result};
pub use light::{Emission, LinearLight};
pub use probe::{probe, ProbeOptions, ProbePoint, ProbeRow};
pub use render::{render, render_within, Frame, Limits, RenderReport, Stage};
// `scene::load::load`, not `scene::load`: the latter names the function and the module
// `scene::load` alike, and would put a second, module `load` at the root.
pub use scene::load::load;
pub use scene::{Camera, Mesh, RenderSettings, Sampling, Scene, SceneBuilder, ShadowMode};
pub use shadows::{Method, Receiver, Selection, SelectionOptions, ShadowResult};
