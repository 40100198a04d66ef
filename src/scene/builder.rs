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

use super::load::{load_with_arrays, MeshArrays};
use super::{Sampling, Scene, SceneError, ShadowMode};
use crate::light::Emission;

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
    /// The arrays of the indexed meshes, handed to the loader beside the text.
    arrays: Vec<MeshArrays>,
}

fn vec3(v: [f64; 3]) -> Value {
    Value::Array(v.iter().map(|&x| Value::Float(x)).collect())
}

fn list<const N: usize>(rows: &[[f64; N]]) -> Value {
    Value::Array(
        rows.iter()
            .map(|r| Value::Array(r.iter().map(|&x| Value::Float(x)).collect()))
            .collect(),
    )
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
            arrays: Vec::new(),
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

    /// A white isotropic light from `a` to `b` of `intensity` (docs/light-model.md);
    /// `light_color`, `light_emission` and `light_radius` set the colour, the emission
    /// profile and the lamp radius of the last light added.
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

    /// The emission profile of the last light added (`isotropic` unless set).
    pub fn light_emission(self, e: Emission) -> Self {
        let name = match e {
            Emission::Isotropic => "isotropic",
            Emission::Tube => "tube",
        };
        self.set_last_light("emission", Value::String(name.into()))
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

    /// An indexed mesh: vertex positions and triangles as 0-based indices into them (the
    /// scene format's `vertices` and `indices`); `normals`, `uvs` and `texture` add
    /// per-vertex normals, texture coordinates and a diffuse texture to it.
    ///
    /// The arrays are handed to the loader as they are ([`MeshArrays`]), not written
    /// into the scene text and parsed back, and checked as those keys are.
    pub fn mesh(mut self, vertices: &[[f64; 3]], indices: &[[u32; 3]]) -> Self {
        self.arrays.push(MeshArrays {
            mesh: self.meshes.len(),
            vertices: vertices.to_vec(),
            indices: indices.to_vec(),
            ..Default::default()
        });
        self.meshes.push(Value::Table(Table::new()));
        self
    }

    /// The arrays of the last mesh added, when it is an indexed mesh.
    fn last_arrays(&mut self) -> Option<&mut MeshArrays> {
        let last = self.meshes.len().checked_sub(1)?;
        self.arrays.last_mut().filter(|a| a.mesh == last)
    }

    /// Per-vertex shading normals of the last mesh added (an indexed mesh, `mesh`; on
    /// another mesh, the loader refuses them as `normals` without `vertices`).
    pub fn normals(mut self, normals: &[[f64; 3]]) -> Self {
        match self.last_arrays() {
            Some(a) => {
                a.normals = Some(normals.to_vec());
                self
            }
            None => self.set_last_mesh("normals", list(normals)),
        }
    }

    /// Per-vertex texture coordinates of the last mesh added (an indexed mesh, `mesh`; OBJ
    /// convention, v = 0 at the image's bottom).
    pub fn uvs(mut self, uvs: &[[f64; 2]]) -> Self {
        match self.last_arrays() {
            Some(a) => {
                a.uvs = Some(uvs.to_vec());
                self
            }
            None => self.set_last_mesh("uvs", list(uvs)),
        }
    }

    /// The crease angle in degrees of the normals generated for the last mesh added, when
    /// it has none (`smooth_angle_deg`).
    pub fn smooth_angle_deg(self, deg: f64) -> Self {
        self.set_last_mesh("smooth_angle_deg", Value::Float(deg))
    }

    fn set_last_mesh(mut self, key: &str, v: Value) -> Self {
        if let Some(Value::Table(t)) = self.meshes.last_mut() {
            t.insert(key.into(), v);
        }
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
    pub fn albedo(self, c: [f64; 3]) -> Self {
        self.set_material("albedo", vec3(c))
    }

    /// The specular colour ks of the last mesh added (linear RGB in [0, 1]).
    pub fn specular(self, c: [f64; 3]) -> Self {
        self.set_material("specular", vec3(c))
    }

    /// The Phong exponent of the last mesh added's glossy lobe.
    pub fn shininess(self, m: f64) -> Self {
        self.set_material("shininess", Value::Float(m))
    }

    /// The diffuse texture of the last mesh added (an indexed mesh with `uvs`), its path
    /// relative to `base_dir`.
    pub fn texture(self, path: &Path) -> Self {
        let p = Value::String(path.to_string_lossy().into_owned());
        self.set_material("texture", p)
    }

    fn set_material(mut self, key: &str, v: Value) -> Self {
        if let Some(Value::Table(t)) = self.meshes.last_mut() {
            let m = t
                .entry("material")
                .or_insert_with(|| Value::Table(Table::new()));
            if let Value::Table(m) = m {
                m.insert(key.into(), v);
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

    /// The analytic buffer's sectors and bands (`[render] sectors`, `bands`).
    pub fn resolution(mut self, sectors: u32, bands: u32) -> Self {
        self.render
            .insert("sectors".into(), Value::Integer(sectors.into()));
        self.render
            .insert("bands".into(), Value::Integer(bands.into()));
        self
    }

    /// The constant ambient term (`[render] ambient`, linear RGB).
    pub fn ambient(mut self, c: [f64; 3]) -> Self {
        self.render.insert("ambient".into(), vec3(c));
        self
    }

    /// The radiance of rays that miss (`[render] background`, linear RGB).
    pub fn background(mut self, c: [f64; 3]) -> Self {
        self.render.insert("background".into(), vec3(c));
        self
    }

    /// The scene file this builder describes (TOML, the format of README "Scene files"):
    /// written to a file in `base_dir`, it loads as the scene [`SceneBuilder::build`]
    /// gives. Floats are written in their shortest round-trip form, so nothing is rounded.
    pub fn to_toml(&self) -> String {
        let mut meshes = self.meshes.clone();
        for a in &self.arrays {
            if let Some(Value::Table(t)) = meshes.get_mut(a.mesh) {
                let tris = a
                    .indices
                    .iter()
                    .map(|t| Value::Array(t.iter().map(|&i| Value::Integer(i.into())).collect()))
                    .collect();
                t.insert("vertices".into(), list(&a.vertices));
                t.insert("indices".into(), Value::Array(tris));
                if let Some(n) = &a.normals {
                    t.insert("normals".into(), list(n));
                }
                if let Some(u) = &a.uvs {
                    t.insert("uvs".into(), list(u));
                }
            }
        }
        self.text(meshes)
    }

    /// The scene text with `meshes` as its `[[mesh]]` tables.
    fn text(&self, meshes: Vec<Value>) -> String {
        let mut doc = Table::new();
        doc.insert("camera".into(), Value::Table(self.camera.clone()));
        doc.insert("light".into(), Value::Array(self.lights.clone()));
        doc.insert("mesh".into(), Value::Array(meshes));
        if !self.render.is_empty() {
            doc.insert("render".into(), Value::Table(self.render.clone()));
        }
        doc.to_string()
    }

    /// The scene, validated as a scene file is; errors name [`BUILT_SCENE`], the table
    /// (`mesh 2`) and the key, and no line (that of a text the caller never saw).
    pub fn build(self) -> Result<Scene, SceneError> {
        let text = self.text(self.meshes.clone());
        load_with_arrays(&text, &self.base_dir, Path::new(BUILT_SCENE), &self.arrays)
            .map(|(scene, _)| scene)
            .map_err(|mut e| {
                e.location = None;
                e
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::load_str;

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
    fn an_indexed_mesh_is_its_triangles_and_keeps_its_normals_and_uvs() {
        let v = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        let quad = |b: SceneBuilder| b.mesh(&v, &[[0, 1, 2], [0, 2, 3]]);
        let base = || {
            SceneBuilder::new([0.5, -3.0, 2.0], [0.5, 0.5, 0.0], 16, 12).light(
                [-1.0, 0.0, 3.0],
                [1.0, 0.0, 3.0],
                1.5,
            )
        };
        let indexed = quad(base()).build().unwrap();
        let tris = base()
            .triangles(&[[v[0], v[1], v[2]], [v[0], v[2], v[3]]])
            .build()
            .unwrap();
        assert_eq!(indexed.meshes[0].positions, tris.meshes[0].positions);
        assert_eq!(indexed.meshes[0].indices, tris.meshes[0].indices);
        let n = [[0.0, 0.0, 1.0]; 4];
        let with = quad(base()).normals(&n).specular([0.2; 3]).shininess(10.0);
        let s = with.build().unwrap();
        assert_eq!(
            s.meshes[0].normals.as_deref(),
            Some(&[[0f32, 0.0, 1.0]; 4][..])
        );
        assert_eq!(
            (s.meshes[0].specular, s.meshes[0].shininess),
            ([0.2; 3], 10.0)
        );
        // uvs without a texture are dropped, as an OBJ's vt.
        let s = quad(base()).uvs(&[[0.0, 0.0]; 4]).build().unwrap();
        assert!(s.meshes[0].uvs.is_none());
        // The TOML it writes (the arrays in it) loads as the scene it builds (the arrays
        // handed to the loader).
        let b = quad(base()).normals(&n).specular([0.2; 3]).shininess(10.0);
        let loaded = load_str(&b.to_toml(), Path::new("."), Path::new("t.toml")).unwrap();
        let built = b.build().unwrap();
        assert_eq!(loaded.meshes[0].normals, built.meshes[0].normals);
        assert_eq!(loaded.meshes[0].positions, built.meshes[0].positions);
        assert_eq!(loaded.meshes[0].indices, built.meshes[0].indices);
        assert_eq!(loaded.origin, built.origin);
    }

    #[test]
    fn an_indexed_mesh_is_checked() {
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]];
        let base = || {
            SceneBuilder::new([0.5, -3.0, 2.0], [0.5, 0.5, 0.0], 16, 12).light(
                [-1.0, 0.0, 3.0],
                [1.0, 0.0, 3.0],
                1.5,
            )
        };
        let err = |b: SceneBuilder| b.build().unwrap_err().to_string();
        let e = err(base().mesh(&v, &[[0, 1, 3]]));
        assert!(e.starts_with("<scene built in code>: mesh 1: triangle 1 = [0, 1, 3] indexes past the 3 vertices: expected indices from 0 to 2"), "{e}");
        let e = err(base().mesh(&v, &[[0, 1, 2]]).normals(&[[0.0, 0.0, 1.0]; 2]));
        assert!(
            e.contains("2 normals for 3 vertices: expected one per vertex"),
            "{e}"
        );
        let e = err(base().mesh(&v, &[[0, 1, 2]]).uvs(&[[0.0; 2]; 4]));
        assert!(e.contains("4 uvs for 3 vertices"), "{e}");
        let e = err(base().mesh(&v, &[[0, 1, 2]]).texture(Path::new("t.png")));
        assert!(e.contains("`texture` without `uvs`"), "{e}");
        let e = err(base().mesh(&v, &[]));
        assert!(e.contains("indices = []"), "{e}");
        let e = err(base()
            .generator("plane", Table::new())
            .normals(&[[0.0, 0.0, 1.0]]));
        assert!(e.contains("`normals` without `vertices`"), "{e}");
        let text = "[camera]\neye = [0, -5, 2]\nlook_at = [0, 0, 0]\nwidth = 8\nheight = 8\n\
                    [[light]]\na = [-1, 0, 3]\nb = [1, 0, 3]\n[[mesh]]\nvertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0, 5]]\nindices = [[0, 1, 2]]\n";
        let e = load_str(text, Path::new("."), Path::new("t.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("t.toml:10:35: mesh 1: vertex 3 has 4 elements: expected exactly 3"),
            "{e}"
        );
        let text = text
            .replace("[0, 1, 0, 5]", "[0, 1, 0]")
            .replace("[[0, 1, 2]]", "[[0, -1, 2]]");
        let e = load_str(&text, Path::new("."), Path::new("t.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("t.toml:11:"), "{e}");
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
