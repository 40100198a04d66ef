//! Tiles and the memory a render needs.
//!
//! A render runs tile by tile (primary rays of the tile's pixels, their receivers, the
//! shadow pass, shading into the frame), so that the per-sample state (surfaces, receivers,
//! per-light irradiance) is bounded by the tile, not by pixels x spp x lights. A tile is a
//! band of whole rows, or a piece of one row when a row alone is too large; it holds at most
//! [`TILE_SAMPLES`] pixel samples and [`TILE_BYTES`] of per-sample state. The default
//! 640 x 480 frame at 1 sample per pixel is one tile. The image is the same bit for bit
//! whatever the tiling: every sample keeps its key (pixel and subsample), and tiles split
//! rows only on Embree packet boundaries.
//!
//! What tiling cannot bound (the frame itself, the Embree scene) is estimated before any
//! allocation by [`estimate`] and checked against the memory available by [`check`].

use std::ops::Range;

use super::primary::Surface;
use crate::scene::Scene;
use crate::shadows::Receiver;

/// Most pixel samples in one tile (2^20).
pub const TILE_SAMPLES: u64 = 1 << 20;

/// Most bytes of per-sample state in one tile (1 GiB): with many lights, fewer samples.
pub const TILE_BYTES: u64 = 1 << 30;

/// Bytes the Embree scene takes per triangle, an upper estimate (vertex and index copies
/// and the medium-quality BVH; what was measured: docs/performance-log.md, "Embree and the
/// shadow rays").
pub const EMBREE_BYTES_PER_TRIANGLE: u64 = 160;

/// Bytes of per-sample state with `lights` lights: the sample's surface, its receiver and
/// index, the shading's reverse index, and per light the irradiance and visible fraction.
pub fn bytes_per_sample(lights: usize) -> u64 {
    (std::mem::size_of::<Option<Surface>>() + std::mem::size_of::<Receiver>() + 8) as u64
        + 16 * lights as u64
}

/// Pixel samples per tile with `lights` lights: [`TILE_SAMPLES`], fewer where the lights'
/// per-sample state would pass [`TILE_BYTES`]; at least one.
pub fn tile_samples(lights: usize) -> u64 {
    (TILE_BYTES / bytes_per_sample(lights)).clamp(1, TILE_SAMPLES)
}

/// The tiles of a `width` x `height` image at `spp` samples per pixel, each at most
/// `max_samples` samples where a tile of one pixel allows: row-major pixel ranges, in order,
/// covering the image. A tile is whole rows when a row fits, else a piece of one row whose
/// samples start at a multiple of 16 within the row (the packets of `primary::trace`).
pub fn plan(width: u32, height: u32, spp: u32, max_samples: u64) -> Vec<Range<usize>> {
    let (w, h, spp) = (width as u64, height as u64, spp.max(1) as u64);
    let max = max_samples.max(1);
    let row = w * spp;
    let mut tiles = Vec::new();
    if w == 0 || h == 0 {
        return tiles;
    }
    if row <= max {
        let rows = max / row;
        let mut y = 0;
        while y < h {
            let end = (y + rows).min(h);
            tiles.push((y * w) as usize..(end * w) as usize);
            y = end;
        }
    } else {
        // Pixels per piece: a multiple of g, so that each piece starts on a 16-sample
        // boundary of its row.
        let g = 16 / gcd(spp, 16);
        let piece = ((max / spp) / g * g).max(g);
        for y in 0..h {
            let mut x = 0;
            while x < w {
                let end = (x + piece).min(w);
                tiles.push((y * w + x) as usize..(y * w + end) as usize);
                x = end;
            }
        }
    }
    tiles
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// What a render will allocate beyond the loaded scene, in bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Estimate {
    /// The frame (linear RGB, f32) and its encoded copy.
    pub frame: u64,
    /// The Embree scene.
    pub embree: u64,
    /// One tile's per-sample state.
    pub tile: u64,
    /// The decoded textures (3 bytes a texel, and their files' bytes) and, while the
    /// largest undecoded one is decoded, the decoder's output (see
    /// [`crate::scene::Texture::decode_bytes`]).
    pub textures: u64,
}

impl Estimate {
    /// The sum.
    pub fn total(&self) -> u64 {
        self.frame + self.embree + self.tile + self.textures
    }
}

/// The memory a render of `scene` at `spp` will allocate beyond the scene itself, and the
/// scene's textures, which the render decodes (the analytic method's buffers, which
/// depend on the occluders, are not counted).
pub fn estimate(scene: &Scene, spp: u32) -> Estimate {
    let (w, h) = (scene.camera.width as u64, scene.camera.height as u64);
    estimate_region(scene, spp, w * h)
}

