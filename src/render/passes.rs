//! The per-pixel passes (AOVs) a compositor wants besides the image: each light's
//! irradiance and visible fraction, and the surface's position, shading normal and albedo,
//! taken from the same primary and shadow passes as the image (so the image does not change
//! when they are kept).
//!
//! Every pass is the mean over the pixel's samples that see a surface (a lamp or the
//! background is no surface); a pixel none of whose samples does is 0 in every pass.
//! `coverage` is the fraction of its samples that do, so a pass times `coverage` is the
//! pass premultiplied as the image is.

use super::primary::GBuffer;
use crate::shadows::ShadowResult;

/// The passes of a render, row-major, top row first, as the image.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Passes {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Number of lights.
    pub lights: usize,
    /// `[pixel * lights + light]`: the irradiance E of the light (its intensity times the
    /// integral of docs/light-model.md, without its colour). A diffuse pixel's radiance is
    /// `albedo / pi * sum over lights of color * E` (plus the ambient and the glossy term).
    pub irradiance: Vec<f32>,
    /// `[pixel * lights + light]`: the visible part of the light (analytic: of its length,
    /// before the horizon clip; sampled: of the samples above the receiver's horizon).
    pub visible: Vec<f32>,
    /// World position of the surface point (before the receiver offset).
    pub position: Vec<[f32; 3]>,
    /// Unit shading normal, facing the viewer (a mean of several is not renormalised).
    pub normal: Vec<[f32; 3]>,
    /// Diffuse albedo (the texture's value where the mesh has one), linear RGB.
    pub albedo: Vec<[f32; 3]>,
    /// Fraction of the pixel's samples that see a surface.
    pub coverage: Vec<f32>,
}

impl Passes {
    /// Empty passes for a `width` x `height` image of `lights` lights, room reserved.
    pub fn with_capacity(width: u32, height: u32, lights: usize) -> Passes {
        let n = width as usize * height as usize;
        Passes {
            width,
            height,
            lights,
            irradiance: Vec::with_capacity(n * lights),
            visible: Vec::with_capacity(n * lights),
            position: Vec::with_capacity(n),
            normal: Vec::with_capacity(n),
            albedo: Vec::with_capacity(n),
            coverage: Vec::with_capacity(n),
        }
    }

    /// Appends the pixels of one tile: its primary samples `g`, the sample of each receiver
    /// (`GBuffer::receivers`) and the shadow pass over those receivers.
    pub fn extend(&mut self, g: &GBuffer, sample_of_receiver: &[u32], shadows: &ShadowResult) {
        let spp = g.spp.max(1) as usize;
        let nl = self.lights;
        let mut receiver_of = vec![u32::MAX; g.samples.len()];
        for (ri, &si) in sample_of_receiver.iter().enumerate() {
            receiver_of[si as usize] = ri as u32;
        }
        let mut e = vec![0f64; nl];
        let mut v = vec![0f64; nl];
        for px in 0..g.samples.len() / spp {
            let mut hits = 0usize;
            let (mut p, mut n, mut a) = ([0f64; 3], [0f64; 3], [0f64; 3]);
            e.iter_mut().chain(v.iter_mut()).for_each(|x| *x = 0.0);
            let range = px * spp..(px + 1) * spp;
            for (s, &ri) in g.samples[range.clone()].iter().zip(&receiver_of[range]) {
                let Some(s) = s else { continue };
                if ri == u32::MAX {
                    continue;
                }
                hits += 1;
                let k = ri as usize * nl;
                for l in 0..nl {
                    e[l] += shadows.irradiance[k + l];
                    v[l] += shadows.visible_fraction[k + l];
                }
                for c in 0..3 {
                    p[c] += s.point[c];
                    n[c] += s.receiver.n[c];
                    a[c] += s.albedo[c] as f64;
                }
            }
            let mean = |x: f64| {
                if hits == 0 {
                    0.0
                } else {
                    (x / hits as f64) as f32
                }
            };
            self.irradiance.extend(e.iter().map(|&x| mean(x)));
            self.visible.extend(v.iter().map(|&x| mean(x)));
            self.position.push(p.map(mean));
            self.normal.push(n.map(mean));
            self.albedo.push(a.map(mean));
            self.coverage.push((hits as f64 / spp as f64) as f32);
        }
    }

