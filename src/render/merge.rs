//! Assembling a frame from the regions a farm rendered apart (`penumbra merge`).
//!
//! Each part is an image written by [`super::render_region`] and
//! [`Frame::write_placed`]: an EXR whose data window is its crop within the display
//! window of the full frame, or a PNG with a `penumbra:crop` text chunk
//! ([`super::crop::Placement::png_text`]). [`merge_files`] reads them ([`read_part`]),
//! checks that they tile the full frame exactly ([`check_tiling`]: the same full size, no
//! pixel covered twice, none left out) and writes the frame through the same encoder as a
//! render of the whole frame, so that the result has the very bytes of the image rendered
//! on one machine (the parts' pixels are those of the full render; see
//! [`super::render_region`]).
//!
//! EXR parts give an EXR or a PNG (the PNG of the EXR's linear values, as `render` would
//! write it at the exposure the parts were rendered with); PNG parts give a PNG only.

use std::path::{Path, PathBuf};

use super::crop::{Crop, Placement, PNG_KEYWORD};
use super::output::{write_srgb8, Frame, OutputError};

/// Largest part file read (4 GiB: a 2^28-pixel frame in f32 RGB is 3 GiB).
pub const MAX_PART_BYTES: u64 = 4 << 30;

/// One region read back.
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    /// Its file.
    pub path: PathBuf,
    /// Where it sits in the full frame.
    pub placement: Placement,
    /// Its pixels, row-major.
    pub pixels: PartPixels,
}

/// A part's pixels, as its file holds them.
#[derive(Clone, Debug, PartialEq)]
pub enum PartPixels {
    /// Linear RGB (an EXR part).
    Linear(Vec<[f32; 3]>),
    /// 8-bit sRGB, RGB bytes (a PNG part).
    Srgb8(Vec<u8>),
}

/// Why parts could not be merged; each names the part (or the output) and what was
/// expected.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// No part was given.
    #[error("no parts: expected the images of `penumbra render --crop` that tile the frame")]
    NoParts,
    /// A part cannot be read or decoded.
    #[error(
        "{}: cannot read the part ({error}): expected a PNG or EXR image written by \
         `penumbra render --crop`", .path.display()
    )]
    Read {
        /// The part.
        path: PathBuf,
        /// What went wrong.
        error: String,
    },
    /// A part does not say where it sits in the frame.
    #[error(
        "{}: {what}: expected a part written by `penumbra render --crop` (an EXR with its \
         data window, a PNG with a {PNG_KEYWORD:?} text chunk `X0,Y0,X1,Y1 of WxH`)",
        .path.display()
    )]
    NoPlacement {
        /// The part.
        path: PathBuf,
        /// What was found instead.
        what: String,
    },
    /// Parts of different formats.
    #[error(
        "{}: a {found} part among {expected} parts: expected every part in one format",
        .path.display()
    )]
    MixedFormats {
        /// The part.
        path: PathBuf,
        /// Its format.
        found: &'static str,
        /// The first part's.
        expected: &'static str,
    },
    /// Parts of frames of different sizes.
    #[error(
        "{}: a part of a {}x{} frame: expected {}x{}, the full size of {}",
        .path.display(), .size.0, .size.1, .expected.0, .expected.1, .first.display()
    )]
    FullSize {
        /// The part.
        path: PathBuf,
        /// The full size it records.
        size: (u32, u32),
        /// The first part's.
        expected: (u32, u32),
        /// The first part.
        first: PathBuf,
    },
    /// Two parts share pixels.
    #[error(
        "{}: its crop {crop} overlaps the crop {other_crop} of {}: expected parts that cover \
         each pixel once",
        .path.display(), .other.display()
    )]
    Overlap {
        /// The part.
        path: PathBuf,
        /// Its crop.
        crop: Crop,
        /// The part it overlaps.
        other: PathBuf,
        /// That part's crop.
        other_crop: Crop,
    },
    /// Pixels no part covers.
    #[error(
        "the parts leave {missing} pixels of the {width}x{height} frame uncovered, the first \
         at x = {x}, y = {y}: expected parts that tile the whole frame"
    )]
    Gap {
        /// Pixels uncovered.
        missing: u64,
        /// Column of the first.
        x: u32,
        /// Row of the first.
        y: u32,
        /// Frame width.
        width: u32,
        /// Frame height.
        height: u32,
    },
    /// PNG parts asked to make an EXR: their 8 bits cannot give the linear floats.
    #[error(
        "{}: PNG parts cannot make an EXR (8-bit sRGB holds less than linear float): \
         expected an output ending in .png, or EXR parts", .0.display()
    )]
    PngToExr(PathBuf),
    /// The output could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
}

