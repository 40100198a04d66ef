//! Images and their files: linear RGB frames written as 8-bit sRGB PNG or linear float
//! OpenEXR, through a temporary file and a rename, so that an interrupted or failed write
//! never leaves a broken image where the user asked for one.

use std::path::{Path, PathBuf};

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
        let result = self.encode(tmp.file(), fmt, exposure);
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

    /// Encodes the frame as `fmt` into `file` (buffered; the buffer's tail is flushed here).
    /// A failed write is reported as the I/O error itself, whatever the encoder made of it.
    fn encode(
        &self,
        file: &mut std::fs::File,
        fmt: image::ImageFormat,
        exposure: f64,
    ) -> Result<(), image::ImageError> {
        let k = 2f64.powf(exposure) as f32;
        let mut out = Recording {
            inner: std::io::BufWriter::new(file),
            failed: None,
        };
        let encoded = match fmt {
            image::ImageFormat::Png => {
                let buf =
                    image::RgbImage::from_raw(self.width, self.height, self.to_srgb8(exposure));
                buf.map(|b| b.write_to(&mut out, fmt))
            }
            _ => {
                let data: Vec<f32> = self.pixels.iter().flat_map(|p| p.map(|c| c * k)).collect();
                let buf = image::Rgb32FImage::from_raw(self.width, self.height, data);
                buf.map(|b| b.write_to(&mut out, fmt))
            }
        };
        let encoded = match encoded {
            Some(r) => r,
            None => Err(image::ImageError::Parameter(
                image::error::ParameterError::from_kind(
                    image::error::ParameterErrorKind::DimensionMismatch,
                ),
            )),
        };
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
}
