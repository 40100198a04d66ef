//! Regions of an image: a crop rectangle ([`Crop`]), the grid of tiles a farm splits a
//! frame into ([`Crop::grid`]), and where a region's pixels sit in the full frame
//! ([`Placement`], what a region's image file records).
//!
//! A render of a crop ([`super::render_region`]) traces only the crop's pixels, and its
//! pixels are the same bit for bit as the same pixels of the full render: every sample is
//! keyed by its pixel in the full frame, the primary rays meet Embree in the packets of the
//! full render, and each receiver's shadows are its own.

use std::fmt;
use std::str::FromStr;

/// A pixel rectangle of an image: columns `x0..x1` and rows `y0..y1`, half-open, top row
/// first (pixel (0, 0) is the top left).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Crop {
    /// First column.
    pub x0: u32,
    /// First row.
    pub y0: u32,
    /// One past the last column.
    pub x1: u32,
    /// One past the last row.
    pub y1: u32,
}

/// Why a crop or a tile grid was refused; the message names what was expected.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CropError {
    /// The text is not four whole numbers `X0,Y0,X1,Y1`.
    #[error(
        "{0:?}: expected four whole numbers X0,Y0,X1,Y1 (columns X0..X1, rows Y0..Y1, half-open)"
    )]
    Syntax(String),
    /// The rectangle is empty or leaves the image.
    #[error(
        "{crop}: expected 0 <= X0 < X1 <= {width} and 0 <= Y0 < Y1 <= {height} \
         (a non-empty rectangle of the {width} x {height} image, half-open)"
    )]
    Outside {
        /// The rectangle.
        crop: Crop,
        /// The image's width.
        width: u32,
        /// The image's height.
        height: u32,
    },
    /// A tile grid's text is not `COLSxROWS`.
    #[error("{0:?}: expected a tile grid COLSxROWS of whole numbers from 1 (such as 4x4)")]
    GridSyntax(String),
    /// The grid has more tiles along a side than the image has pixels.
    #[error(
        "{cols}x{rows} tiles: expected at most {width} columns and {height} rows (one pixel \
         a tile at least, for the {width} x {height} image)"
    )]
    GridTooFine {
        /// Columns of tiles.
        cols: u32,
        /// Rows of tiles.
        rows: u32,
        /// The image's width.
        width: u32,
        /// The image's height.
        height: u32,
    },
}

impl Crop {
    /// The whole `width` x `height` image.
    pub fn full(width: u32, height: u32) -> Crop {
        Crop {
            x0: 0,
            y0: 0,
            x1: width,
            y1: height,
        }
    }

    /// Columns.
    pub fn width(&self) -> u32 {
        self.x1.saturating_sub(self.x0)
    }

    /// Rows.
    pub fn height(&self) -> u32 {
        self.y1.saturating_sub(self.y0)
    }

    /// Pixels.
    pub fn pixels(&self) -> u64 {
        self.width() as u64 * self.height() as u64
    }

    /// Whether the crop is the whole `width` x `height` image.
    pub fn is_full(&self, width: u32, height: u32) -> bool {
        *self == Crop::full(width, height)
    }

    /// The crop when it is a non-empty rectangle within a `width` x `height` image.
    pub fn check(self, width: u32, height: u32) -> Result<Crop, CropError> {
        if self.x0 < self.x1 && self.y0 < self.y1 && self.x1 <= width && self.y1 <= height {
            Ok(self)
        } else {
            Err(CropError::Outside {
                crop: self,
                width,
                height,
            })
        }
    }

    /// Whether the two rectangles share a pixel.
    pub fn overlaps(&self, o: &Crop) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    /// The `cols` x `rows` tiles of a `width` x `height` image, row by row from the top
    /// left: tile `k` is column `k % cols`, row `k / cols`, and the tiles' edges are at
    /// `i * width / cols` (rounded down), so that they cover the image exactly and differ in
    /// size by at most one pixel.
    pub fn grid(width: u32, height: u32, cols: u32, rows: u32) -> Result<Vec<Crop>, CropError> {
        if cols == 0 || rows == 0 || cols > width || rows > height {
            return Err(CropError::GridTooFine {
                cols,
                rows,
                width,
                height,
            });
        }
        let edge = |i: u32, n: u32, size: u32| (i as u64 * size as u64 / n as u64) as u32;
        let mut v = Vec::with_capacity(cols as usize * rows as usize);
        for r in 0..rows {
            for c in 0..cols {
                v.push(Crop {
                    x0: edge(c, cols, width),
                    y0: edge(r, rows, height),
                    x1: edge(c + 1, cols, width),
                    y1: edge(r + 1, rows, height),
                });
            }
        }
        Ok(v)
    }
}

impl fmt::Display for Crop {
    /// `X0,Y0,X1,Y1`, as `--crop` takes it.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{},{},{},{}", self.x0, self.y0, self.x1, self.y1)
    }
}

impl FromStr for Crop {
    type Err = CropError;

