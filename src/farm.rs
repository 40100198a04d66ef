//! Frames and tiles on a render farm: an [Open Job Description](https://github.com/OpenJobDescription/openjd-specifications)
//! job template (`penumbra farm-template`) that renders a sequence of scene files, each frame
//! split into a grid of tiles, and merges each frame's tiles.
//!
//! A sequence is a list of scene files, one a frame (`shot.0001.toml`, `shot.0002.toml`,
//! ...), all of one image size; a frame is named by its file's stem (`shot.0001`), and its
//! image is `OUT_DIR/STEM.png` (or `.exr`). The job has two steps:
//!
//! - `Render`, whose parameter space is frame x tile: the task parameters `Frame` (the
//!   stem) and `Scene` (the file), associated, times `Tile` (its number, row by row from the
//!   top left) and `Crop` (its rectangle, [`Crop::grid`]), associated. Each task runs
//!   `penumbra render SCENE --crop X0,Y0,X1,Y1 -o PARTS_DIR/STEM.tileN.exr`: linear EXR
//!   parts, whatever the final format.
//! - `Merge`, which depends on `Render`: one task a frame, `penumbra merge -o
//!   OUT_DIR/STEM.EXT PARTS_DIR/STEM.tile0.exr ...`, which gives the bytes of the frame
//!   rendered on one machine ([`crate::render::merge`]).
//!
//! The job parameters `Penumbra` (the binary; default: the one that wrote the template),
//! `PartsDir` and `OutDir` (default: as given, relative to the template's folder, as OpenJD
//! requires of a PATH parameter's default) can be changed at submission
//! (`openjd run job.yaml -p OutDir=/shared/frames`); a job environment creates both folders
//! (`mkdir -p`) when a worker's session starts. The scene paths are written absolute: they
//! must name the same files on the workers (shared storage, or the farm's path mapping).

use std::path::{Path, PathBuf};

use crate::render::crop::{Crop, CropError, Grid};

/// OpenJD's template version this writes.
pub const SPECIFICATION: &str = "jobtemplate-2023-09";

/// One frame of a sequence: its scene file and its image size.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FrameScene {
    /// The scene file (absolute, as the workers will see it).
    pub scene: PathBuf,
    /// The image's width, after any override.
    pub width: u32,
    /// The image's height.
    pub height: u32,
}

/// What a job renders and where it writes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct JobOptions {
    /// The frames, in order.
    pub frames: Vec<FrameScene>,
    /// Tiles per frame.
    pub grid: Grid,
    /// The `penumbra` binary the workers run (the default of the `Penumbra` parameter).
    pub penumbra: PathBuf,
    /// Where the tiles go (the default of `PartsDir`), relative to the template's folder
    /// (OpenJD joins a PATH parameter's default to it; see [`relative_to`]).
    pub parts_dir: PathBuf,
    /// Where the frames go (the default of `OutDir`), relative to the template's folder.
    pub out_dir: PathBuf,
    /// The frames' format: `png` or `exr`.
    pub format: String,
    /// More arguments of every `penumbra render` task (`--shadows sampled`, `--spp 4`, ...),
    /// after the scene, the crop and the output; none of [`RESERVED_ARGS`].
    pub render_args: Vec<String>,
    /// `--width` and `--height` of every task, where given (the frames' sizes in
    /// [`FrameScene`] are the sizes after them).
    pub size: (Option<u32>, Option<u32>),
}

