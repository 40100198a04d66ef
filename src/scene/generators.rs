//! Procedural meshes used by the shipped scenes.

use super::Mesh;

/// A generator's parameters were wrong.
#[derive(Debug, thiserror::Error)]
#[error("generator `{kind}`: {message}")]
pub struct GeneratorError {
    /// The generator kind as written in the scene.
    pub kind: String,
    /// What was wrong and what was expected.
    pub message: String,
}

/// Builds the mesh of generator `kind` from its parameter table.
pub fn generate(kind: &str, _params: &toml::Table) -> Result<Mesh, GeneratorError> {
    Err(GeneratorError {
        kind: kind.to_string(),
        message: "unknown generator".to_string(),
    })
}
