//! Images and their files: linear RGB frames written as 8-bit sRGB PNG or linear float
//! OpenEXR, through a temporary file and a rename, so that an interrupted or failed write
//! never leaves a broken image where the user asked for one.

use std::path::{Path, PathBuf};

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
    #[error("{}: cannot write the image ({source}): expected an existing, writable folder", .path.display())]
    Io {
        /// Output path.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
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
    /// The encoder failed.
    #[error("{}: cannot encode the image: {source}", .path.display())]
    Encode {
        /// Output path.
        path: PathBuf,
        /// The encoder's error.
        source: image::ImageError,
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

/// The temporary file a write of `path` goes through: hidden, beside it, named after the
/// program and the process, so that one left behind by SIGKILL is recognisable as ours.
pub fn temporary_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    folder_of(path).join(format!(".{name}.penumbra-{}.tmp", std::process::id()))
}

/// Checks, before any work, that an image can be written to `path`: a known format and an
/// existing folder in which a file can be created (the temporary file is created and
/// removed again).
pub fn check_path(path: &Path) -> Result<(), OutputError> {
    format_of(path)?;
    let io = |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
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
    let tmp = temporary_path(path);
    std::fs::File::create(&tmp).map_err(io)?;
    let _ = std::fs::remove_file(&tmp);
    Ok(())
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
    /// 32-bit float, exposure applied too).
    pub fn write(&self, path: &Path, exposure: f64) -> Result<(), OutputError> {
        let fmt = format_of(path)?;
        let dir = folder_of(path);
        let k = 2f64.powf(exposure) as f32;
        let bad = |p: &[f32; 3]| p.iter().any(|&c| !(c * k).is_finite());
        if let Some(first) = self.pixels.iter().position(bad) {
            let w = self.width.max(1) as usize;
            return Err(OutputError::NonFinite {
                path: path.to_path_buf(),
                count: self.pixels.iter().filter(|p| bad(p)).count(),
                x: (first % w) as u32,
                y: (first / w) as u32,
            });
        }
        let io = |source| OutputError::Io {
            path: path.to_path_buf(),
            source,
        };
        if !dir.is_dir() {
            return Err(io(std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!("folder {} does not exist", dir.display()),
            )));
        }
        let tmp = temporary_path(path);
        let encoded = match fmt {
            image::ImageFormat::Png => {
                let buf =
                    image::RgbImage::from_raw(self.width, self.height, self.to_srgb8(exposure));
                buf.map(|b| b.save_with_format(&tmp, fmt))
            }
            _ => {
                let k = 2f64.powf(exposure) as f32;
                let data: Vec<f32> = self.pixels.iter().flat_map(|p| p.map(|c| c * k)).collect();
                let buf = image::Rgb32FImage::from_raw(self.width, self.height, data);
                buf.map(|b| b.save_with_format(&tmp, fmt))
            }
        };
        let result = match encoded {
            Some(r) => r,
            None => Err(image::ImageError::Parameter(
                image::error::ParameterError::from_kind(
                    image::error::ParameterErrorKind::DimensionMismatch,
                ),
            )),
        };
        if let Err(e) = result {
            let _ = std::fs::remove_file(&tmp);
            return Err(match e {
                image::ImageError::IoError(source) => io(source),
                source => OutputError::Encode {
                    path: path.to_path_buf(),
                    source,
                },
            });
        }
        std::fs::rename(&tmp, path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            io(e)
        })
    }
}
