//! Diffuse textures (`map_Kd`): 8-bit sRGB images decoded through `image` (PNG, JPEG),
//! sampled bilinearly in linear RGB with wrap (repeat) addressing.
//!
//! A texture is opened by the loader (its file read through the regular-file gate and its
//! header parsed: dimensions and colour type) and decoded later, once the render's memory
//! estimate, which counts it from the header, has been checked ([`Texture::decode`]): so a
//! small file of huge dimensions is refused before its texels are allocated. Decoding
//! allocates through `try_reserve`, so that a failed allocation is an error, never an abort.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Where a texture comes from: its file and the line that names it (an MTL's `map_Kd`, or
/// a scene file's `texture`).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct TextureRef {
    /// The image file, resolved relative to the file that names it.
    pub path: PathBuf,
    /// The file that names it: the MTL file, or the scene file.
    pub mtl: PathBuf,
    /// The line in it, 1-based.
    pub line: usize,
    /// The key that names it there: `map_Kd` or `texture`.
    pub key: &'static str,
}

impl std::fmt::Display for TextureRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} ({} at {}:{})",
            self.path.display(),
            self.key,
            self.mtl.display(),
            self.line
        )
    }
}

/// An RGB texture, stored as its 8-bit sRGB texels (a quarter of the memory of linear f32)
/// and decoded to linear through a 256-entry table at each tap, so that filtering happens
/// in linear RGB.
#[derive(Clone)]
pub struct Texture {
    width: u32,
    height: u32,
    /// The file and line, for messages; None for a texture made in memory.
    source: Option<TextureRef>,
    /// The file's bytes, until decoded (empty for a texture made in memory).
    encoded: Vec<u8>,
    /// Bytes per texel of the decoder's output (its colour type), for the estimate.
    native_bpp: u64,
    /// Row-major from the image's top row, sRGB-encoded, 3 bytes a texel; or why the image
    /// could not be decoded.
    texels: OnceLock<Result<Vec<u8>, String>>,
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

/// A decoder for `bytes`, PNG or JPEG by their content (not their name).
fn decoder(bytes: &[u8]) -> Result<impl image::ImageDecoder + '_, String> {
    let reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| format!("cannot read: {e}"))?;
    match reader.format() {
        Some(image::ImageFormat::Png | image::ImageFormat::Jpeg) => {}
        Some(f) => return Err(format!("a {f:?} image: expected PNG or JPEG")),
        None => return Err("not a PNG or JPEG image: expected PNG or JPEG".into()),
    }
    reader
        .into_decoder()
        .map_err(|e| format!("cannot decode: {e}"))
}

/// A vector of `n` zero bytes, or an error where the allocation fails.
fn zeroed(n: u64) -> Result<Vec<u8>, String> {
    let fail = || format!("cannot allocate {n} bytes to decode it");
    let n = usize::try_from(n).map_err(|_| fail())?;
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| fail())?;
    v.resize(n, 0);
    Ok(v)
}

/// `buf`, the decoder's output in colour type `ct`, as 8-bit RGB: grey is repeated, alpha
/// dropped, 16-bit channels rounded to 8 bits (`(x + 128) / 257`, as `image` does).
fn to_rgb8(ct: image::ColorType, buf: &[u8], texels: usize) -> Result<Vec<u8>, String> {
    use image::ColorType as C;
    let (channels, wide) = match ct {
        C::L8 => (1, false),
        C::La8 => (2, false),
        C::Rgb8 => (3, false),
        C::Rgba8 => (4, false),
        C::L16 => (1, true),
        C::La16 => (2, true),
        C::Rgb16 => (3, true),
        C::Rgba16 => (4, true),
        other => {
            return Err(format!(
                "colour type {other:?}: expected 8 or 16-bit grey or RGB"
            ))
        }
    };
    let bytes = if wide { 2 } else { 1 };
    let px = channels * bytes;
    if buf.len() != texels * px {
        return Err(format!(
            "the decoder gave {} bytes for {texels} texels: expected {}",
            buf.len(),
            texels * px
        ));
    }
    let mut out = zeroed(texels as u64 * 3)?;
    let sample = |t: &[u8], c: usize| -> u8 {
        if wide {
            let v = u16::from_ne_bytes([t[2 * c], t[2 * c + 1]]) as u32;
            ((v + 128) / 257) as u8
        } else {
            t[c]
        }
    };
    for (o, t) in out.chunks_exact_mut(3).zip(buf.chunks_exact(px)) {
        if channels < 3 {
            o.fill(sample(t, 0));
        } else {
            for (c, x) in o.iter_mut().enumerate() {
                *x = sample(t, c);
            }
        }
    }
    Ok(out)
}

