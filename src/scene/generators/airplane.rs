//! The `airplane` of the paper's Picture 3.3: a fuselage and two nacelles swept along x,
//! and wings, tailplane and fin as tapered slabs, each part a closed solid.

use glam::DVec3;
use serde::Deserialize;

use super::builder::{hexa, sweep, Builder, Built, End, Section};
use super::positive;

/// `airplane`: a low-poly airplane, nose toward +x, centred at the origin, flat-shaded,
/// 404 triangles, closed (a union of closed parts): a fuselage lofted from 9 twelve-sided
/// sections between pointed nose and tail (216 triangles), two engine nacelles
/// (eight-sided, pointed, 64 each), and two wings, two tailplane halves and a fin, each a
/// tapered closed hexahedron (12 each). The wings sit low with a little dihedral.
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AirplaneParams {
    /// Fuselage length along x, scene units, > 0 (the wingspan is about the same).
    /// Default 1.0.
    pub length: f64,
}

impl Default for AirplaneParams {
    fn default() -> Self {
        AirplaneParams { length: 1.0 }
    }
}

/// Airplane fuselage stations from tail to nose: (x, radius, z of the axis), length 1.
const FUSELAGE: [[f64; 3]; 11] = [
    [-0.5, 0.0, 0.03],
    [-0.48, 0.012, 0.03],
    [-0.4, 0.025, 0.025],
    [-0.25, 0.045, 0.012],
    [-0.1, 0.058, 0.0],
    [0.15, 0.062, 0.0],
    [0.32, 0.058, 0.0],
    [0.42, 0.045, -0.003],
    [0.47, 0.03, -0.006],
    [0.495, 0.014, -0.008],
    [0.5, 0.0, -0.01],
];
/// Nacelle stations from back to front, relative to the nacelle's center.
const NACELLE: [[f64; 2]; 6] = [
    [-0.09, 0.0],
    [-0.08, 0.015],
    [-0.04, 0.028],
    [0.1, 0.03],
    [0.12, 0.022],
    [0.125, 0.0],
];

/// A tapered slab: root and tip chords given as (leading x, trailing x), at the
/// span-wise points `root` and `tip` (3D centers of the chord line, the x of which is
/// ignored), with thicknesses. `thick_axis` is the direction of thickness.
fn slab(
    b: &mut Builder,
    root: DVec3,
    tip: DVec3,
    chords: [[f64; 2]; 2],
    thickness: [f64; 2],
    thick_axis: DVec3,
) {
    let mut c = [DVec3::ZERO; 8];
    for (s, (center, (chord, th))) in [root, tip]
        .into_iter()
        .zip(chords.into_iter().zip(thickness))
        .enumerate()
    {
        for (e, x) in [chord[1], chord[0]].into_iter().enumerate() {
            for (h, side) in [-0.5, 0.5].into_iter().enumerate() {
                let p = DVec3::new(x, center.y, center.z) + thick_axis * (side * th);
                c[e | (s << 1) | (h << 2)] = p;
            }
        }
    }
    hexa(b, c);
}

pub(super) fn airplane(p: &AirplaneParams) -> Result<Built, String> {
    let length = positive("length", p.length)?;
    let mut b = Builder::new(false, 400, 404);
    // Fuselage and nacelles, travelling along +x.
    let loft = |st: &[[f64; 2]], axis: DVec3| -> Vec<Section> {
        st.iter()
            .map(|s| Section::along_x(axis + DVec3::X * s[0], s[1]))
            .collect()
    };
    let fus: Vec<Section> = FUSELAGE
        .iter()
        .map(|s| Section::along_x(DVec3::new(s[0], 0.0, s[2]), s[1]))
        .collect();
    sweep(&mut b, &fus, 12, End::Pole, End::Pole);
    for side in [-1.0, 1.0] {
        let nac = loft(&NACELLE, DVec3::new(0.0, 0.2 * side, -0.04));
        sweep(&mut b, &nac, 8, End::Pole, End::Pole);
        // Wing: root inside the fuselage, tip with dihedral.
        slab(
            &mut b,
            DVec3::new(0.0, 0.01 * side, -0.02),
            DVec3::new(0.0, 0.5 * side, 0.01),
            [[0.12, -0.13], [-0.05, -0.15]],
            [0.03, 0.012],
            DVec3::Z,
        );
        // Tailplane.
        slab(
            &mut b,
            DVec3::new(0.0, 0.005 * side, 0.025),
            DVec3::new(0.0, 0.18 * side, 0.03),
            [[-0.36, -0.48], [-0.43, -0.49]],
            [0.012, 0.006],
            DVec3::Z,
        );
    }
    // Fin: "span" along z, thickness along y.
    slab(
        &mut b,
        DVec3::new(0.0, 0.0, 0.02),
        DVec3::new(0.0, 0.0, 0.2),
        [[-0.33, -0.49], [-0.44, -0.5]],
        [0.012, 0.006],
        DVec3::Y,
    );
    b.scale(length);
    Ok((b, true))
}
