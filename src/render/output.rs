//! Images and their files: linear RGB frames written as 8-bit sRGB PNG or linear float
//! OpenEXR, through a temporary file and a rename, so that an interrupted or failed write
//! never leaves a broken image where the user asked for one.

use std::path::{Path, PathBuf};

use super::crop::Placement;
use crate::files::AtomicFile;

/// A linear-RGB image.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major pixels, top row first, linear RGB radiance.
    pub pixels: Vec<[f32; 3]>,
}

/// Why an image could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// Unsupported extension.
    #[error("{}: unknown image format: expected a path ending in .png or .exr", .0.display())]
    Format(PathBuf),
    /// The folder does not exist or is not writable.
    #[error("{}: cannot write the image ({error}): expected an existing, writable folder", .path.display())]
    Io {
        /// Output path.
        path: PathBuf,
        /// The I/O error (in the message, so not also a `source` that would print it twice).
        error: std::io::Error,
    },
    /// The file at the path exists and is read-only: it is not replaced, as `cp` would not
    /// replace it (`files::check_replaceable`).
    #[error(
        "{}: cannot replace the image ({error}): expected a writable file or a new name \
         (`chmod u+w` it to let penumbra replace it)",
        .path.display()
    )]
    ReadOnly {
        /// Output path.
        path: PathBuf,
        /// The I/O error (in the message, so not also a `source`).
        error: std::io::Error,
    },
    /// Some pixels are not finite (NaN or infinite) after the exposure: written, they would
    /// be inf or NaN in an EXR, or white or black in a PNG, without a word.
    #[error(
        "{}: {count} pixels are not finite after the exposure (the first at x = {x}, y = {y}): \
         expected a finite image (lower --exposure, the lights' intensity or the ambient)",
        .path.display()
    )]
    NonFinite {
        /// Output path.
        path: PathBuf,
        /// Pixels with a non-finite channel.
        count: usize,
        /// Column of the first.
        x: u32,
        /// Row of the first.
        y: u32,
    },
    /// Writing the file failed part way (no room on the disk, past the file-size limit);
    /// the partial temporary file is removed and any old image at the path is untouched.
    #[error(
        "{}: cannot write the image ({error}): expected room for it (free disk space, \
         a file-size limit such as `ulimit -f` above its size); the old file, if any, is untouched",
        .path.display()
    )]
    Write {
        /// Output path.
        path: PathBuf,
        /// The I/O error (in the message, so not also a `source`).
        error: std::io::Error,
    },
    /// The encoder failed.
    #[error("{}: cannot encode the image: {error}", .path.display())]
    Encode {
        /// Output path.
        path: PathBuf,
        /// The encoder's error.
        error: image::ImageError,
    },
}

/// The sRGB transfer function of a linear value, clamped to [0, 1].
#[inline]
pub fn srgb_encode(v: f32) -> f32 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// The image format of `path`, from its extension.
fn format_of(path: &Path) -> Result<image::ImageFormat, OutputError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("png") => Ok(image::ImageFormat::Png),
        Some("exr") => Ok(image::ImageFormat::OpenExr),
        _ => Err(OutputError::Format(path.to_path_buf())),
    }
}

/// The folder `path` will be written into.
fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Checks, before any work, that an image can be written to `path`: a known format and an
/// existing folder in which a file can be created (the temporary file is created and
/// removed again), and no read-only file at `path` ([`OutputError::ReadOnly`]).
pub fn check_path(path: &Path) -> Result<(), OutputError> {
    format_of(path)?;
    crate::files::check_replaceable(path).map_err(|error| OutputError::ReadOnly {
        path: path.to_path_buf(),
        error,
    })?;
    let io = |error| OutputError::Io {
        path: path.to_path_buf(),
        error,
    };
    let dir = folder_of(path);
    if !dir.is_dir() {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            format!("folder {} does not exist", dir.display()),
        )));
    }
    if path.is_dir() {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "the path is a folder".to_string(),
        )));
    }
    // The temporary file is created and, dropped, removed again.
    AtomicFile::create(path).map(drop).map_err(io)
}

/// A writer that keeps a copy of its first I/O error: the EXR encoder reports a failed write
/// as an encoding error whose message is all that is left of the cause, and the user needs
/// the cause (EFBIG, ENOSPC) itself.
struct Recording<W> {
    inner: W,
    failed: Option<std::io::Error>,
}

impl<W> Recording<W> {
    fn note<T>(&mut self, r: std::io::Result<T>) -> std::io::Result<T> {
        if let Err(e) = &r {
            if self.failed.is_none() {
                self.failed = Some(match e.raw_os_error() {
                    Some(code) => std::io::Error::from_raw_os_error(code),
                    None => std::io::Error::new(e.kind(), e.to_string()),
                });
            }
        }
        r
    }
}