impl Texture {
    /// A texture from sRGB texels, row-major from the top row.
    pub fn from_srgb8(width: u32, height: u32, texels: Vec<[u8; 3]>) -> Option<Texture> {
        (width > 0 && height > 0 && texels.len() as u64 == width as u64 * height as u64).then(
            || Texture {
                width,
                height,
                source: None,
                encoded: Vec::new(),
                native_bpp: 3,
                texels: OnceLock::from(Ok(texels.into_iter().flatten().collect())),
            },
        )
    }

    /// Opens the PNG or JPEG file of `source` (any colour type; alpha is ignored): reads it
    /// through the regular-file gate ([`crate::files::read_bytes`], so a FIFO or a device is
    /// refused at once) and parses its header. The texels are decoded by [`Texture::decode`].
    pub fn open(source: &TextureRef) -> Result<Texture, String> {
        let encoded = crate::files::read_bytes(&source.path, crate::files::MAX_TEXTURE_BYTES)
            .map_err(|e| format!("cannot read: {e}"))?;
        let (width, height, native_bpp) = {
            let d = decoder(&encoded)?;
            let (w, h) = image::ImageDecoder::dimensions(&d);
            (
                w,
                h,
                image::ImageDecoder::color_type(&d).bytes_per_pixel() as u64,
            )
        };
        let texels = width as u64 * height as u64;
        if texels == 0 {
            return Err("an empty image: expected at least one texel".into());
        }
        if texels > MAX_TEXELS {
            return Err(format!(
                "{width} x {height} texels: expected at most {MAX_TEXELS}"
            ));
        }
        Ok(Texture {
            width,
            height,
            source: Some(source.clone()),
            encoded,
            native_bpp,
            texels: OnceLock::new(),
        })
    }

    /// Opens and decodes the image file at `path` (PNG or JPEG).
    pub fn load(path: &Path) -> Result<Texture, String> {
        let t = Texture::open(&TextureRef {
            path: path.to_path_buf(),
            mtl: PathBuf::new(),
            line: 0,
            key: "map_Kd",
        })?;
        t.decode().map_err(str::to_string)?;
        Ok(t)
    }

    /// The file and MTL line the texture comes from (None: made in memory).
    pub fn source(&self) -> Option<&TextureRef> {
        self.source.as_ref()
    }

    /// Bytes the texture holds once decoded: its texels (3 a texel) and the file's bytes.
    pub fn resident_bytes(&self) -> u64 {
        self.width as u64 * self.height as u64 * 3 + self.encoded.len() as u64
    }

    /// Bytes decoding needs for a while on top of [`Texture::resident_bytes`]: the decoder's
    /// output in the file's colour type (up to 8 bytes a texel), and for JPEG as much again
    /// for the decoder's own planes and its copy of the file (an upper estimate). Zero once
    /// decoded.
    pub fn decode_bytes(&self) -> u64 {
        if self.texels.get().is_some() {
            return 0;
        }
        let out = self.width as u64 * self.height as u64 * self.native_bpp;
        let jpeg = self.encoded.starts_with(&[0xff, 0xd8]);
        if jpeg {
            2 * out + self.encoded.len() as u64
        } else {
            out
        }
    }