impl PartPixels {
    fn format(&self) -> &'static str {
        match self {
            PartPixels::Linear(_) => "EXR",
            PartPixels::Srgb8(_) => "PNG",
        }
    }
}

/// Reads the part at `path`: an EXR (by its magic number) or a PNG, with where it sits.
pub fn read_part(path: &Path) -> Result<Part, MergeError> {
    let read = |error: String| MergeError::Read {
        path: path.to_path_buf(),
        error,
    };
    let bytes = crate::files::read_bytes(path, MAX_PART_BYTES).map_err(|e| read(e.to_string()))?;
    let (placement, pixels) = if bytes.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
        read_exr(path, &bytes)?
    } else if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        read_png(path, &bytes)?
    } else {
        return Err(read("neither a PNG nor an EXR file".to_string()));
    };
    Ok(Part {
        path: path.to_path_buf(),
        placement,
        pixels,
    })
}

fn read_png(path: &Path, bytes: &[u8]) -> Result<(Placement, PartPixels), MergeError> {
    let read = |e: png::DecodingError| MergeError::Read {
        path: path.to_path_buf(),
        error: e.to_string(),
    };
    let mut r = png::Decoder::new(std::io::Cursor::new(bytes))
        .read_info()
        .map_err(read)?;
    let info = r.info();
    let (w, h) = (info.width, info.height);
    let no_place = |what: String| MergeError::NoPlacement {
        path: path.to_path_buf(),
        what,
    };
    let text = info
        .uncompressed_latin1_text
        .iter()
        .find(|t| t.keyword == PNG_KEYWORD)
        .map(|t| t.text.clone())
        .ok_or_else(|| no_place(format!("no {PNG_KEYWORD:?} text chunk")))?;
    let placement = Placement::from_png_text(&text)
        .ok_or_else(|| no_place(format!("{PNG_KEYWORD} = {text:?}")))?;
    if (placement.crop.width(), placement.crop.height()) != (w, h) {
        return Err(no_place(format!(
            "{PNG_KEYWORD} = {text:?} on a {w}x{h} image"
        )));
    }
    if r.output_color_type() != (png::ColorType::Rgb, png::BitDepth::Eight) {
        return Err(MergeError::Read {
            path: path.to_path_buf(),
            error: format!("colour type {:?}", r.output_color_type()),
        });
    }
    let size = r.output_buffer_size().ok_or_else(|| MergeError::Read {
        path: path.to_path_buf(),
        error: "image too large".into(),
    })?;
    let mut buf = vec![0; size];
    let frame = r.next_frame(&mut buf).map_err(read)?;
    buf.truncate(frame.buffer_size());
    Ok((placement, PartPixels::Srgb8(buf)))
}

fn read_exr(path: &Path, bytes: &[u8]) -> Result<(Placement, PartPixels), MergeError> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |size, _| (size.width(), vec![[0f32; 3]; size.area()]),
            |(w, px): &mut (usize, Vec<[f32; 3]>), at, (r, g, b): (f32, f32, f32)| {
                px[at.y() * *w + at.x()] = [r, g, b]
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .map_err(|e| MergeError::Read {
            path: path.to_path_buf(),
            error: e.to_string(),
        })?;
    let display = image.attributes.display_window;
    let layer = &image.layer_data;
    let (pos, size) = (layer.attributes.layer_position, layer.size);
    let no_place = |what: String| MergeError::NoPlacement {
        path: path.to_path_buf(),
        what,
    };
    let whole = |v: i64| u32::try_from(v).ok();
    let place = (|| {
        if display.position != Vec2(0, 0) {
            return None;
        }
        let crop = super::crop::Crop {
            x0: whole(pos.x() as i64)?,
            y0: whole(pos.y() as i64)?,
            x1: whole(pos.x() as i64 + size.width() as i64)?,
            y1: whole(pos.y() as i64 + size.height() as i64)?,
        };
        let (w, h) = (
            whole(display.size.width() as i64)?,
            whole(display.size.height() as i64)?,
        );
        crop.check(w, h).ok().map(|crop| Placement {
            crop,
            width: w,
            height: h,
        })
    })();
    let placement = place.ok_or_else(|| {
        no_place(format!(
            "data window at {:?} of {:?} in a display window at {:?} of {:?}",
            pos, size, display.position, display.size
        ))
    })?;
    Ok((
        placement,
        PartPixels::Linear(layer.channel_data.pixels.1.clone()),
    ))
}

