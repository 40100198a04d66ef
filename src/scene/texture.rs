//! Diffuse textures (`map_Kd`): 8-bit sRGB images decoded through `image` (PNG, JPEG),
//! sampled bilinearly in linear RGB with wrap (repeat) addressing.

use std::path::Path;

/// An RGB texture, stored as its 8-bit sRGB texels (a quarter of the memory of linear f32)
/// and decoded to linear through a 256-entry table at each tap, so that filtering happens
/// in linear RGB.
#[derive(Clone, PartialEq)]
pub struct Texture {
    width: u32,
    height: u32,
    /// Row-major from the image's top row, sRGB-encoded.
    texels: Vec<[u8; 3]>,
}

impl std::fmt::Debug for Texture {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Texture({} x {})", self.width, self.height)
    }
}

/// The sRGB transfer function inverted (IEC 61966-2-1), for an 8-bit code.
pub fn srgb_to_linear(c: u8) -> f32 {
    let x = c as f64 / 255.0;
    (if x <= 0.04045 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }) as f32
}

fn lut() -> &'static [f32; 256] {
    static LUT: std::sync::OnceLock<[f32; 256]> = std::sync::OnceLock::new();
    LUT.get_or_init(|| std::array::from_fn(|i| srgb_to_linear(i as u8)))
}

/// Largest accepted texture, in texels (2^28, like the image limit).
pub const MAX_TEXELS: u64 = 1 << 28;

impl Texture {
    /// A texture from sRGB texels, row-major from the top row.
    pub fn from_srgb8(width: u32, height: u32, texels: Vec<[u8; 3]>) -> Option<Texture> {
        (width > 0 && height > 0 && texels.len() as u64 == width as u64 * height as u64).then_some(
            Texture {
                width,
                height,
                texels,
            },
        )
    }

    /// Reads a PNG or JPEG file (any colour type; alpha is ignored).
    pub fn load(path: &Path) -> Result<Texture, String> {
        let reader = image::ImageReader::open(path)
            .map_err(|e| format!("cannot open: {e}"))?
            .with_guessed_format()
            .map_err(|e| format!("cannot read: {e}"))?;
        let (w, h) = reader
            .into_dimensions()
            .map_err(|e| format!("cannot decode: {e}"))?;
        if w as u64 * h as u64 > MAX_TEXELS {
            return Err(format!("{w} x {h} texels: expected at most {MAX_TEXELS}"));
        }
        let img = image::ImageReader::open(path)
            .map_err(|e| format!("cannot open: {e}"))?
            .with_guessed_format()
            .map_err(|e| format!("cannot read: {e}"))?
            .decode()
            .map_err(|e| format!("cannot decode: {e}"))?
            .into_rgb8();
        let (w, h) = img.dimensions();
        let texels = img.pixels().map(|p| p.0).collect();
        Texture::from_srgb8(w, h, texels).ok_or_else(|| "empty image".to_string())
    }

    /// Width and height in texels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// The linear RGB texel at integer coordinates, wrapped into the image.
    #[inline]
    fn texel(&self, x: i64, y: i64) -> [f32; 3] {
        let (w, h) = (self.width as i64, self.height as i64);
        let (x, y) = (x.rem_euclid(w) as usize, y.rem_euclid(h) as usize);
        let t = self.texels[y * w as usize + x];
        let l = lut();
        [l[t[0] as usize], l[t[1] as usize], l[t[2] as usize]]
    }

    /// Bilinear sample at texture coordinates (u, v) in OBJ convention (v = 0 at the
    /// image's bottom row), with wrap addressing: the coordinates repeat with period 1.
    /// Texel centres lie at (i + 1/2) / width.
    pub fn sample(&self, u: f64, v: f64) -> [f32; 3] {
        if !(u.is_finite() && v.is_finite()) {
            return [0.0; 3];
        }
        // Reduce first so that a large coordinate keeps its fraction's digits.
        let (u, v) = (u.rem_euclid(1.0), (1.0 - v).rem_euclid(1.0));
        let x = u * self.width as f64 - 0.5;
        let y = v * self.height as f64 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let (a, b) = (self.texel(x0, y0), self.texel(x0 + 1, y0));
        let (c, d) = (self.texel(x0, y0 + 1), self.texel(x0 + 1, y0 + 1));
        std::array::from_fn(|k| {
            let top = a[k] + fx * (b[k] - a[k]);
            let bottom = c[k] + fx * (d[k] - c[k]);
            top + fy * (bottom - top)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_decoding_matches_the_standard() {
        assert_eq!(srgb_to_linear(0), 0.0);
        assert_eq!(srgb_to_linear(255), 1.0);
        // 0.5 in sRGB is 0.214 linear (IEC 61966-2-1).
        assert!((srgb_to_linear(128) - 0.2158605).abs() < 1e-6);
    }

    #[test]
    fn bilinear_wraps_and_hits_texel_centres() {
        // 2 x 1: black, white (in sRGB 255 = linear 1).
        let t = Texture::from_srgb8(2, 1, vec![[0; 3], [255; 3]]).unwrap();
        // Texel centres: u = 0.25 (black) and 0.75 (white).
        assert_eq!(t.sample(0.25, 0.5), [0.0; 3]);
        assert_eq!(t.sample(0.75, 0.5), [1.0; 3]);
        // Halfway between the centres, and across the wrap at u = 0 (= 1).
        assert_eq!(t.sample(0.5, 0.5), [0.5; 3]);
        assert_eq!(t.sample(0.0, 0.5), [0.5; 3]);
        assert_eq!(t.sample(1.25, 7.5), t.sample(0.25, 0.5));
        assert_eq!(t.sample(-0.75, 0.5), t.sample(0.25, 0.5));
    }

    #[test]
    fn v_points_up_the_image() {
        // 1 x 2: top row red, bottom row blue; v = 0.25 is the bottom texel's centre.
        let t = Texture::from_srgb8(1, 2, vec![[255, 0, 0], [0, 0, 255]]).unwrap();
        assert_eq!(t.sample(0.5, 0.25), [0.0, 0.0, 1.0]);
        assert_eq!(t.sample(0.5, 0.75), [1.0, 0.0, 0.0]);
    }
}