/// Why a job template could not be written; each names the scene or value at fault.
#[derive(Debug, thiserror::Error)]
pub enum FarmError {
    /// No scene was given.
    #[error("no scenes: expected the scene files of the sequence, one a frame")]
    NoScenes,
    /// Two scenes have one stem, so their images would have one name.
    #[error(
        "{}: its frame name {stem:?} is also that of {}: expected scene files with \
         different names (the frame's images are named after them)",
        .path.display(), .other.display()
    )]
    SameName {
        /// The scene.
        path: PathBuf,
        /// Its stem.
        stem: String,
        /// The earlier scene of that stem.
        other: PathBuf,
    },
    /// A scene's image size differs from the first's: the tiles would differ.
    #[error(
        "{}: a {}x{} image: expected {}x{}, the size of {} (one tile grid serves the whole \
         sequence; give --width and --height to render them all at one size)",
        .path.display(), .size.0, .size.1, .expected.0, .expected.1, .first.display()
    )]
    Size {
        /// The scene.
        path: PathBuf,
        /// Its size.
        size: (u32, u32),
        /// The first scene's.
        expected: (u32, u32),
        /// The first scene.
        first: PathBuf,
    },
    /// A path that is not UTF-8 cannot be written into the template.
    #[error("{}: expected a path in UTF-8 (the job template is text)", .0.display())]
    NotUtf8(PathBuf),
    /// An unknown output format.
    #[error("--format {0:?}: expected png or exr")]
    Format(String),
    /// A render argument that the job sets itself.
    #[error(
        "{0:?} after --: expected render flags other than --crop, -o/--output, -q/--quiet and \
         --width/--height (the job sets the crop, the output and --quiet; give the size to \
         farm-template itself)"
    )]
    Reserved(String),
    /// The tile grid does not fit the image.
    #[error("--tiles: {0}")]
    Grid(#[from] CropError),
}

/// The `penumbra render` flags a job sets itself, refused among [`JobOptions::render_args`]
/// (the size changes the tiles, so it is given to the template and passed on by it).
pub const RESERVED_ARGS: [&str; 7] = [
    "--crop", "-o", "--output", "--quiet", "-q", "--width", "--height",
];

/// The first of `args` that [`RESERVED_ARGS`] holds (also as `--flag=value`).
fn reserved(args: &[String]) -> Option<&String> {
    args.iter()
        .find(|a| RESERVED_ARGS.contains(&a.split('=').next().unwrap_or(a)))
}

/// The name of the frame of `scene`: its file's stem (`shot.0001` for `shot.0001.toml`).
pub fn frame_name(scene: &Path) -> Result<String, FarmError> {
    let stem = scene
        .file_stem()
        .ok_or_else(|| FarmError::NotUtf8(scene.to_path_buf()))?;
    stem.to_str()
        .map(str::to_string)
        .ok_or_else(|| FarmError::NotUtf8(scene.to_path_buf()))
}

/// The frames' names ([`frame_name`]), refused where two are the same.
pub fn frame_names(frames: &[FrameScene]) -> Result<Vec<String>, FarmError> {
    let mut names: Vec<String> = Vec::with_capacity(frames.len());
    for f in frames {
        let n = frame_name(&f.scene)?;
        if let Some(j) = names.iter().position(|m| *m == n) {
            return Err(FarmError::SameName {
                path: f.scene.clone(),
                stem: n,
                other: frames[j].scene.clone(),
            });
        }
        names.push(n);
    }
    Ok(names)
}

/// The tiles of every frame of `frames` (one size, refused otherwise) in a `grid`.
pub fn tiles(frames: &[FrameScene], grid: Grid) -> Result<Vec<Crop>, FarmError> {
    let first = frames.first().ok_or(FarmError::NoScenes)?;
    for f in frames {
        if (f.width, f.height) != (first.width, first.height) {
            return Err(FarmError::Size {
                path: f.scene.clone(),
                size: (f.width, f.height),
                expected: (first.width, first.height),
                first: first.scene.clone(),
            });
        }
    }
    Ok(Crop::grid(first.width, first.height, grid.cols, grid.rows)?)
}