impl<W: std::io::Write> std::io::Write for Recording<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let r = self.inner.write(buf);
        self.note(r)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        let r = self.inner.flush();
        self.note(r)
    }
}

impl<W: std::io::Seek> std::io::Seek for Recording<W> {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        let r = self.inner.seek(pos);
        self.note(r)
    }
}

impl Frame {
    /// 8-bit sRGB bytes after multiplying by 2^exposure.
    pub fn to_srgb8(&self, exposure: f64) -> Vec<u8> {
        let k = 2f64.powf(exposure) as f32;
        self.pixels
            .iter()
            .flat_map(|p| p.map(|c| (srgb_encode(c * k) * 255.0 + 0.5) as u8))
            .collect()
    }

    /// Writes the frame to `path` (.png: 8-bit sRGB with `exposure` stops; .exr: linear
    /// 32-bit float, exposure applied too), through a temporary file renamed over it. An
    /// existing file at `path` is replaced with its mode kept, unless it is read-only
    /// ([`OutputError::ReadOnly`]).
    pub fn write(&self, path: &Path, exposure: f64) -> Result<(), OutputError> {
        self.write_placed(path, exposure, None)
    }

    /// [`Frame::write`], of a region of a larger frame where `placement` says so (the
    /// frame is then `placement.crop`'s pixels): an EXR's data window is the crop and its
    /// display window the full frame; a PNG holds a `penumbra:crop` text chunk
    /// ([`Placement::png_text`]). [`super::merge`] reads both back. The pixels are encoded
    /// as [`Frame::write`] encodes them.
    pub fn write_placed(
        &self,
        path: &Path,
        exposure: f64,
        placement: Option<Placement>,
    ) -> Result<(), OutputError> {
        let fmt = format_of(path)?;
        let k = 2f64.powf(exposure) as f32;
        let bad = |p: &[f32; 3]| p.iter().any(|&c| !(c * k).is_finite());
        if let Some(first) = self.pixels.iter().position(bad) {
            let w = self.width.max(1) as usize;
            let (x0, y0) = placement.map_or((0, 0), |p| (p.crop.x0, p.crop.y0));
            return Err(OutputError::NonFinite {
                path: path.to_path_buf(),
                count: self.pixels.iter().filter(|p| bad(p)).count(),
                x: x0 + (first % w) as u32,
                y: y0 + (first / w) as u32,
            });
        }
        let (w, h) = (self.width, self.height);
        match (fmt, placement) {
            (image::ImageFormat::Png, None) => {
                write_with(path, |out| png_full(out, w, h, self.to_srgb8(exposure)))
            }
            (image::ImageFormat::Png, Some(p)) => {
                write_with(path, |out| png_placed(out, &p, self.to_srgb8(exposure)))
            }
            (_, None) => write_with(path, |out| {
                let data: Vec<f32> = self.pixels.iter().flat_map(|p| p.map(|c| c * k)).collect();
                exr_full(out, w, h, data)
            }),
            (_, Some(p)) => write_with(path, |out| {
                exr_placed(out, &p, &|i| self.pixels[i].map(|c| c * k))
            }),
        }
    }
}

/// Writes 8-bit sRGB bytes (RGB, row-major, `width` x `height`) to `path` as a PNG,
/// encoded exactly as [`Frame::write`] encodes a frame's (so that an image assembled from
/// its parts has the bytes of the one rendered whole), through a temporary file.
pub fn write_srgb8(
    path: &Path,
    width: u32,
    height: u32,
    bytes: Vec<u8>,
) -> Result<(), OutputError> {
    match format_of(path)? {
        image::ImageFormat::Png => write_with(path, |out| png_full(out, width, height, bytes)),
        _ => Err(OutputError::Format(path.to_path_buf())),
    }
}

/// The writer the encoders write into: buffered, keeping its first I/O error.
type Out<'f> = Recording<std::io::BufWriter<&'f mut std::fs::File>>;

/// A PNG of the whole frame, as `image` encodes it.
fn png_full(out: &mut Out, w: u32, h: u32, bytes: Vec<u8>) -> Result<(), image::ImageError> {
    match image::RgbImage::from_raw(w, h, bytes) {
        Some(b) => b.write_to(out, image::ImageFormat::Png),
        None => Err(dimension_mismatch()),
    }
}

/// A linear EXR of the whole frame, as `image` encodes it.
fn exr_full(out: &mut Out, w: u32, h: u32, data: Vec<f32>) -> Result<(), image::ImageError> {
    match image::Rgb32FImage::from_raw(w, h, data) {
        Some(b) => b.write_to(out, image::ImageFormat::OpenExr),
        None => Err(dimension_mismatch()),
    }
}