/// Checks that `parts` tile their full frame exactly: one format, one full size, no two
/// sharing a pixel, no pixel left out; the error names the part at fault (or the first
/// pixel no part covers). Returns the full frame's size.
pub fn check_tiling(parts: &[Part]) -> Result<(u32, u32), MergeError> {
    let first = parts.first().ok_or(MergeError::NoParts)?;
    let (w, h) = (first.placement.width, first.placement.height);
    for p in parts {
        if p.pixels.format() != first.pixels.format() {
            return Err(MergeError::MixedFormats {
                path: p.path.clone(),
                found: p.pixels.format(),
                expected: first.pixels.format(),
            });
        }
        if (p.placement.width, p.placement.height) != (w, h) {
            return Err(MergeError::FullSize {
                path: p.path.clone(),
                size: (p.placement.width, p.placement.height),
                expected: (w, h),
                first: first.path.clone(),
            });
        }
    }
    // Overlaps: sorted by their first row, each part meets only those that start above
    // its last row.
    let mut order: Vec<usize> = (0..parts.len()).collect();
    order.sort_by_key(|&i| (parts[i].placement.crop.y0, parts[i].placement.crop.x0));
    for (k, &i) in order.iter().enumerate() {
        let a = parts[i].placement.crop;
        for &j in &order[k + 1..] {
            let b = parts[j].placement.crop;
            if b.y0 >= a.y1 {
                break;
            }
            if a.overlaps(&b) {
                let (p, q) = if i < j { (j, i) } else { (i, j) };
                return Err(MergeError::Overlap {
                    path: parts[p].path.clone(),
                    crop: parts[p].placement.crop,
                    other: parts[q].path.clone(),
                    other_crop: parts[q].placement.crop,
                });
            }
        }
    }
    // No overlap: the parts cover the frame when their areas add up to it.
    let covered: u64 = parts.iter().map(|p| p.placement.crop.pixels()).sum();
    let total = w as u64 * h as u64;
    if covered < total {
        let (x, y) = first_uncovered(parts, w, h);
        return Err(MergeError::Gap {
            missing: total - covered,
            x,
            y,
            width: w,
            height: h,
        });
    }
    Ok((w, h))
}

/// The first pixel, in row-major order, that no part covers (the parts do not overlap and
/// leave some pixel uncovered).
fn first_uncovered(parts: &[Part], w: u32, h: u32) -> (u32, u32) {
    for y in 0..h {
        let mut spans: Vec<(u32, u32)> = parts
            .iter()
            .map(|p| p.placement.crop)
            .filter(|c| c.y0 <= y && y < c.y1)
            .map(|c| (c.x0, c.x1))
            .collect();
        spans.sort_unstable();
        let mut x = 0;
        for (a, b) in spans {
            if a > x {
                return (x, y);
            }
            x = x.max(b);
        }
        if x < w {
            return (x, y);
        }
    }
    (0, 0)
}