/// `path` relative to the folder `base` (both absolute), lexically: `.` and `..` are
/// resolved as written and symbolic links are not followed. OpenJD requires the default of
/// a PATH parameter to be relative, and joins it to the job template's folder.
pub fn relative_to(path: &Path, base: &Path) -> PathBuf {
    use std::path::Component;
    fn norm(p: &Path) -> Vec<Component<'_>> {
        let mut v: Vec<Component> = Vec::new();
        for c in p.components() {
            match c {
                Component::CurDir => {}
                Component::ParentDir if matches!(v.last(), Some(Component::Normal(_))) => {
                    v.pop();
                }
                c => v.push(c),
            }
        }
        v
    }
    let (p, b) = (norm(path), norm(base));
    let common = p.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let mut r = PathBuf::new();
    for _ in common..b.len() {
        r.push("..");
    }
    for c in &p[common..] {
        r.push(c.as_os_str());
    }
    if r.as_os_str().is_empty() {
        r.push(".");
    }
    r
}

/// A YAML double-quoted scalar (JSON's string syntax, which YAML reads the same).
fn q(s: &str) -> String {
    let mut o = String::with_capacity(s.len() + 2);
    o.push('"');
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            '\n' => o.push_str("\\n"),
            '\t' => o.push_str("\\t"),
            c if (c as u32) < 0x20 || c == '\u{7f}' => o.push_str(&format!("\\u{:04x}", c as u32)),
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

fn utf8(p: &Path) -> Result<&str, FarmError> {
    p.to_str()
        .ok_or_else(|| FarmError::NotUtf8(p.to_path_buf()))
}

/// A YAML flow list of quoted strings.
fn list<S: AsRef<str>>(v: &[S]) -> String {
    let items: Vec<String> = v.iter().map(|s| q(s.as_ref())).collect();
    format!("[{}]", items.join(", "))
}

/// The name of tile `k`'s part of frame `frame` in the parts folder.
pub fn part_name(frame: &str, k: usize) -> String {
    format!("{frame}.tile{k}.exr")
}

/// The OpenJD job template (YAML, [`SPECIFICATION`]) of `opts`: the two steps of the
/// module's description.
pub fn openjd_template(opts: &JobOptions) -> Result<String, FarmError> {
    if !matches!(opts.format.as_str(), "png" | "exr") {
        return Err(FarmError::Format(opts.format.clone()));
    }
    if let Some(a) = reserved(&opts.render_args) {
        return Err(FarmError::Reserved(a.clone()));
    }
    let names = frame_names(&opts.frames)?;
    let crops = tiles(&opts.frames, opts.grid)?;
    let scenes = opts
        .frames
        .iter()
        .map(|f| utf8(&f.scene).map(str::to_string))
        .collect::<Result<Vec<_>, _>>()?;
    let (w, h) = (opts.frames[0].width, opts.frames[0].height);
    let name = format!(
        "penumbra: {} frame{} of {w}x{h} in {} tiles",
        names.len(),
        if names.len() == 1 { "" } else { "s" },
        opts.grid
    );
    let mut y = Yaml(String::new());
    template_head(&mut y, &name, opts)?;
    let space = RenderSpace {
        names: &names,
        scenes: &scenes,
        tiles: (0..crops.len()).map(|k| k.to_string()).collect(),
        crops: crops.iter().map(Crop::to_string).collect(),
    };
    template_steps(
        &mut y,
        &space,
        &render_args(opts),
        &merge_args(opts, crops.len()),
    );
    Ok(y.0)
}

/// A YAML document written line by line.
struct Yaml(String);

impl Yaml {
    fn line(&mut self, s: &str) {
        self.0.push_str(s);
        self.0.push('\n');
    }
}

/// The task parameters of the Render step: frames with their scenes, tiles with their crops.
struct RenderSpace<'a> {
    names: &'a [String],
    scenes: &'a [String],
    tiles: Vec<String>,
    crops: Vec<String>,
}

/// The Render step's command line after the binary: one tile of one frame into the parts
/// folder, with the user's render flags.
fn render_args(opts: &JobOptions) -> Vec<String> {
    let mut args = vec![
        "render".to_string(),
        "{{Task.Param.Scene}}".to_string(),
        "--crop".to_string(),
        "{{Task.Param.Crop}}".to_string(),
        "--quiet".to_string(),
        "-o".to_string(),
        "{{Param.PartsDir}}/{{Task.Param.Frame}}.tile{{Task.Param.Tile}}.exr".to_string(),
    ];
    args.extend(opts.render_args.iter().cloned());
    for (flag, v) in [("--width", opts.size.0), ("--height", opts.size.1)] {
        if let Some(v) = v {
            args.extend([flag.to_string(), v.to_string()]);
        }
    }
    args
}