    /// The pass called `name` as (channels, values, channel count): `irradiance` and
    /// `visible` hold one channel a light (`light0`, `light1`, ...), `position` and `normal`
    /// X, Y, Z, `albedo` R, G, B, `coverage` one (`A`). Values are pixel-major. None for an
    /// unknown name ([`PASS_NAMES`] lists the known ones).
    pub fn pass(&self, name: &str) -> Option<(Vec<String>, Vec<f32>)> {
        let xyz = |v: &[[f32; 3]], names: [&str; 3]| {
            let ch = names.iter().map(|s| s.to_string()).collect();
            (ch, v.iter().flatten().copied().collect())
        };
        let per_light = |v: &[f32]| {
            let ch = (0..self.lights).map(|l| format!("light{l}")).collect();
            (ch, v.to_vec())
        };
        Some(match name {
            "irradiance" => per_light(&self.irradiance),
            "visible" => per_light(&self.visible),
            "position" => xyz(&self.position, ["X", "Y", "Z"]),
            "normal" => xyz(&self.normal, ["X", "Y", "Z"]),
            "albedo" => xyz(&self.albedo, ["R", "G", "B"]),
            "coverage" => (vec!["A".to_string()], self.coverage.clone()),
            _ => return None,
        })
    }
}

/// The names of the passes, in the order they are written.
pub const PASS_NAMES: [&str; 6] = [
    "irradiance",
    "visible",
    "position",
    "normal",
    "albedo",
    "coverage",
];

/// Writes `frame` and the passes `names` (of [`PASS_NAMES`]) as one OpenEXR file of 32-bit
/// float channels, the image as `R`, `G`, `B` (times 2^exposure, as [`Frame::write`](super::Frame::write)
/// writes it) and each pass as a layer of channels named `PASS.CHANNEL` (`irradiance.light0`,
/// `position.X`, `albedo.R`, `coverage.A`; the passes are written as computed, without the
/// exposure), the naming compositors read as layers. Written through a temporary file
/// renamed over `path`, like the image alone.
pub fn write_exr(
    path: &std::path::Path,
    frame: &super::Frame,
    passes: &Passes,
    names: &[&str],
    exposure: f64,
) -> Result<(), super::OutputError> {
    use super::OutputError;
    use exr::prelude::{
        AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes,
        WritableImage,
    };
    let io = |error| OutputError::Io {
        path: path.to_path_buf(),
        error,
    };
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if ext.as_deref() != Some("exr") {
        return Err(OutputError::Format(path.to_path_buf()));
    }
    let k = 2f64.powf(exposure) as f32;
    if let Some(first) = frame
        .pixels
        .iter()
        .position(|p| p.iter().any(|&c| !(c * k).is_finite()))
    {
        let w = frame.width.max(1) as usize;
        return Err(OutputError::NonFinite {
            path: path.to_path_buf(),
            count: frame
                .pixels
                .iter()
                .filter(|p| p.iter().any(|&c| !(c * k).is_finite()))
                .count(),
            x: (first % w) as u32,
            y: (first / w) as u32,
        });
    }
    let mut channels: Vec<AnyChannel<FlatSamples>> = (0..3)
        .map(|c| {
            let v = frame.pixels.iter().map(|p| p[c] * k).collect();
            AnyChannel::new(["R", "G", "B"][c], FlatSamples::F32(v))
        })
        .collect();
    for name in names {
        let Some((chans, values)) = passes.pass(name) else {
            continue;
        };
        let n = chans.len();
        for (c, ch) in chans.iter().enumerate() {
            let v = values.iter().skip(c).step_by(n.max(1)).copied().collect();
            channels.push(AnyChannel::new(
                format!("{name}.{ch}").as_str(),
                FlatSamples::F32(v),
            ));
        }
    }
    let size = (frame.width as usize, frame.height as usize);
    let layer = Layer::new(
        size,
        LayerAttributes::default(),
        Encoding::FAST_LOSSLESS,
        AnyChannels::sort(channels.into()),
    );
    crate::files::check_replaceable(path).map_err(|error| OutputError::ReadOnly {
        path: path.to_path_buf(),
        error,
    })?;
    let mut tmp = crate::files::AtomicFile::create(path).map_err(io)?;
    let mut out = std::io::BufWriter::new(tmp.file());
    let written = Image::from_layer(layer).write().to_buffered(&mut out);
    // The buffer's tail is written here, where its error (EFBIG, ENOSPC) is seen.
    let written = written.and_then(|()| std::io::Write::flush(&mut out).map_err(Into::into));
    drop(out);
    match written {
        Ok(()) => tmp.commit().map_err(io),
        Err(exr::error::Error::Io(error)) => Err(OutputError::Write {
            path: path.to_path_buf(),
            error,
        }),
        Err(e) => Err(OutputError::Encode {
            path: path.to_path_buf(),
            error: image::ImageError::Encoding(image::error::EncodingError::new(
                image::ImageFormat::OpenExr.into(),
                e,
            )),
        }),
    }
}