    /// Decodes the texels, once (later calls return the first call's result). Errors: the
    /// image data is malformed or truncated, or memory for it cannot be allocated.
    /// The first failure is sent to `log::warn!` (see [`Texture::warning`]).
    pub fn decode(&self) -> Result<(), &str> {
        match self.decoded() {
            Ok(_) => Ok(()),
            Err(e) => Err(e),
        }
    }

    /// The warning for a texture that cannot be decoded: `texture FILE (map_Kd at MTL:LINE):
    /// WHY; using the Kd colour`.
    pub fn warning(&self, why: &str) -> String {
        match &self.source {
            Some(src) => format!("texture {src}: {why}; using the Kd colour"),
            None => format!("texture: {why}; using the Kd colour"),
        }
    }

    fn decoded(&self) -> &Result<Vec<u8>, String> {
        self.texels.get_or_init(|| {
            let r = self.decode_now();
            if let Err(why) = &r {
                log::warn!("{}", self.warning(why));
            }
            r
        })
    }

    fn decode_now(&self) -> Result<Vec<u8>, String> {
        let d = decoder(&self.encoded)?;
        let ct = image::ImageDecoder::color_type(&d);
        if image::ImageDecoder::dimensions(&d) != (self.width, self.height) {
            return Err("the header changed between reads (a bug)".into());
        }
        let mut buf = zeroed(image::ImageDecoder::total_bytes(&d))?;
        image::ImageDecoder::read_image(d, &mut buf).map_err(|e| format!("cannot decode: {e}"))?;
        to_rgb8(ct, &buf, self.width as usize * self.height as usize)
    }

    /// The texels, decoding them on first use; None where they cannot be decoded.
    fn texels(&self) -> Option<&[u8]> {
        self.decoded().as_ref().ok().map(Vec::as_slice)
    }

    /// Width and height in texels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// The linear RGB texel at integer coordinates, wrapped into the image.
    #[inline]
    fn texel(&self, texels: &[u8], x: i64, y: i64) -> [f32; 3] {
        let (w, h) = (self.width as i64, self.height as i64);
        let (x, y) = (x.rem_euclid(w) as usize, y.rem_euclid(h) as usize);
        let i = 3 * (y * w as usize + x);
        let l = lut();
        [
            l[texels[i] as usize],
            l[texels[i + 1] as usize],
            l[texels[i + 2] as usize],
        ]
    }

