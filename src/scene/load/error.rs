//! Where a scene error is: the location of a value in the scene file, the kinds of
//! error, and the text being loaded that turns byte spans into lines and table names.

use super::*;

/// A line and column in the scene file, both 1-based (the column counts characters).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Location {
    /// Line, from 1.
    pub line: usize,
    /// Column, from 1.
    pub column: usize,
}

/// What went wrong; `SceneError` adds where.
#[derive(Debug, thiserror::Error)]
pub enum ErrorKind {
    /// The scene file could not be read.
    #[error("cannot read the scene file ({0}): expected a readable TOML file")]
    Io(std::io::Error),
    /// The path names a directory or another non-file.
    #[error("not a regular file (a directory?): expected a TOML scene file")]
    NotAFile,
    /// The text is not valid TOML.
    #[error("TOML syntax error: {0} (expected a valid TOML scene file)")]
    Syntax(String),
    /// Valid TOML, but an unknown key, a wrong type or a missing key.
    #[error("{0}")]
    Schema(String),
    /// A value of the right type but out of range or inconsistent.
    #[error("{0}")]
    Invalid(String),
    /// A light was refused.
    #[error(transparent)]
    Light(LightError),
    /// A generator refused its parameters.
    #[error(transparent)]
    Generator(GeneratorError),
    /// An OBJ file referenced by a mesh was refused.
    #[error("OBJ file {}{}: {message}", .path.display(), .line.map(|l| format!(":{l}")).unwrap_or_default())]
    Obj {
        /// The OBJ path (the scene's directory joined with the path as written).
        path: PathBuf,
        /// The line in the OBJ file, where there is one.
        line: Option<usize>,
        /// What was wrong and what was expected.
        message: String,
    },
}

/// A scene file was refused. Display: `file:line:column: context: message`, where the
/// line, column and context are present when known.
#[derive(Debug)]
pub struct SceneError {
    /// The scene file, as given.
    pub file: PathBuf,
    /// Where in the scene file, when known.
    pub location: Option<Location>,
    /// The table concerned, e.g. `light 2` (1-based), `mesh 1`, `camera`, `render`.
    pub context: Option<String>,
    /// What went wrong.
    pub kind: Box<ErrorKind>,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(l) = self.location {
            write!(f, ":{}:{}", l.line, l.column)?;
        }
        write!(f, ": ")?;
        if let Some(c) = &self.context {
            write!(f, "{c}: ")?;
        }
        write!(f, "{}", self.kind)
    }
}

impl std::error::Error for SceneError {}

/// The text being loaded, for locating errors.
pub(super) struct Cx<'a> {
    pub(super) text: &'a str,
    pub(super) file: &'a Path,
}

impl Cx<'_> {
    pub(super) fn err(
        &self,
        span: Option<Range<usize>>,
        context: Option<String>,
        kind: ErrorKind,
    ) -> SceneError {
        SceneError {
            file: self.file.to_path_buf(),
            location: span.map(|s| self.location(s.start)),
            context,
            kind: Box::new(kind),
        }
    }

    pub(super) fn invalid(&self, span: Range<usize>, context: &str, message: String) -> SceneError {
        self.err(
            Some(span),
            Some(context.to_string()),
            ErrorKind::Invalid(message),
        )
    }

    pub(super) fn toml_error(&self, e: &toml::de::Error, syntax: bool) -> SceneError {
        let message = e
            .message()
            .trim()
            .lines()
            .map(str::trim)
            .collect::<Vec<_>>()
            .join(": ");
        let message = if message.starts_with("missing field") && !message.contains("expected") {
            format!("{message}: expected this key to be present (see docs/scene-format.md)")
        } else {
            message
        };
        let context = e.span().and_then(|s| self.context_at(s.start));
        let kind = if syntax {
            ErrorKind::Syntax(message)
        } else {
            ErrorKind::Schema(message)
        };
        self.err(e.span(), context, kind)
    }

    pub(super) fn location(&self, offset: usize) -> Location {
        let offset = offset.min(self.text.len());
        let before = self.text.get(..offset).unwrap_or(self.text);
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let column = before[line_start..].chars().count() + 1;
        Location { line, column }
    }

    /// The table that the text at `offset` belongs to, from the headers above it
    /// (`[[light]]` headers are counted, so the second one is `light 2`).
    pub(super) fn context_at(&self, offset: usize) -> Option<String> {
        let end = self.text[offset.min(self.text.len())..]
            .find('\n')
            .map_or(self.text.len(), |i| offset + i);
        let mut counts: HashMap<String, usize> = HashMap::new();
        let mut current = None;
        for line in self.text.get(..end)?.lines() {
            match header(line) {
                Some((true, name)) => {
                    let n = counts.entry(name.to_string()).or_insert(0);
                    *n += 1;
                    current = Some(format!("{name} {n}"));
                }
                Some((false, name)) => {
                    current = Some(match name.split_once('.') {
                        Some((head, tail)) => match counts.get(head.trim()) {
                            Some(n) => format!("{} {n}: {}", head.trim(), tail.trim()),
                            None => name.to_string(),
                        },
                        None => name.to_string(),
                    });
                }
                None => {}
            }
        }
        current
    }
}

/// A table header line: `[name]` gives `(false, name)`, `[[name]]` gives `(true, name)`.
/// Lines of multi-line arrays (`[[0, 0, 0], ...`) are not headers: a header's name is
/// a dotted key of letters, digits, `_` and `-`, followed only by a comment.
fn header(line: &str) -> Option<(bool, &str)> {
    let t = line.trim();
    let (array, rest) = match t.strip_prefix("[[") {
        Some(rest) => (true, rest),
        None => (false, t.strip_prefix('[')?),
    };
    let close = if array { "]]" } else { "]" };
    let (name, after) = rest.split_once(close)?;
    let after = after.trim_start();
    let name = name.trim();
    let key_like = !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | ' '));
    (key_like && (after.is_empty() || after.starts_with('#'))).then_some((array, name))
}