/// The Merge step's command line after the binary: a frame from its `tiles` parts.
fn merge_args(opts: &JobOptions, tiles: usize) -> Vec<String> {
    let mut args = vec![
        "merge".to_string(),
        "-o".to_string(),
        format!(
            "{{{{Param.OutDir}}}}/{{{{Task.Param.Frame}}}}.{}",
            opts.format
        ),
    ];
    for k in 0..tiles {
        args.push(format!(
            "{{{{Param.PartsDir}}}}/{}",
            part_name("{{Task.Param.Frame}}", k)
        ));
    }
    args
}

/// The template's version, name, job parameters (the binary, the two folders) and the job
/// environment that creates the folders.
fn template_head(y: &mut Yaml, name: &str, opts: &JobOptions) -> Result<(), FarmError> {
    y.line(&format!("specificationVersion: {SPECIFICATION}"));
    y.line(&format!("name: {}", q(name)));
    y.line("parameterDefinitions:");
    y.line("- name: Penumbra");
    y.line("  type: STRING");
    y.line("  description: \"The penumbra binary the workers run.\"");
    y.line(&format!("  default: {}", q(utf8(&opts.penumbra)?)));
    for (param, dir, what) in [
        (
            "PartsDir",
            &opts.parts_dir,
            "The folder of the tiles (EXR parts).",
        ),
        ("OutDir", &opts.out_dir, "The folder of the merged frames."),
    ] {
        y.line(&format!("- name: {param}"));
        y.line("  type: PATH");
        y.line("  objectType: DIRECTORY");
        y.line("  dataFlow: OUT");
        y.line(&format!("  description: {}", q(what)));
        y.line(&format!("  default: {}", q(utf8(dir)?)));
    }
    y.line("jobEnvironments:");
    y.line("- name: Folders");
    y.line("  description: \"Creates the parts and output folders.\"");
    y.line("  script:");
    y.line("    actions:");
    y.line("      onEnter:");
    y.line("        command: mkdir");
    y.line("        args: [\"-p\", \"{{Param.PartsDir}}\", \"{{Param.OutDir}}\"]");
    Ok(())
}

