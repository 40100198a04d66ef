//! Frames split over machines: a crop renders the same pixels as the whole frame, whatever
//! the thread count and the tiling, from its own receivers only; `penumbra merge`
//! assembles the crops into the bytes of the frame rendered whole; refusals name the flag
//! or the part at fault. (The OpenJD and Dask farms built on these are tested in
//! python/tests.)

mod common;

use common::cli::{out_dir, refused, s, succeeds};
use penumbra::render::{self, Crop, Frame, Limits};
use penumbra::scene::{Sampling, Scene};
use penumbra::shadows::{Method, Selection, SelectionOptions};

fn methods(sc: &Scene) -> Vec<(&'static str, Method)> {
    vec![
        (
            "analytic",
            Method::Analytic {
                selection: Selection::Rob,
                opts: SelectionOptions::for_camera(sc, true, 50),
            },
        ),
        (
            "sampled",
            Method::Sampled {
                samples: 4,
                sampling: Sampling::Stratified,
            },
        ),
        ("none", Method::None),
    ]
}

/// Three collinear tube lights in a row (one clipper serves the row) over a box and a
/// glossy floor.
fn row_of_lights(w: u32, h: u32) -> Scene {
    let mut text =
        format!("[camera]\neye = [4, -5, 3]\nlook_at = [0, 0, 0.4]\nwidth = {w}\nheight = {h}\n");
    for x in [-2.0, -0.6, 0.8] {
        text += &format!(
            "[[light]]\na = [{x}, 0.3, 2]\nb = [{}, 0.3, 2]\nintensity = 2\nemission = \"tube\"\n",
            x + 1.2
        );
    }
    text += "[[mesh]]\ngenerator = \"plane\"\nparams = { size = [8, 8] }\n\
             material = { albedo = [0.6, 0.6, 0.6], specular = [0.3, 0.3, 0.3], shininess = 40 }\n\
             [[mesh]]\ngenerator = \"box\"\nparams = { min = [-0.5, -0.4, 0], max = [0.5, 0.4, 0.9] }\n";
    penumbra::scene::load::load_str(
        &text,
        std::path::Path::new("."),
        std::path::Path::new("mem/row.toml"),
    )
    .unwrap()
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

/// The pixels of `crop` cut from the whole frame `full`.
fn cut(full: &Frame, c: Crop) -> Vec<[u32; 3]> {
    let mut v = Vec::new();
    for y in c.y0..c.y1 {
        for x in c.x0..c.x1 {
            v.push(full.pixels[(y * full.width + x) as usize].map(f32::to_bits));
        }
    }
    v
}

fn bits(f: &Frame) -> Vec<[u32; 3]> {
    f.pixels.iter().map(|p| p.map(f32::to_bits)).collect()
}

/// Crops of odd sizes and places (a pixel, a column, a row, blocks off the packet grid, the
/// whole frame) equal the same pixels of the whole render bit for bit, in every shadow
/// mode, with a regular (spp 4) and a jittered (spp 3) subpixel pattern, on 1 and 3
/// threads and in tiles of a few samples; and the tiles of a grid trace, between them,
/// exactly the receivers of the whole render.
#[test]
fn crops_are_the_same_pixels_as_the_whole_frame() {
    for (name, w, h) in [
        ("teapot-grid.toml", 61, 37),
        ("airplane-blocks.toml", 53, 29),
        ("glossy-tubes.toml", 47, 31),
        ("sample-b.toml", 40, 30),
        ("a row of lights", 45, 33),
    ] {
        let sc = match name {
            "a row of lights" => row_of_lights(w, h),
            _ => common::shipped(name, w, h),
        };
        let crops = [
            Crop::full(w, h),
            Crop {
                x0: 0,
                y0: 0,
                x1: 1,
                y1: 1,
            },
            Crop {
                x0: w - 1,
                y0: h - 1,
                x1: w,
                y1: h,
            },
            Crop {
                x0: 17,
                y0: 3,
                x1: 18,
                y1: h,
            },
            Crop {
                x0: 0,
                y0: 11,
                x1: w,
                y1: 12,
            },
            Crop {
                x0: 5,
                y0: 7,
                x1: 39,
                y1: 26,
            },
            Crop {
                x0: 13,
                y0: 0,
                x1: w,
                y1: 9,
            },
        ];
        for (mname, m) in methods(&sc) {
            for spp in [4, 3] {
                let whole = in_pool(2, || render::render(&sc, &m, spp, &|_| {}).unwrap());
                if name == "a row of lights" && mname == "analytic" {
                    let shared = whole.1.shadows.builds.iter().flatten();
                    assert!(shared.filter(|b| b.shared_with.is_some()).count() >= 1);
                }
                for (k, &c) in crops.iter().enumerate() {
                    let threads = 1 + 2 * (k % 2);
                    let limits = Limits {
                        tile_samples: (k % 3 == 2).then_some(37),
                        ..Default::default()
                    };
                    let (part, report) = in_pool(threads, || {
                        render::render_region(&sc, &m, spp, &limits, c, &|_, _, _| {}).unwrap()
                    });
                    assert_eq!((part.width, part.height), (c.width(), c.height()));
                    assert!(
                        bits(&part) == cut(&whole.0, c),
                        "{name} {mname} spp {spp} crop {c} on {threads} threads"
                    );
                    assert!(report.receivers as u64 <= c.pixels() * spp as u64);
                    assert_eq!(report.pixels as u64, c.pixels());
                }
                if mname == "analytic" {
                    let tiles = Crop::grid(w, h, 3, 2).unwrap();
                    let receivers: usize = tiles
                        .iter()
                        .map(|&c| {
                            render::render_region(
                                &sc,
                                &m,
                                spp,
                                &Limits::default(),
                                c,
                                &|_, _, _| {},
                            )
                            .unwrap()
                            .1
                            .receivers
                        })
                        .sum();
                    assert_eq!(receivers, whole.1.receivers, "{name} spp {spp}");
                }
            }
        }
    }
}

/// A crop outside the image or empty is refused by the library before any work.
#[test]
fn crops_outside_the_image_are_refused() {
    let sc = common::shipped("sample-b.toml", 20, 10);
    for c in [
        Crop {
            x0: 0,
            y0: 0,
            x1: 21,
            y1: 10,
        },
        Crop {
            x0: 3,
            y0: 0,
            x1: 3,
            y1: 10,
        },
        Crop {
            x0: 0,
            y0: 5,
            x1: 20,
            y1: 11,
        },
    ] {
        let e = render::render_region(&sc, &Method::None, 1, &Limits::default(), c, &|_, _, _| {})
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&c.to_string()) && e.contains("X1 <= 20") && e.contains("Y1 <= 10"),
            "{e}"
        );
    }
}