    /// Bilinear sample at texture coordinates (u, v) in OBJ convention (v = 0 at the
    /// image's bottom row), with wrap addressing: the coordinates repeat with period 1.
    /// Texel centres lie at (i + 1/2) / width. None where the image cannot be decoded
    /// (the caller falls back to its colour); black at non-finite coordinates, which the
    /// loader refuses in files.
    pub fn sample(&self, u: f64, v: f64) -> Option<[f32; 3]> {
        let texels = self.texels()?;
        if !(u.is_finite() && v.is_finite()) {
            return Some([0.0; 3]);
        }
        // Reduce first so that a large coordinate keeps its fraction's digits.
        let (u, v) = (u.rem_euclid(1.0), (1.0 - v).rem_euclid(1.0));
        let x = u * self.width as f64 - 0.5;
        let y = v * self.height as f64 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let t = |x, y| self.texel(texels, x, y);
        let (a, b) = (t(x0, y0), t(x0 + 1, y0));
        let (c, d) = (t(x0, y0 + 1), t(x0 + 1, y0 + 1));
        Some(std::array::from_fn(|k| {
            let top = a[k] + fx * (b[k] - a[k]);
            let bottom = c[k] + fx * (d[k] - c[k]);
            top + fy * (bottom - top)
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    impl Texture {
        fn sample_ok(&self, u: f64, v: f64) -> [f32; 3] {
            self.sample(u, v).expect("decoded")
        }
    }

    fn png(img: image::DynamicImage) -> Vec<u8> {
        let mut v = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut v), image::ImageFormat::Png)
            .unwrap();
        v
    }

    fn from_bytes(bytes: Vec<u8>) -> Result<Texture, String> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.png");
        std::fs::write(&path, bytes).unwrap();
        Texture::open(&TextureRef {
            path,
            mtl: "m.mtl".into(),
            line: 3,
            key: "map_Kd",
        })
    }

    #[test]
    fn colour_types_decode_to_the_same_rgb8() {
        let rgb =
            image::RgbImage::from_fn(3, 2, |x, y| image::Rgb([40 * x as u8, 90 * y as u8, 7]));
        let want = rgb.as_raw().clone();
        for img in [
            image::DynamicImage::ImageRgb8(rgb.clone()),
            image::DynamicImage::ImageRgba8(
                image::DynamicImage::ImageRgb8(rgb.clone()).into_rgba8(),
            ),
            image::DynamicImage::ImageRgb16(
                image::DynamicImage::ImageRgb8(rgb.clone()).into_rgb16(),
            ),
            image::DynamicImage::ImageRgba16(
                image::DynamicImage::ImageRgb8(rgb.clone()).into_rgba16(),
            ),
        ] {
            let t = from_bytes(png(img.clone())).unwrap();
            assert_eq!(t.size(), (3, 2));
            t.decode().unwrap();
            assert_eq!(t.texels().unwrap(), want.as_slice(), "{:?}", img.color());
            assert_eq!(t.decode_bytes(), 0);
        }
        let grey = image::GrayImage::from_fn(2, 1, |x, _| image::Luma([100 + x as u8]));
        let t = from_bytes(png(image::DynamicImage::ImageLuma8(grey))).unwrap();
        assert_eq!(t.texels().unwrap(), [100, 100, 100, 101, 101, 101]);
    }

    /// The header is read at open, the texels only at decode: a file cut off after its
    /// header opens (with its size known) and fails to decode, an error and no texels.
    #[test]
    fn a_truncated_image_opens_and_fails_to_decode() {
        let bytes = png(image::DynamicImage::ImageRgb8(image::RgbImage::from_fn(
            64,
            64,
            |x, y| image::Rgb([x as u8, y as u8, (x * y) as u8]),
        )));
        let t = from_bytes(bytes[..bytes.len() / 2].to_vec()).unwrap();
        assert_eq!(t.size(), (64, 64));
        assert_eq!(t.resident_bytes(), 64 * 64 * 3 + bytes.len() as u64 / 2);
        assert_eq!(t.decode_bytes(), 64 * 64 * 3);
        assert!(t.decode().is_err());
        assert_eq!(t.sample(0.5, 0.5), None);
        assert!(from_bytes(b"not an image".to_vec()).is_err());
    }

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
        assert_eq!(t.sample_ok(0.25, 0.5), [0.0; 3]);
        assert_eq!(t.sample_ok(0.75, 0.5), [1.0; 3]);
        // Halfway between the centres, and across the wrap at u = 0 (= 1).
        assert_eq!(t.sample_ok(0.5, 0.5), [0.5; 3]);
        assert_eq!(t.sample_ok(0.0, 0.5), [0.5; 3]);
        assert_eq!(t.sample_ok(1.25, 7.5), t.sample_ok(0.25, 0.5));
        assert_eq!(t.sample_ok(-0.75, 0.5), t.sample_ok(0.25, 0.5));
    }

    #[test]
    fn v_points_up_the_image() {
        // 1 x 2: top row red, bottom row blue; v = 0.25 is the bottom texel's centre.
        let t = Texture::from_srgb8(1, 2, vec![[255, 0, 0], [0, 0, 255]]).unwrap();
        assert_eq!(t.sample_ok(0.5, 0.25), [0.0, 0.0, 1.0]);
        assert_eq!(t.sample_ok(0.5, 0.75), [1.0, 0.0, 0.0]);
    }
}
