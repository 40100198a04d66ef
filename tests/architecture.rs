//! The layout's rules, checked on the source itself: no two modules of the library import
//! each other in a circle (a module's use of its own submodules aside: a parent declares
//! and re-exports its children), `rob/` and `conventional/` build on `visibility/` and
//! neither imports the other, `visibility/` imports neither, and nothing outside `lab/`
//! imports the lab. `cargo test --release --test architecture -- --nocapture` prints the
//! import graph.

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Module path (`rob::shadowing`, `` for the crate root) of each library source file.
fn modules(src: &Path) -> BTreeMap<String, String> {
    fn walk(dir: &Path, src: &Path, out: &mut BTreeMap<String, String>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, src, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let rel = p.strip_prefix(src).unwrap().with_extension("");
                let mut parts: Vec<String> = rel
                    .components()
                    .map(|c| c.as_os_str().to_string_lossy().into_owned())
                    .collect();
                if parts.last().is_some_and(|l| l == "mod" || l == "lib") {
                    parts.pop();
                }
                if parts == ["main"] || parts.first().is_some_and(|p| p == "bin") {
                    continue; // the binary is another crate
                }
                out.insert(parts.join("::"), std::fs::read_to_string(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(src, src, &mut out);
    out
}

fn parent(m: &str) -> String {
    m.rsplit_once("::")
        .map_or(String::new(), |(p, _)| p.to_string())
}

/// `a` is `b` or one of its submodules.
fn within(a: &str, b: &str) -> bool {
    b.is_empty() || a == b || a.starts_with(&format!("{b}::"))
}

/// The modules `text` (the source of module `me`) names through `crate::` and `super::`
/// paths, each resolved to the longest known module. `super` is taken as `me`'s parent,
/// which it is outside inline modules; inside a file's `mod tests` it names `me` itself,
/// and the edge to the parent this then adds cannot close a circle (parents' edges to their
/// children are left out).
fn imports(me: &str, text: &str, known: &BTreeSet<String>) -> BTreeSet<String> {
    let resolve = |base: String, rest: &str| -> String {
        let mut m = base;
        for id in rest.split("::") {
            let id: String = id
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            let next = if m.is_empty() {
                id.clone()
            } else {
                format!("{m}::{id}")
            };
            if id.is_empty() || !known.contains(&next) {
                break;
            }
            m = next;
        }
        m
    };
    let mut out = BTreeSet::new();
    for line in text.lines().map(str::trim).filter(|l| !l.starts_with("//")) {
        for (i, _) in line.match_indices("crate::") {
            let rest = &line[i + 7..];
            if let Some(group) = rest.strip_prefix('{') {
                for id in group.split(',') {
                    out.insert(resolve(String::new(), id.trim()));
                }
            } else {
                out.insert(resolve(String::new(), rest));
            }
        }
        for (i, _) in line.match_indices("super::") {
            // `super::super::` chains count once, from their first `super`.
            if line[..i].ends_with("super::") {
                continue;
            }
            let mut base = parent(me);
            let mut rest = &line[i + 7..];
            while let Some(r) = rest.strip_prefix("super::") {
                base = parent(&base);
                rest = r;
            }
            out.insert(resolve(base, rest));
        }
    }
    out.remove(me);
    out
}

/// The import graph: module -> modules it imports, leaving out its own submodules.
fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let src = common::repo().join("src");
    let files = modules(&src);
    let known: BTreeSet<String> = files.keys().cloned().collect();
    files
        .iter()
        .map(|(m, text)| {
            let to = imports(m, text, &known)
                .into_iter()
                .filter(|t| !t.is_empty() && !within(t, m))
                .collect();
            (m.clone(), to)
        })
        .collect()
}

/// A circle of the graph, if there is one (depth-first search).
fn circle(g: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn dfs(
        m: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(m.to_string(), 1);
        stack.push(m.to_string());
        for t in g.get(m).into_iter().flatten() {
            match state.get(t.as_str()).copied().unwrap_or(0) {
                1 => {
                    let at = stack.iter().position(|s| s == t).unwrap();
                    return Some(stack[at..].to_vec());
                }
                0 => {
                    if let Some(c) = dfs(t, g, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(m.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for m in g.keys() {
        if state.get(m).copied().unwrap_or(0) == 0 {
            if let Some(c) = dfs(m, g, &mut state, &mut Vec::new()) {
                return Some(c);
            }
        }
    }
    None
}

#[test]
fn no_module_imports_another_in_a_circle() {
    let g = graph();
    assert!(g.len() > 30, "only {} modules found", g.len());
    // The graph sees real imports: the buffer builds on the shared geometry.
    assert!(
        g["rob::shadowing"].iter().any(|t| within(t, "visibility")),
        "{g:?}"
    );
    for (m, to) in &g {
        eprintln!(
            "{m} -> {}",
            to.iter().cloned().collect::<Vec<_>>().join(", ")
        );
    }
    assert_eq!(circle(&g), None);
}

#[test]
fn methods_build_on_visibility_and_not_on_each_other() {
    let g = graph();
    for (m, to) in &g {
        for t in to {
            let bad = (within(m, "rob") && within(t, "conventional"))
                || (within(m, "conventional") && within(t, "rob"))
                || (within(m, "visibility") && (within(t, "rob") || within(t, "conventional")))
                || (!within(m, "lab") && within(t, "lab"));
            assert!(!bad, "{m} imports {t}");
        }
    }
    assert!(g["conventional"].iter().any(|t| within(t, "visibility")));
}

#[test]
fn a_circle_is_found_where_there_is_one() {
    let mut g = BTreeMap::new();
    g.insert("a".to_string(), BTreeSet::from(["b".to_string()]));
    g.insert("b".to_string(), BTreeSet::from(["c".to_string()]));
    g.insert("c".to_string(), BTreeSet::from(["a".to_string()]));
    g.insert("d".to_string(), BTreeSet::from(["a".to_string()]));
    assert_eq!(circle(&g).map(|c| c.len()), Some(3));
    g.insert("c".to_string(), BTreeSet::new());
    assert_eq!(circle(&g), None);
}
