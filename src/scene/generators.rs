//! Procedural meshes used by the shipped scenes.
