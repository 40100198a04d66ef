//! A scene made in code: the same description a scene file gives (camera, lights, meshes,
//! render settings), assembled by calls, then loaded by the scene loader itself, so that a
//! scene built here is validated, placed and cleaned exactly as one read from a file.
//!
//! ```
//! use penumbra::scene::{SceneBuilder, ShadowMode};
//! let scene = SceneBuilder::new([4.0, -4.0, 3.0], [0.0, 0.0, 0.5], 64, 48)
//!     .light([-1.0, 0.0, 2.0], [1.0, 0.0, 2.0], 2.0)
//!     .generator("plane", toml::toml! { size = [6, 6] })
//!     .generator("box", toml::toml! { min = [-0.5, -0.5, 0.0] max = [0.5, 0.5, 1.0] })
//!     .albedo([0.8, 0.2, 0.2])
//!     .shadows(ShadowMode::Analytic)
//!     .build()?;
//! assert_eq!((scene.lights.len(), scene.meshes.len()), (1, 2));
//! # Ok::<(), penumbra::scene::SceneError>(())
//! ```

use std::path::{Path, PathBuf};

use toml::{Table, Value};

use super::{load_str, Sampling, Scene, SceneError, ShadowMode};

/// The name errors of a built scene carry in place of a file name.
pub const BUILT_SCENE: &str = "<scene built in code>";

/// Builds a [`Scene`] by calls; [`SceneBuilder::build`] validates it as the loader
/// validates a scene file (docs/scene-format.md), and its errors name the key at fault.
#[derive(Clone, Debug)]
pub struct SceneBuilder {
    camera: Table,
    lights: Vec<Value>,
    meshes: Vec<Value>,
    render: Table,
    base_dir: PathBuf,
}

fn vec3(v: [f64; 3]) -> Value {
    Value::Array(v.iter().map(|&x| Value::Float(x)).collect())
}

impl SceneBuilder {
    /// A scene seen from `eye` looking at `look_at` (z up, 60 degrees of vertical field of
    /// view unless `fov_deg` says), rendered at `width` x `height` pixels.
    pub fn new(eye: [f64; 3], look_at: [f64; 3], width: u32, height: u32) -> SceneBuilder {
        let mut camera = Table::new();
        camera.insert("eye".into(), vec3(eye));
        camera.insert("look_at".into(), vec3(look_at));
        camera.insert("width".into(), Value::Integer(width.into()));
        camera.insert("height".into(), Value::Integer(height.into()));
        SceneBuilder {
            camera,
            lights: Vec::new(),
            meshes: Vec::new(),
            render: Table::new(),
            base_dir: PathBuf::from("."),
        }
    }

    /// The camera's up direction (default +z).
    pub fn up(mut self, up: [f64; 3]) -> Self {
        self.camera.insert("up".into(), vec3(up));
        self
    }

    /// The camera's vertical field of view, in degrees.
    pub fn fov_deg(mut self, fov: f64) -> Self {
        self.camera.insert("fov_deg".into(), Value::Float(fov));
        self
    }

    /// A white tube light from `a` to `b` of `intensity` (docs/light-model.md); `light_color`
    /// and `light_radius` set the colour and the lamp radius of the last light added.
    pub fn light(mut self, a: [f64; 3], b: [f64; 3], intensity: f64) -> Self {
        let mut t = Table::new();
        t.insert("a".into(), vec3(a));
        t.insert("b".into(), vec3(b));
        t.insert("intensity".into(), Value::Float(intensity));
        self.lights.push(Value::Table(t));
        self
    }

    /// The colour of the last light added (linear RGB).
    pub fn light_color(self, c: [f64; 3]) -> Self {
        self.set_last_light("color", vec3(c))
    }

    /// The radius of the visible lamp of the last light added (0: none).
    pub fn light_radius(self, r: f64) -> Self {
        self.set_last_light("radius", Value::Float(r))
    }

    fn set_last_light(mut self, key: &str, v: Value) -> Self {
        if let Some(Value::Table(t)) = self.lights.last_mut() {
            t.insert(key.into(), v);
        }
        self
    }

    /// A procedural mesh (`plane`, `box`, `sphere`, ... with the parameters of the scene
    /// format's `[[mesh]] generator`).
    pub fn generator(mut self, kind: &str, params: Table) -> Self {
        let mut t = Table::new();
        t.insert("generator".into(), Value::String(kind.into()));
        t.insert("params".into(), Value::Table(params));
        self.meshes.push(Value::Table(t));
        self
    }

    /// A mesh of triangles given by their world-space corners.
    pub fn triangles(mut self, tris: &[[[f64; 3]; 3]]) -> Self {
        let list = tris
            .iter()
            .map(|t| Value::Array(t.iter().map(|&p| vec3(p)).collect()))
            .collect();
        let mut t = Table::new();
        t.insert("triangles".into(), Value::Array(list));
        self.meshes.push(Value::Table(t));
        self
    }