    /// `X0,Y0,X1,Y1` (spaces around the numbers allowed); the range is checked against an
    /// image by [`Crop::check`].
    fn from_str(s: &str) -> Result<Crop, CropError> {
        let n: Vec<Option<u32>> = s.split(',').map(|p| p.trim().parse().ok()).collect();
        match n.as_slice() {
            [Some(x0), Some(y0), Some(x1), Some(y1)] => Ok(Crop {
                x0: *x0,
                y0: *y0,
                x1: *x1,
                y1: *y1,
            }),
            _ => Err(CropError::Syntax(s.to_string())),
        }
    }
}

/// A tile grid, `COLSxROWS` (such as `4x4`), for [`Crop::grid`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Grid {
    /// Columns of tiles.
    pub cols: u32,
    /// Rows of tiles.
    pub rows: u32,
}

impl FromStr for Grid {
    type Err = CropError;

    fn from_str(s: &str) -> Result<Grid, CropError> {
        let bad = || CropError::GridSyntax(s.to_string());
        let (c, r) = s.split_once(['x', 'X']).ok_or_else(bad)?;
        let (cols, rows): (u32, u32) = (
            c.trim().parse().map_err(|_| bad())?,
            r.trim().parse().map_err(|_| bad())?,
        );
        if cols == 0 || rows == 0 {
            return Err(bad());
        }
        Ok(Grid { cols, rows })
    }
}

impl fmt::Display for Grid {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}x{}", self.cols, self.rows)
    }
}

/// Where a region's pixels sit: the crop within the full `width` x `height` frame. A
/// region's image file records it (EXR: the data window is the crop, the display window the
/// full frame; PNG: a `penumbra:crop` text chunk, [`Placement::png_text`]), and
/// [`super::merge`] reads it back.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Placement {
    /// The region.
    pub crop: Crop,
    /// The full frame's width.
    pub width: u32,
    /// The full frame's height.
    pub height: u32,
}

/// The keyword of the PNG text chunk that records a region's placement.
pub const PNG_KEYWORD: &str = "penumbra:crop";

impl Placement {
    /// The text of the [`PNG_KEYWORD`] chunk: `X0,Y0,X1,Y1 of WIDTHxHEIGHT`.
    pub fn png_text(&self) -> String {
        format!("{} of {}x{}", self.crop, self.width, self.height)
    }

    /// Parses [`Placement::png_text`]'s form back; None when it is not that form or the
    /// crop leaves the frame.
    pub fn from_png_text(s: &str) -> Option<Placement> {
        let (crop, size) = s.split_once(" of ")?;
        let crop: Crop = crop.parse().ok()?;
        let (w, h) = size.split_once('x')?;
        let (width, height) = (w.parse().ok()?, h.parse().ok()?);
        crop.check(width, height).ok()?;
        Some(Placement {
            crop,
            width,
            height,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crops_parse_check_and_print() {
        let c: Crop = "1, 2,30,40".parse().unwrap();
        assert_eq!(
            c,
            Crop {
                x0: 1,
                y0: 2,
                x1: 30,
                y1: 40
            }
        );
        assert_eq!(c.to_string(), "1,2,30,40");
        assert!(c.check(30, 40).is_ok());
        let e = c.check(29, 40).unwrap_err().to_string();
        assert!(e.contains("X1 <= 29") && e.contains("29 x 40"), "{e}");
        assert!(Crop::full(4, 4).check(4, 4).is_ok());
        assert!("3,3,3,4".parse::<Crop>().unwrap().check(9, 9).is_err());
        for bad in ["1,2,3", "1,2,3,4,5", "a,b,c,d", "-1,0,2,2", ""] {
            assert!(
                matches!(bad.parse::<Crop>(), Err(CropError::Syntax(_))),
                "{bad}"
            );
        }
    }

    #[test]
    fn grids_cover_the_image_exactly() {
        for (w, h, c, r) in [(640, 480, 4, 4), (7, 5, 3, 2), (1, 1, 1, 1), (10, 3, 10, 3)] {
            let g = Crop::grid(w, h, c, r).unwrap();
            assert_eq!(g.len(), (c * r) as usize);
            assert_eq!(g.iter().map(Crop::pixels).sum::<u64>(), w as u64 * h as u64);
            for (i, a) in g.iter().enumerate() {
                assert!(a.check(w, h).is_ok(), "{a}");
                assert!(g[i + 1..].iter().all(|b| !a.overlaps(b)), "{a}");
            }
        }
        assert!(Crop::grid(3, 3, 4, 1).is_err());
        assert_eq!("4x2".parse::<Grid>().unwrap(), Grid { cols: 4, rows: 2 });
        for bad in ["4", "0x2", "4x", "ax3"] {
            assert!(bad.parse::<Grid>().is_err(), "{bad}");
        }
    }

    #[test]
    fn placements_round_trip_through_png_text() {
        let p = Placement {
            crop: "16,0,32,24".parse().unwrap(),
            width: 64,
            height: 48,
        };
        assert_eq!(p.png_text(), "16,0,32,24 of 64x48");
        assert_eq!(Placement::from_png_text(&p.png_text()), Some(p));
        assert_eq!(Placement::from_png_text("16,0,65,24 of 64x48"), None);
        assert_eq!(Placement::from_png_text("garbage"), None);
    }
}