/// [`estimate`] of a render of `px` pixels of the scene's frame (a crop's).
pub fn estimate_region(scene: &Scene, spp: u32, px: u64) -> Estimate {
    let samples = (px * spp.max(1) as u64).min(tile_samples(scene.lights.len()));
    let triangles: u64 = scene.meshes.iter().map(|m| m.indices.len() as u64).sum();
    let textures = scene.textures();
    Estimate {
        // f32 RGB, plus the encoder's copy (f32 RGB for EXR; sRGB bytes for PNG are less).
        frame: px * 24,
        embree: triangles * EMBREE_BYTES_PER_TRIANGLE,
        tile: samples * bytes_per_sample(scene.lights.len()),
        // Decoded one after another: only one decoder's output is held at a time.
        textures: textures.iter().map(|t| t.resident_bytes()).sum::<u64>()
            + textures.iter().map(|t| t.decode_bytes()).max().unwrap_or(0),
    }
}

/// The texture that weighs most in the estimate, described for messages: its file, the MTL
/// line naming it, its size in texels and bytes.
fn largest_texture(scene: &Scene) -> Option<String> {
    let t = scene
        .textures()
        .into_iter()
        .max_by_key(|t| t.resident_bytes() + t.decode_bytes())?;
    let (w, h) = t.size();
    let what = t
        .source()
        .map_or("a texture".to_string(), |s| s.to_string());
    Some(format!(
        "; the largest texture is {what}, {w} x {h} texels, {} decoded",
        gib(t.resident_bytes() + t.decode_bytes())
    ))
}

/// A render that would not fit.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "the render needs an estimated {} (frame {}, Embree scene {}, one tile {}, textures {}), \
     more than the {} {}{}: expected a smaller image, fewer triangles or smaller textures \
     (tiles bound the rest)",
    gib(.estimate.total()), gib(.estimate.frame), gib(.estimate.embree), gib(.estimate.tile),
    gib(.estimate.textures), gib(*.limit), .limit_source,
    .largest_texture.as_deref().unwrap_or_default()
)]
pub struct TooLarge {
    /// The estimate.
    pub estimate: Estimate,
    /// `; the largest texture is FILE (map_Kd at MTL:LINE), W x H texels, N GiB decoded`,
    /// where the scene has textures.
    pub largest_texture: Option<String>,
    /// The limit, bytes.
    pub limit: u64,
    /// Where the limit came from.
    pub limit_source: String,
}

fn gib(b: u64) -> String {
    format!("{:.2} GiB", b as f64 / (1u64 << 30) as f64)
}

/// The memory this process may still allocate (the machine's facts live in one place).
pub use crate::machine::available_memory;

/// Checks the estimate of a render against `limit` (bytes and its source), or against the
/// memory available when `limit` is None.
pub fn check(scene: &Scene, spp: u32, limit: Option<(u64, String)>) -> Result<Estimate, TooLarge> {
    let (w, h) = (scene.camera.width as u64, scene.camera.height as u64);
    check_region(scene, spp, w * h, limit)
}

/// [`check`] of a render of `px` pixels of the scene's frame (a crop's).
pub fn check_region(
    scene: &Scene,
    spp: u32,
    px: u64,
    limit: Option<(u64, String)>,
) -> Result<Estimate, TooLarge> {
    let estimate = estimate_region(scene, spp, px);
    if let Some((limit, limit_source)) = limit.or_else(available_memory) {
        if estimate.total() > limit {
            return Err(TooLarge {
                estimate,
                largest_texture: largest_texture(scene),
                limit,
                limit_source,
            });
        }
    }
    Ok(estimate)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn covers(tiles: &[Range<usize>], pixels: usize) -> bool {
        let mut at = 0;
        for t in tiles {
            if t.start != at || t.end <= t.start {
                return false;
            }
            at = t.end;
        }
        at == pixels
    }

    #[test]
    fn the_default_frame_is_one_tile() {
        assert_eq!(plan(640, 480, 1, tile_samples(1)), vec![0..640 * 480]);
    }

    #[test]
    fn tiles_cover_the_image_within_the_limit() {
        for (w, h, spp, max) in [
            (7, 5, 1, 14),
            (7, 5, 3, 20),
            (640, 480, 4096, 1 << 20),
            (33, 2, 5, 16),
            (10, 3, 1, 1),
        ] {
            let t = plan(w, h, spp, max);
            assert!(covers(&t, (w * h) as usize), "{w}x{h} spp {spp} max {max}");
            let row = (w * spp) as usize;
            for r in &t {
                let n = r.len() * spp as usize;
                let g = 16 / gcd(spp as u64, 16) as usize;
                assert!(n as u64 <= max || r.len() == g.min(w as usize), "{r:?}");
                assert_eq!((r.start * spp as usize % row) % 16, 0, "{r:?}");
            }
        }
    }

    #[test]
    fn many_lights_make_smaller_tiles() {
        assert_eq!(tile_samples(1), TILE_SAMPLES);
        assert!(tile_samples(10_000) * bytes_per_sample(10_000) <= TILE_BYTES);
    }
}