const SCENE: &str = "scenes/teapot-grid.toml";

/// `render --crop` over a grid of tiles, then `merge` in shuffled order, gives the bytes of
/// the whole render: EXR from EXR parts, PNG from PNG parts and PNG from EXR parts, with an
/// exposure and jittered samples.
#[test]
fn merged_parts_are_the_bytes_of_the_whole_render() {
    let d = out_dir("farm-merge");
    let common = [
        "--width",
        "45",
        "--height",
        "26",
        "--spp",
        "3",
        "--exposure",
        "0.5",
        "--quiet",
    ];
    let full = |ext: &str| {
        let out = d.join(format!("full.{ext}"));
        let mut a = vec!["render", SCENE, "-o", s(&out)];
        a.extend(common);
        succeeds(&a);
        std::fs::read(out).unwrap()
    };
    let (full_exr, full_png) = (full("exr"), full("png"));
    let tiles = succeeds(&[
        "tiles", SCENE, "--width", "45", "--height", "26", "--tiles", "3x2",
    ])
    .0;
    let crops: Vec<&str> = tiles.lines().collect();
    assert_eq!(crops.len(), 6, "{tiles}");
    let mut parts = Vec::new();
    for (k, c) in crops.iter().enumerate() {
        for ext in ["exr", "png"] {
            let out = d.join(format!("part{k}.{ext}"));
            let threads = (1 + k % 2).to_string();
            let mut a = vec![
                "render",
                SCENE,
                "--crop",
                c,
                "--threads",
                &threads,
                "-o",
                s(&out),
            ];
            a.extend(common);
            succeeds(&a);
            parts.push(out);
        }
    }
    // Shuffled: last first.
    parts.reverse();
    let of = |ext: &str| -> Vec<&str> {
        parts
            .iter()
            .filter(|p| p.extension().unwrap() == ext)
            .map(|p| s(p))
            .collect()
    };
    for (parts_ext, out_ext, want) in [
        ("exr", "exr", &full_exr),
        ("png", "png", &full_png),
        ("exr", "png", &full_png),
    ] {
        let out = d.join(format!("merged-{parts_ext}.{out_ext}"));
        let mut a = vec!["merge", "-o", s(&out)];
        a.extend(of(parts_ext));
        succeeds(&a);
        assert!(
            std::fs::read(&out).unwrap() == *want,
            "{parts_ext} parts to {out_ext}"
        );
    }
    // The EXR header itself says where the part sits (read here byte by byte, not by the
    // crate that wrote it): dataWindow is the crop (inclusive corners), displayWindow the
    // frame.
    let exr = std::fs::read(d.join("part4.exr")).unwrap();
    let c: Crop = crops[4].parse().unwrap();
    let (x1, y1) = (c.x1 as i32 - 1, c.y1 as i32 - 1);
    assert_eq!(
        exr_box(&exr, "dataWindow"),
        Some([c.x0 as i32, c.y0 as i32, x1, y1])
    );
    assert_eq!(exr_box(&exr, "displayWindow"), Some([0, 0, 44, 25]));
    // A part read back knows its place: the EXR's data window, the PNG's text chunk.
    for ext in ["exr", "png"] {
        let p = render::merge::read_part(&d.join(format!("part4.{ext}"))).unwrap();
        assert_eq!(p.placement.crop.to_string(), crops[4]);
        assert_eq!((p.placement.width, p.placement.height), (45, 26));
    }
}

