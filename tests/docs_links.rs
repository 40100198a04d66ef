//! The documentation's relative links: every `[text](target)` in README.md and docs/*.md
//! that is not a URL must name a file of the repository, and an anchor (`#section`) must
//! name a heading of that file, as GitHub derives it. Moving a section or a file then fails
//! here instead of leaving a dead link for the reader.

use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The markdown files checked: the README and everything under docs/.
fn documents() -> Vec<PathBuf> {
    let mut files = vec![repo().join("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(repo().join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    files.extend(docs);
    files
}

/// The lines of `text` outside fenced code blocks (links and headings in code are text).
fn prose(text: &str) -> Vec<(usize, &str)> {
    let mut fenced = false;
    let mut lines = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        } else if !fenced {
            lines.push((i + 1, line));
        }
    }
    lines
}

/// GitHub's anchor for a heading: lower case, letters, digits, `-` and `_` kept, spaces
/// made `-`, everything else dropped; a repeated anchor gets `-1`, `-2`, ...
fn anchors(text: &str) -> Vec<String> {
    let mut seen: Vec<String> = Vec::new();
    for (_, line) in prose(text) {
        let Some(title) = line.strip_prefix('#') else {
            continue;
        };
        let title = title.trim_start_matches('#');
        if !title.starts_with(' ') {
            continue;
        }
        let base: String = title
            .trim()
            .to_lowercase()
            .chars()
            .filter_map(|c| match c {
                ' ' => Some('-'),
                c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
                _ => None,
            })
            .collect();
        let repeats = seen.iter().filter(|a| strip_suffix(a) == base).count();
        seen.push(if repeats == 0 {
            base
        } else {
            format!("{base}-{repeats}")
        });
    }
    seen
}

/// An anchor less the `-N` that GitHub adds to a repeated heading (only for counting).
fn strip_suffix(anchor: &str) -> &str {
    match anchor.rsplit_once('-') {
        Some((base, n)) if !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()) => base,
        _ => anchor,
    }
}

/// The targets of the inline links `[text](target)` of one line.
fn targets(line: &str) -> Vec<&str> {
    let mut found = Vec::new();
    let mut rest = line;
    while let Some(i) = rest.find("](") {
        let after = &rest[i + 2..];
        let Some(end) = after.find(')') else { break };
        found.push(after[..end].split_whitespace().next().unwrap_or(""));
        rest = &after[end..];
    }
    found
}

#[test]
fn relative_links_resolve() {
    let mut dead = Vec::new();
    let mut checked = 0;
    for doc in documents() {
        let text = std::fs::read_to_string(&doc).unwrap();
        let dir = doc.parent().unwrap();
        for (n, line) in prose(&text) {
            for target in targets(line) {
                if target.contains("://") || target.starts_with("mailto:") {
                    continue;
                }
                checked += 1;
                let (file, anchor) = match target.split_once('#') {
                    Some((f, a)) => (f, Some(a)),
                    None => (target, None),
                };
                let path = if file.is_empty() {
                    doc.clone()
                } else {
                    dir.join(file)
                };
                let at = format!("{}:{n}: {target}", rel(&doc));
                if !path.exists() {
                    dead.push(format!("{at}: no such file"));
                    continue;
                }
                if let Some(anchor) = anchor {
                    let to = std::fs::read_to_string(&path).unwrap_or_default();
                    if !anchors(&to).iter().any(|a| a == anchor) {
                        dead.push(format!("{at}: no heading with this anchor"));
                    }
                }
            }
        }
    }
    assert!(dead.is_empty(), "dead links:\n{}", dead.join("\n"));
    assert!(checked > 20, "only {checked} relative links found");
}

fn rel(p: &Path) -> String {
    p.strip_prefix(repo()).unwrap_or(p).display().to_string()
}

#[test]
fn anchors_follow_github() {
    let text = "# A `[camera]` (required)\n```\n# not a heading\n```\n## Errors\n## Errors\n";
    assert_eq!(anchors(text), ["a-camera-required", "errors", "errors-1"]);
    assert_eq!(
        targets("see [a](b.md#c) and [d](https://e) (f)"),
        ["b.md#c", "https://e"]
    );
}