fn dimension_mismatch() -> image::ImageError {
    image::ImageError::Parameter(image::error::ParameterError::from_kind(
        image::error::ParameterErrorKind::DimensionMismatch,
    ))
}

fn encoding_error(
    fmt: image::ImageFormat,
    e: impl std::error::Error + Send + Sync + 'static,
) -> image::ImageError {
    image::ImageError::Encoding(image::error::EncodingError::new(
        image::error::ImageFormatHint::Exact(fmt),
        e,
    ))
}

/// A region's PNG: 8-bit sRGB RGB with the [`crate::render::crop::PNG_KEYWORD`] text chunk.
fn png_placed(out: &mut Out, p: &Placement, bytes: Vec<u8>) -> Result<(), image::ImageError> {
    let err = |e| encoding_error(image::ImageFormat::Png, e);
    let mut enc = png::Encoder::new(&mut *out, p.crop.width(), p.crop.height());
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.add_text_chunk(super::crop::PNG_KEYWORD.to_string(), p.png_text())
        .map_err(err)?;
    let mut w = enc.write_header().map_err(err)?;
    w.write_image_data(&bytes).map_err(err)?;
    w.finish().map_err(err)
}

/// A region's linear EXR: R, G, B in f32, its data window the crop, its display window the
/// full frame. `pixel(i)` is the crop's pixel i (row-major).
fn exr_placed(
    out: &mut Out,
    p: &Placement,
    pixel: &(dyn Fn(usize) -> [f32; 3] + Sync),
) -> Result<(), image::ImageError> {
    use exr::prelude::*;
    let (cw, ch) = (p.crop.width() as usize, p.crop.height() as usize);
    let attributes = LayerAttributes {
        layer_position: Vec2(p.crop.x0 as i32, p.crop.y0 as i32),
        ..LayerAttributes::default()
    };
    let channels = SpecificChannels::rgb(|at: Vec2<usize>| {
        let [r, g, b] = pixel(at.y() * cw + at.x());
        (r, g, b)
    });
    let layer = Layer::new((cw, ch), attributes, Encoding::default(), channels);
    let display = IntegerBounds::new((0, 0), (p.width as usize, p.height as usize));
    Image::new(ImageAttributes::new(display), layer)
        .write()
        .to_buffered(out)
        .map_err(|e| encoding_error(image::ImageFormat::OpenExr, e))
}

/// Writes a file at `path` whole or not at all: the folder and the target are checked, the
/// encoder writes into a temporary file beside it (buffered; a failed write is reported
/// as the I/O error itself, whatever the encoder made of it), and the temporary file is
/// renamed over `path`.
fn write_with(
    path: &Path,
    encode: impl FnOnce(&mut Out) -> Result<(), image::ImageError>,
) -> Result<(), OutputError> {
    let dir = folder_of(path);
    let io = |error| OutputError::Io {
        path: path.to_path_buf(),
        error,
    };
    if !dir.is_dir() {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            format!("folder {} does not exist", dir.display()),
        )));
    }
    crate::files::check_replaceable(path).map_err(|error| OutputError::ReadOnly {
        path: path.to_path_buf(),
        error,
    })?;
    let mut tmp = AtomicFile::create(path).map_err(io)?;
    let result = encode_into(tmp.file(), encode);
    if let Err(e) = result {
        // Dropped, the temporary file is removed.
        drop(tmp);
        let write = |error| OutputError::Write {
            path: path.to_path_buf(),
            error,
        };
        return Err(match e {
            image::ImageError::IoError(error) => write(error),
            error => OutputError::Encode {
                path: path.to_path_buf(),
                error,
            },
        });
    }
    tmp.commit().map_err(io)
}

/// Runs `encode` into `file` (buffered; the buffer's tail is flushed here). A failed write
/// is reported as the I/O error itself, whatever the encoder made of it.
fn encode_into(
    file: &mut std::fs::File,
    encode: impl FnOnce(&mut Out) -> Result<(), image::ImageError>,
) -> Result<(), image::ImageError> {
    let mut out = Recording {
        inner: std::io::BufWriter::new(file),
        failed: None,
    };
    let encoded = encode(&mut out);
    let Recording { inner, failed } = out;
    match (encoded, failed) {
        // A failed write is reported as itself, whatever the encoder made of it.
        (_, Some(e)) => Err(image::ImageError::IoError(e)),
        (Err(e), None) => Err(e),
        // The buffer's tail is written here, where its error (EFBIG, ENOSPC) is seen; a
        // BufWriter dropped unflushed would lose it.
        (Ok(()), None) => inner
            .into_inner()
            .map(drop)
            .map_err(|e| image::ImageError::IoError(e.into_error())),
    }
}