/// The box2i attribute `name` of an OpenEXR header (xMin, yMin, xMax, yMax, inclusive):
/// after the magic number and version, attributes are `name\0type\0` and a little-endian
/// i32 size, then the value; an empty name ends the header.
fn exr_box(file: &[u8], name: &str) -> Option<[i32; 4]> {
    let mut at = 8;
    let cstr = |at: &mut usize| -> Option<&[u8]> {
        let end = *at + file[*at..].iter().position(|&b| b == 0)?;
        let s = &file[*at..end];
        *at = end + 1;
        Some(s)
    };
    loop {
        let n = cstr(&mut at)?;
        if n.is_empty() {
            return None;
        }
        let ty = cstr(&mut at)?;
        let size = i32::from_le_bytes(file[at..at + 4].try_into().ok()?) as usize;
        at += 4;
        if n == name.as_bytes() && ty == b"box2i" {
            let v =
                |k: usize| i32::from_le_bytes(file[at + 4 * k..at + 4 * k + 4].try_into().unwrap());
            return Some([v(0), v(1), v(2), v(3)]);
        }
        at += size;
    }
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

/// The refusals of `--crop` and `merge`: exit 2, naming the flag or the part and what was
/// expected.
#[test]
fn bad_crops_and_parts_are_refused_by_name() {
    let d = out_dir("farm-refusals");
    let out = d.join("x.png");
    // `render SCENE` at 20x10, quietly, with `more` arguments.
    let small = |more: &[&str]| -> Vec<String> {
        let mut a: Vec<String> = [
            "render", SCENE, "--width", "20", "--height", "10", "--quiet",
        ]
        .map(String::from)
        .to_vec();
        a.extend(more.iter().map(|m| m.to_string()));
        a
    };
    let render_crop = |crop: &str, needles: &[&str]| {
        refused(&strs(&small(&["--crop", crop, "-o", s(&out)])), needles);
    };
    render_crop("0,0,21,5", &["--crop 0,0,21,5", "X1 <= 20", "Y1 <= 10"]);
    render_crop("4,4,4,8", &["--crop 4,4,4,8", "non-empty"]);
    render_crop("1,2,3", &["--crop", "X0,Y0,X1,Y1"]);
    refused(
        &["tiles", SCENE, "--width", "3", "--tiles", "4x1"],
        &["--tiles 4x1", "at most 3 columns"],
    );
    // Parts: two tiles of a 2x1 grid, in both formats, and a tile of another size.
    let part = |name: &str, crop: &str, w: &str| {
        let p = d.join(name);
        succeeds(&[
            "render",
            SCENE,
            "--width",
            w,
            "--height",
            "10",
            "--quiet",
            "--crop",
            crop,
            "-o",
            s(&p),
        ]);
        p
    };
    let left = part("left.exr", "0,0,10,10", "20");
    let right = part("right.exr", "10,0,20,10", "20");
    let left_png = part("left.png", "0,0,10,10", "20");
    let wide = part("wide.exr", "10,0,20,10", "24");
    let over = part("over.exr", "5,0,20,10", "20");
    let m = d.join("m.exr");
    refused(
        &["merge", "-o", s(&m), s(&left)],
        &["100 pixels of the 20x10 frame uncovered", "x = 10, y = 0"],
    );
    refused(
        &["merge", "-o", s(&m), s(&left), s(&over)],
        &[
            s(&over),
            "crop 5,0,20,10 overlaps the crop 0,0,10,10",
            s(&left),
        ],
    );
    refused(
        &["merge", "-o", s(&m), s(&left), s(&wide)],
        &[s(&wide), "24x10 frame: expected 20x10"],
    );
    refused(
        &["merge", "-o", s(&m), s(&left), s(&left_png)],
        &[s(&left_png), "PNG part among EXR parts"],
    );
    refused(
        &["merge", "-o", s(&m), s(&left_png)],
        &[s(&m), "PNG parts cannot make an EXR"],
    );
    // An image that is not a part, and a file that is not an image.
    let whole = d.join("whole.png");
    succeeds(&strs(&small(&["-o", s(&whole)])));
    refused(
        &["merge", "-o", s(&m), s(&whole), s(&right)],
        &[
            s(&whole),
            "no \"penumbra:crop\" text chunk",
            "render --crop",
        ],
    );
    let junk = d.join("junk.exr");
    std::fs::write(&junk, "not an image").unwrap();
    refused(
        &["merge", "-o", s(&m), s(&junk)],
        &[s(&junk), "neither a PNG nor an EXR"],
    );
    assert!(!m.exists());
}
