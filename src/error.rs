//! The crate's one error type: whatever a library call can fail with, each variant the
//! error of the module that raised it (they name the file, line and expected value where
//! a user's input is at fault).

/// Any error of the library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A scene file (or a built scene) was refused.
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    /// A command-line override is out of range.
    #[error(transparent)]
    Override(#[from] crate::scene::overrides::OverrideError),
    /// A light's description was refused.
    #[error(transparent)]
    Light(#[from] crate::light::LightError),
    /// Embree, a structure's resolution, an overflow or the memory estimate refused the
    /// render.
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
    /// An image could not be written.
    #[error(transparent)]
    Output(#[from] crate::render::OutputError),
    /// Regions could not be merged into a frame.
    #[error(transparent)]
    Merge(#[from] crate::render::merge::MergeError),
    /// A farm job could not be described.
    #[error(transparent)]
    Farm(#[from] crate::farm::FarmError),
    /// A probe points file was refused.
    #[error(transparent)]
    Probe(#[from] crate::probe::ProbeError),
}

/// `Result` with the crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
