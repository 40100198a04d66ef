//! Helpers shared by the integration tests: render a scene's receivers once, then run
//! several shadow methods over them.
#![allow(dead_code)]

pub mod cli;
pub mod intervals;

use std::path::{Path, PathBuf};

use penumbra::render::{self, primary, Frame, GBuffer, Prepared};
use penumbra::scene::{self, Sampling, Scene};
use penumbra::shadows::{Method, Receiver, Selection, SelectionOptions, ShadowResult};

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A shipped scene at a reduced resolution.
pub fn shipped(name: &str, width: u32, height: u32) -> Scene {
    let mut s = scene::load(&repo().join("scenes").join(name)).unwrap();
    s.camera.width = width;
    s.camera.height = height;
    s
}

/// One primary pass, shared by every shadow method run on it.
pub struct Setup {
    pub scene: Scene,
    pub prepared: Prepared,
    pub g: GBuffer,
    pub receivers: Vec<Receiver>,
    pub index: Vec<u32>,
}

impl Setup {
    pub fn new(scene: Scene, spp: u32) -> Setup {
        let prepared = render::prepare(&scene).unwrap();
        let g = primary::trace(&scene, &prepared.embree, &prepared.geom_mesh, spp, &|_| {});
        let (receivers, index) = g.receivers();
        Setup {
            scene,
            prepared,
            g,
            receivers,
            index,
        }
    }

    pub fn run(&self, m: &Method) -> ShadowResult {
        render::shadow_pass(&self.scene, &self.prepared, &self.receivers, m).unwrap()
    }

    pub fn image(&self, r: &ShadowResult) -> Frame {
        render::shade(&self.scene, &self.g, &self.index, r)
    }

    /// Pixels on an image-space silhouette: a sample of the pixel or of one of its eight
    /// neighbours sees another mesh, or nothing.
    pub fn silhouette(&self) -> Vec<bool> {
        let (w, h, spp) = (
            self.g.width as i64,
            self.g.height as i64,
            self.g.spp as usize,
        );
        let mesh_at = |x: i64, y: i64| -> Vec<Option<[u32; 3]>> {
            let i = (y * w + x) as usize * spp;
            self.g.samples[i..i + spp]
                .iter()
                .map(|s| s.map(|s| s.albedo.map(f32::to_bits)))
                .collect()
        };
        let mut out = vec![false; (w * h) as usize];
        for y in 0..h {
            for x in 0..w {
                let me = mesh_at(x, y);
                let mut sil = me.iter().any(|m| m.is_none() || *m != me[0]);
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let (nx, ny) = (x + dx, y + dy);
                        if nx >= 0 && ny >= 0 && nx < w && ny < h && mesh_at(nx, ny) != me {
                            sil = true;
                        }
                    }
                }
                out[(y * w + x) as usize] = sil;
            }
        }
        out
    }
}

pub fn analytic() -> Method {
    Method::Analytic {
        selection: Selection::Rob,
        opts: SelectionOptions::default(),
    }
}

pub fn sampled(samples: u32, sampling: Sampling) -> Method {
    Method::Sampled { samples, sampling }
}

/// The penumbra receivers of an analytic result: some light partly visible.
pub fn penumbra_receivers(r: &ShadowResult) -> Vec<usize> {
    let nl = r.lights;
    (0..r.irradiance.len() / nl.max(1))
        .filter(|&i| {
            (0..nl).any(|l| {
                let f = r.visible_fraction[i * nl + l];
                f > 1e-6 && f < 1.0 - 1e-6
            })
        })
        .collect()
}

/// Writes `text` to a fresh temporary folder and returns the file's path.
pub fn temp_file(dir_name: &str, file: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("penumbra-test-{}-{dir_name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(file);
    std::fs::write(&p, text).unwrap();
    p
}

pub fn exists(p: &Path) -> bool {
    p.exists()
}

/// An icosahedron subdivided `k` times onto the unit sphere (20 * 4^k faces, outward, each
/// vertex shared by the faces around it): its vertices and faces.
pub fn unit_icosphere(k: u32) -> (Vec<glam::DVec3>, Vec<[usize; 3]>) {
    use glam::DVec3;
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<DVec3> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|p| DVec3::from_array(*p).normalize())
    .collect();
    let mut f: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..k {
        let mut mid = std::collections::HashMap::new();
        let mut m = |a: usize, b: usize, v: &mut Vec<DVec3>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                v.push(((v[a] + v[b]) / 2.0).normalize());
                v.len() - 1
            })
        };
        let mut g = Vec::new();
        for [a, b, c] in f {
            let (ab, bc, ca) = (m(a, b, &mut v), m(b, c, &mut v), m(c, a, &mut v));
            g.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = g;
    }
    (v, f)
}