/// The two steps: Render over (frame, scene) x (tile, crop), and Merge per frame after it.
fn template_steps(y: &mut Yaml, space: &RenderSpace, render: &[String], merge: &[String]) {
    y.line("steps:");
    y.line("- name: Render");
    y.line("  description: \"One tile of one frame: penumbra render --crop.\"");
    y.line("  parameterSpace:");
    y.line("    taskParameterDefinitions:");
    y.line("    - name: Frame");
    y.line("      type: STRING");
    y.line(&format!("      range: {}", list(space.names)));
    y.line("    - name: Scene");
    y.line("      type: PATH");
    y.line(&format!("      range: {}", list(space.scenes)));
    y.line("    - name: Tile");
    y.line("      type: INT");
    y.line(&format!("      range: [{}]", space.tiles.join(", ")));
    y.line("    - name: Crop");
    y.line("      type: STRING");
    y.line(&format!("      range: {}", list(&space.crops)));
    y.line("    combination: \"(Frame, Scene) * (Tile, Crop)\"");
    y.line("  script:");
    y.line("    actions:");
    y.line("      onRun:");
    y.line("        command: \"{{Param.Penumbra}}\"");
    y.line(&format!("        args: {}", list(render)));
    y.line("- name: Merge");
    y.line("  description: \"A frame from its tiles: penumbra merge.\"");
    y.line("  dependencies:");
    y.line("  - dependsOn: Render");
    y.line("  parameterSpace:");
    y.line("    taskParameterDefinitions:");
    y.line("    - name: Frame");
    y.line("      type: STRING");
    y.line(&format!("      range: {}", list(space.names)));
    y.line("  script:");
    y.line("    actions:");
    y.line("      onRun:");
    y.line("        command: \"{{Param.Penumbra}}\"");
    y.line(&format!("        args: {}", list(merge)));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(p: &str, w: u32, h: u32) -> FrameScene {
        FrameScene {
            scene: p.into(),
            width: w,
            height: h,
        }
    }

    fn opts(frames: Vec<FrameScene>) -> JobOptions {
        JobOptions {
            frames,
            grid: Grid { cols: 2, rows: 2 },
            penumbra: "/bin/penumbra".into(),
            parts_dir: "/tmp/parts".into(),
            out_dir: "/tmp/out".into(),
            format: "png".into(),
            render_args: vec!["--spp".into(), "4".into()],
            size: (Some(8), None),
        }
    }

    #[test]
    fn the_template_lists_frames_tiles_and_the_merge() {
        let t = openjd_template(&opts(vec![
            frame("/s/shot.0001.toml", 8, 6),
            frame("/s/shot.0002.toml", 8, 6),
        ]))
        .unwrap();
        assert!(
            t.starts_with("specificationVersion: jobtemplate-2023-09\n"),
            "{t}"
        );
        assert!(t.contains("range: [\"shot.0001\", \"shot.0002\"]"), "{t}");
        assert!(t.contains("range: [\"0,0,4,3\", \"4,0,8,3\", \"0,3,4,6\", \"4,3,8,6\"]"));
        assert!(t.contains("\"--crop\", \"{{Task.Param.Crop}}\""), "{t}");
        assert!(t.contains("\"--spp\", \"4\", \"--width\", \"8\"]"), "{t}");
        assert!(
            t.contains("\"{{Param.OutDir}}/{{Task.Param.Frame}}.png\""),
            "{t}"
        );
        assert!(t.contains("\"{{Param.PartsDir}}/{{Task.Param.Frame}}.tile3.exr\"]"));
        assert!(t.contains("- dependsOn: Render"));
    }

    #[test]
    fn paths_are_made_relative_to_the_template() {
        let r = |p: &str, b: &str| relative_to(Path::new(p), Path::new(b));
        assert_eq!(r("/a/b/parts", "/a/b"), PathBuf::from("parts"));
        assert_eq!(r("/a/x/./y", "/a/b/c"), PathBuf::from("../../x/y"));
        assert_eq!(r("/a/b/../c", "/a"), PathBuf::from("c"));
        assert_eq!(r("/a", "/a"), PathBuf::from("."));
    }

    #[test]
    fn bad_sequences_are_refused_by_name() {
        let e = openjd_template(&opts(vec![
            frame("/a/shot.toml", 8, 6),
            frame("/b/shot.toml", 8, 6),
        ]))
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("/b/shot.toml: its frame name \"shot\""),
            "{e}"
        );
        let e = openjd_template(&opts(vec![
            frame("/a/1.toml", 8, 6),
            frame("/a/2.toml", 8, 7),
        ]))
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("/a/2.toml: a 8x7 image: expected 8x6"), "{e}");
        let mut o = opts(vec![frame("/a/1.toml", 1, 6)]);
        assert!(openjd_template(&o)
            .unwrap_err()
            .to_string()
            .contains("--tiles"));
        o.render_args = vec!["--output=x.png".into()];
        let e = openjd_template(&o).unwrap_err().to_string();
        assert!(e.starts_with("\"--output=x.png\" after --"), "{e}");
        o.render_args.clear();
        o.format = "tif".into();
        assert!(openjd_template(&o)
            .unwrap_err()
            .to_string()
            .contains("--format"));
        assert!(matches!(
            openjd_template(&opts(vec![])),
            Err(FarmError::NoScenes)
        ));
    }

    #[test]
    fn strings_are_quoted_for_yaml() {
        assert_eq!(q("a \"b\" \\ c\n"), "\"a \\\"b\\\" \\\\ c\\n\"");
    }
}