/// The full frame's pixels from parts that tile it ([`check_tiling`]): linear RGB (EXR
/// parts) or 8-bit sRGB bytes (PNG parts), row-major.
pub fn assemble(parts: &[Part]) -> Result<(u32, u32, PartPixels), MergeError> {
    let (w, h) = check_tiling(parts)?;
    let (wu, n) = (w as usize, w as usize * h as usize);
    let linear = matches!(parts[0].pixels, PartPixels::Linear(_));
    let mut out = if linear {
        PartPixels::Linear(vec![[0.0; 3]; n])
    } else {
        PartPixels::Srgb8(vec![0; n * 3])
    };
    for p in parts {
        let c = p.placement.crop;
        let cw = c.width() as usize;
        for r in 0..c.height() as usize {
            let at = (c.y0 as usize + r) * wu + c.x0 as usize;
            match (&mut out, &p.pixels) {
                (PartPixels::Linear(o), PartPixels::Linear(s)) => {
                    o[at..at + cw].copy_from_slice(&s[r * cw..(r + 1) * cw])
                }
                (PartPixels::Srgb8(o), PartPixels::Srgb8(s)) => {
                    o[at * 3..(at + cw) * 3].copy_from_slice(&s[r * cw * 3..(r + 1) * cw * 3])
                }
                // check_tiling refused mixed formats.
                _ => unreachable!("parts of one format"),
            }
        }
    }
    Ok((w, h, out))
}

/// Reads the parts at `paths` (any order), checks that they tile one frame and writes it to
/// `out` (.exr or .png, by the extension), with the bytes `penumbra render` writes for the
/// whole frame. The output is checked before the parts are read.
pub fn merge_files(paths: &[PathBuf], out: &Path) -> Result<(), MergeError> {
    super::output::check_path(out)?;
    let png_out = out
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if paths.is_empty() {
        return Err(MergeError::NoParts);
    }
    let parts = paths
        .iter()
        .map(|p| read_part(p))
        .collect::<Result<Vec<_>, _>>()?;
    if !png_out && matches!(parts[0].pixels, PartPixels::Srgb8(_)) {
        return Err(MergeError::PngToExr(out.to_path_buf()));
    }
    let (w, h, pixels) = assemble(&parts)?;
    match pixels {
        PartPixels::Linear(pixels) => {
            let frame = Frame {
                width: w,
                height: h,
                pixels,
            };
            // Exposure 0: the parts hold the values `render` encoded (times 2^0 = 1, exactly).
            frame.write(out, 0.0)?
        }
        PartPixels::Srgb8(bytes) => write_srgb8(out, w, h, bytes)?,
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn part(name: &str, crop: &str, w: u32, h: u32) -> Part {
        let crop: Crop = crop.parse().unwrap();
        Part {
            path: name.into(),
            placement: Placement {
                crop,
                width: w,
                height: h,
            },
            pixels: PartPixels::Srgb8(vec![1; crop.pixels() as usize * 3]),
        }
    }

    #[test]
    fn tilings_are_checked() {
        let ok = [
            part("b", "2,0,4,2", 4, 2),
            part("a", "0,0,2,1", 4, 2),
            part("c", "0,1,2,2", 4, 2),
        ];
        assert_eq!(check_tiling(&ok).unwrap(), (4, 2));
        let e = check_tiling(&ok[..2]).unwrap_err().to_string();
        assert!(e.contains("2 pixels") && e.contains("x = 0, y = 1"), "{e}");
        let over = [ok[0].clone(), ok[1].clone(), part("d", "1,0,3,2", 4, 2)];
        let e = check_tiling(&over).unwrap_err().to_string();
        assert!(e.starts_with("d: its crop 1,0,3,2 overlaps"), "{e}");
        let size = [ok[0].clone(), part("e", "0,0,2,2", 4, 3)];
        let e = check_tiling(&size).unwrap_err().to_string();
        assert!(
            e.starts_with("e: a part of a 4x3 frame: expected 4x2"),
            "{e}"
        );
        assert!(matches!(check_tiling(&[]), Err(MergeError::NoParts)));
    }

    #[test]
    fn parts_assemble_in_place() {
        let mut a = part("a", "0,0,1,1", 2, 1);
        a.pixels = PartPixels::Srgb8(vec![1, 2, 3]);
        let mut b = part("b", "1,0,2,1", 2, 1);
        b.pixels = PartPixels::Srgb8(vec![4, 5, 6]);
        let (w, h, px) = assemble(&[b, a]).unwrap();
        assert_eq!(
            (w, h, px),
            (2, 1, PartPixels::Srgb8(vec![1, 2, 3, 4, 5, 6]))
        );
    }
}
