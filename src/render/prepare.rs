//! The scene handed to Embree: the primary-visibility scene (lamps included) and, where
//! shadow rays will be traced and the scene has lamps, the lamp-free one they trace.

use super::*;

/// A scene handed to Embree.
pub struct Prepared {
    /// The committed Embree scene of primary visibility: the meshes and the lamps.
    pub embree: embree::Scene,
    /// The meshes alone, for shadow rays, where the scene has lamps (None: `embree` holds
    /// the meshes alone). Lamps are masked out of shadow rays, but curve geometry in a scene
    /// slows Embree's coherent shadow streams severely (docs/performance-log.md, "Embree and
    /// the shadow rays"), so the sampled baseline traces a scene without them.
    pub shadow: Option<embree::Scene>,
    /// Scene mesh of each Embree geometry ID; `meshes.len() + l` for the lamp of light l.
    pub geom_mesh: Vec<usize>,
    /// Seconds to build it.
    pub build_s: f64,
}

impl Prepared {
    /// The scene shadow rays trace: the meshes alone, with the same geometry IDs (and so
    /// the same triangle keys) as in `embree`, since the meshes are added first there.
    pub fn shadow_scene(&self) -> &embree::Scene {
        self.shadow.as_ref().unwrap_or(&self.embree)
    }
}

/// Builds the Embree scenes of all meshes, for any shadow method.
pub fn prepare(scene: &Scene) -> Result<Prepared, EmbreeError> {
    prepare_with(scene, true)
}

/// Builds the Embree scene of primary visibility and, when `shadow_rays` (sampled
/// shadows will trace) and the scene has lamps, the lamp-free scene shadow rays trace
/// (`Prepared::shadow`); without `shadow_rays` that second scene is left out, and
/// `shadow_scene` falls back to the primary scene (correct, the lamps being masked out of
/// shadow rays, but slower).
pub fn prepare_with(scene: &Scene, shadow_rays: bool) -> Result<Prepared, EmbreeError> {
    let t = Instant::now();
    let device = embree::Device::new()?;
    // The meshes in scene order (geometry IDs 0.. for the non-empty ones), the same in
    // both scenes, so that geometry IDs and triangle keys agree between them.
    let meshes = |filter: bool| -> Result<(embree::SceneBuilder, Vec<usize>), EmbreeError> {
        let mut b = device.scene_builder()?;
        // Embree's own default: the high-quality (SAH spatial split) build is far slower at
        // 10^6 triangles for little tracing speed (docs/performance-log.md, "Embree and the
        // shadow rays").
        b.set_build_quality(embree::BuildQuality::Medium);
        b.set_context_filter(filter);
        let mut geom_mesh = Vec::new();
        for (i, m) in scene.meshes.iter().enumerate() {
            if m.indices.is_empty() {
                continue;
            }
            let g = b.add_triangles(&m.positions, &m.indices)? as usize;
            if geom_mesh.len() <= g {
                geom_mesh.resize(g + 1, usize::MAX);
            }
            geom_mesh[g] = i;
        }
        Ok((b, geom_mesh))
    };
    let lamps: Vec<usize> = (0..scene.lights.len())
        .filter(|&li| {
            let r = scene.lights[li].radius as f32;
            r > 0.0 && r.is_finite()
        })
        .collect();
    // Shadow rays trace the meshes with the receiver-exclusion filter; where there are
    // lamps, primary rays trace a scene of their own with them (see `Prepared::shadow`).
    // (Without a second scene, shadow rays would trace this one: it then carries the filter.)
    let (mut b, mut geom_mesh) = meshes(lamps.is_empty() || !shadow_rays)?;
    // The lamps: capsules seen by primary rays only (embree::LAMP_MASK).
    for &li in &lamps {
        let l = &scene.lights[li];
        let rel = |p: glam::DVec3| (p - scene.origin).as_vec3().to_array();
        let g = b.add_capsule(rel(l.a), rel(l.b), l.radius as f32, embree::LAMP_MASK)? as usize;
        if geom_mesh.len() <= g {
            geom_mesh.resize(g + 1, usize::MAX);
        }
        geom_mesh[g] = scene.meshes.len() + li;
    }
    let embree = b.commit()?;
    let shadow = if lamps.is_empty() || !shadow_rays {
        None
    } else {
        Some(meshes(true)?.0.commit()?)
    };
    Ok(Prepared {
        embree,
        shadow,
        geom_mesh,
        build_s: t.elapsed().as_secs_f64(),
    })
}