    /// A Wavefront OBJ mesh (with its MTL materials), its path relative to `base_dir`.
    pub fn obj(mut self, path: &Path) -> Self {
        let mut t = Table::new();
        t.insert(
            "obj".into(),
            Value::String(path.to_string_lossy().into_owned()),
        );
        self.meshes.push(Value::Table(t));
        self
    }

    /// The folder relative paths (`obj`) are read from (default: the current folder).
    pub fn base_dir(mut self, dir: &Path) -> Self {
        self.base_dir = dir.to_path_buf();
        self
    }

    /// The diffuse albedo of the last mesh added (linear RGB in [0, 1]).
    pub fn albedo(mut self, c: [f64; 3]) -> Self {
        if let Some(Value::Table(t)) = self.meshes.last_mut() {
            let m = t
                .entry("material")
                .or_insert_with(|| Value::Table(Table::new()));
            if let Value::Table(m) = m {
                m.insert("albedo".into(), vec3(c));
            }
        }
        self
    }

    /// The shadow method of `[render] shadows`.
    pub fn shadows(mut self, m: ShadowMode) -> Self {
        self.render
            .insert("shadows".into(), Value::String(m.name().into()));
        self
    }

    /// Samples per light and their placement for sampled shadows.
    pub fn samples(mut self, n: u32, sampling: Sampling) -> Self {
        self.render
            .insert("samples".into(), Value::Integer(n.into()));
        self.render
            .insert("sampling".into(), Value::String(sampling.name().into()));
        self
    }

    /// Primary samples per pixel.
    pub fn spp(mut self, n: u32) -> Self {
        self.render.insert("spp".into(), Value::Integer(n.into()));
        self
    }

    /// The scene, validated as a scene file is; errors name [`BUILT_SCENE`] and the key.
    pub fn build(self) -> Result<Scene, SceneError> {
        let mut doc = Table::new();
        doc.insert("camera".into(), Value::Table(self.camera));
        doc.insert("light".into(), Value::Array(self.lights));
        doc.insert("mesh".into(), Value::Array(self.meshes));
        if !self.render.is_empty() {
            doc.insert("render".into(), Value::Table(self.render));
        }
        load_str(&doc.to_string(), &self.base_dir, Path::new(BUILT_SCENE))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_built_scene_is_the_loaded_scene_of_the_same_description() {
        let built = SceneBuilder::new([0.0, -5.0, 2.0], [0.0, 0.0, 0.0], 32, 24)
            .fov_deg(45.0)
            .light([-1.0, 0.0, 3.0], [1.0, 0.0, 3.0], 1.5)
            .light_color([1.0, 0.5, 0.25])
            .triangles(&[[[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]])
            .albedo([0.5, 0.5, 0.5])
            .samples(8, Sampling::Regular)
            .build()
            .unwrap();
        let text = "[camera]\neye = [0, -5, 2]\nlook_at = [0, 0, 0]\nwidth = 32\nheight = 24\n\
                    fov_deg = 45\n[[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\nintensity = 1.5\n\
                    color = [1, 0.5, 0.25]\n[[mesh]]\ntriangles = [[[0, 0, 1], [1, 0, 1], [0, 1, 1]]]\n\
                    material = { albedo = [0.5, 0.5, 0.5] }\n[render]\nsamples = 8\nsampling = \"regular\"\n";
        let loaded = load_str(text, Path::new("."), Path::new("t.toml")).unwrap();
        assert_eq!(built.camera, loaded.camera);
        assert_eq!(built.lights, loaded.lights);
        assert_eq!(built.render, loaded.render);
        assert_eq!(built.origin, loaded.origin);
        assert_eq!(built.meshes.len(), 1);
        assert_eq!(built.meshes[0].positions, loaded.meshes[0].positions);
        assert_eq!(built.meshes[0].albedo, loaded.meshes[0].albedo);
    }

    #[test]
    fn errors_name_the_built_scene_and_the_key() {
        let e = SceneBuilder::new([0.0, -5.0, 2.0], [0.0, 0.0, 0.0], 0, 24)
            .light([-1.0, 0.0, 3.0], [1.0, 0.0, 3.0], 1.5)
            .generator("plane", Table::new())
            .build()
            .unwrap_err()
            .to_string();
        assert!(e.contains(BUILT_SCENE) && e.contains("width"), "{e}");
        let e = SceneBuilder::new([0.0, -5.0, 2.0], [0.0, 0.0, 0.0], 8, 8)
            .generator("plane", Table::new())
            .build()
            .unwrap_err()
            .to_string();
        assert!(e.contains("no light"), "{e}");
    }
}
