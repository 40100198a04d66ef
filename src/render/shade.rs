//! Shading: Lambert and glossy radiance of every pixel sample from the shadow pass's
//! irradiance and glossy terms, averaged into the frame.

use super::*;

/// Shading: radiance = albedo / pi * sum over lights of colour * E, plus ks * sum over
/// lights of colour * S (the normalised Phong lobe, `specular`), plus albedo * ambient;
/// averaged over each pixel's samples; misses see the background.
pub fn shade(
    scene: &Scene,
    g: &GBuffer,
    sample_of_receiver: &[u32],
    shadows: &ShadowResult,
) -> Frame {
    use rayon::prelude::*;
    let spp = g.spp as usize;
    let nl = shadows.lights;
    // The receiver of each sample (u32::MAX: none), so that pixels shade independently.
    let mut receiver_of = vec![u32::MAX; g.samples.len()];
    for (ri, &si) in sample_of_receiver.iter().enumerate() {
        receiver_of[si as usize] = ri as u32;
    }
    let amb = scene.render.ambient.map(|c| c as f64);
    let bg = scene.render.background.map(|c| c as f64);
    let radiance = |si: usize| -> [f64; 3] {
        let Some(s) = &g.samples[si] else {
            return match g.lamps.get(si) {
                Some(&l) if l > 0 => scene.lights[l as usize - 1].lamp_radiance(),
                _ => bg,
            };
        };
        let ri = receiver_of[si];
        if ri == u32::MAX {
            return [0.0; 3];
        }
        let mut e = [0f64; 3];
        let mut sp = [0f64; 3];
        let glossy = s.receiver.gloss.is_active() && !shadows.specular.is_empty();
        for (li, l) in scene.lights.iter().enumerate() {
            let v = shadows.irradiance[ri as usize * nl + li];
            for (ec, lc) in e.iter_mut().zip(l.color) {
                *ec += lc * v;
            }
            if glossy {
                let v = shadows.specular[ri as usize * nl + li];
                for (sc, lc) in sp.iter_mut().zip(l.color) {
                    *sc += lc * v;
                }
            }
        }
        [0, 1, 2].map(|c| {
            s.albedo[c] as f64 * (e[c] / std::f64::consts::PI + amb[c])
                + s.specular[c] as f64 * sp[c]
        })
    };
    let pixels = (0..g.samples.len() / spp.max(1))
        .into_par_iter()
        .with_min_len(1024)
        .map(|px| {
            let mut sum = [0f64; 3];
            for si in px * spp..(px + 1) * spp {
                for (sc, vc) in sum.iter_mut().zip(radiance(si)) {
                    *sc += vc;
                }
            }
            sum.map(|v| (v / spp as f64) as f32)
        })
        .collect();
    Frame {
        width: g.width,
        height: g.height,
        pixels,
    }
}
