//! MTL material libraries, read by our own line-numbered reader: tobj's panics on a colour
//! line of fewer than three numbers and names no line. Every number goes through
//! [`super::fields::read`]; a line it refuses is a warning naming the MTL file and line, and
//! the field is unset (or clamped), as the field's policy says.

use std::path::Path;

use super::fields::{self, Policy, Reading};

/// One `newmtl` block: the fields the renderer uses, each in range or absent.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Material {
    /// The name, as tobj reads it (the rest of the `newmtl` line, trimmed).
    pub name: String,
    /// Diffuse colour, each channel in [0, 1].
    pub kd: Option<[f64; 3]>,
    /// Specular colour, each channel in [0, 1].
    pub ks: Option<[f64; 3]>,
    /// Specular exponent, in [0, MAX_SHININESS].
    pub ns: Option<f64>,
    /// Emission, each channel finite and >= 0.
    pub ke: Option<[f64; 3]>,
    /// The diffuse texture's path as written (the rest of the line, trimmed) and its line.
    pub map_kd: Option<(String, usize)>,
}

/// Most warnings given one by one for one MTL file; the rest are counted in one more.
const SHOWN: usize = 5;

/// The materials of the MTL text `text` (read from `path`, named in warnings), in file
/// order. Fields before the first `newmtl` belong to no material and are dropped, as tobj
/// drops them; an unnamed `newmtl` starts a block that is dropped with a warning.
pub fn parse(text: &str, path: &Path, warnings: &mut Vec<String>) -> Vec<Material> {
    let mut out: Vec<Material> = Vec::new();
    let mut cur: Option<Material> = None;
    let mut problems: Vec<String> = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let ln = k + 1;
        let line = raw.trim();
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        let at = |m: &Option<Material>| match m {
            Some(m) => format!("{}:{ln}: material `{}`", path.display(), m.name),
            None => format!("{}:{ln}", path.display()),
        };
        if key == "newmtl" {
            out.extend(cur.take());
            // `newmtl` is 6 ASCII bytes, so the slice is on a character boundary.
            let name = line[6..].trim();
            if name.is_empty() {
                problems.push(format!(
                    "{}: `newmtl` without a name: expected a material name; the block is ignored",
                    at(&None)
                ));
            } else {
                cur = Some(Material {
                    name: name.to_string(),
                    ..Default::default()
                });
            }
            continue;
        }
        if key == "map_Kd" {
            let tex = line[6..].trim();
            if tex.is_empty() {
                problems.push(format!(
                    "{}: `map_Kd` without a file: expected a PNG or JPEG path; no texture",
                    at(&cur)
                ));
            } else if let Some(m) = cur.as_mut() {
                m.map_kd = Some((tex.to_string(), ln));
            }
            continue;
        }
        let Some(field) = fields::field(key) else {
            continue;
        };
        let numbers: Vec<&str> = words.collect();
        let values = match fields::read(field, &numbers) {
            Reading::Ok(v) => v,
            Reading::Bad {
                message,
                policy,
                clamped,
            } => {
                let then = match policy {
                    Policy::Unset(then) => then.to_string(),
                    Policy::Clamp => format!("clamped to {}", field.max),
                    // No MTL field is an error (the table's MTL rows warn); were one, the
                    // field would be unset like the others.
                    Policy::Error => "the field is ignored".to_string(),
                };
                problems.push(format!("{}: {key}: {message}; {then}", at(&cur)));
                if policy != Policy::Clamp {
                    continue;
                }
                clamped
            }
        };
        let Some(m) = cur.as_mut() else { continue };
        let rgb = || [values[0], values[1], values[2]];
        match key {
            "Kd" => m.kd = Some(rgb()),
            "Ks" => m.ks = Some(rgb()),
            "Ke" => m.ke = Some(rgb()),
            "Ns" => m.ns = Some(values[0]),
            _ => {}
        }
    }
    out.extend(cur);
    let more = problems.len().saturating_sub(SHOWN);
    for p in problems.into_iter().take(SHOWN) {
        warnings.push(format!("MTL file {p}"));
    }
    if more > 0 {
        warnings.push(format!(
            "MTL file {}: {more} more line(s) like the above were refused",
            path.display()
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(text: &str) -> (Vec<Material>, Vec<String>) {
        let mut w = Vec::new();
        let m = parse(text, Path::new("x.mtl"), &mut w);
        (m, w)
    }

    #[test]
    fn fields_go_to_their_material() {
        let (m, w) = p(
            "Kd 1 1 1\nnewmtl a b\nKd 0.5\nKs 0.1 0.2 0.3\nNs 20\nmap_Kd  t.png \n\
                        newmtl c\nKe 2 0 0\n",
        );
        assert!(w.is_empty(), "{w:?}");
        assert_eq!(m.len(), 2);
        assert_eq!(m[0].name, "a b");
        assert_eq!(m[0].kd, Some([0.5; 3]));
        assert_eq!(m[0].ks, Some([0.1f32 as f64, 0.2f32 as f64, 0.3f32 as f64]));
        assert_eq!(m[0].ns, Some(20.0));
        assert_eq!(m[0].map_kd, Some(("t.png".to_string(), 6)));
        assert_eq!(m[1].ke, Some([2.0, 0.0, 0.0]));
    }

    #[test]
    fn refused_lines_are_warnings_with_their_line() {
        let (m, w) = p("newmtl a\nKd 0.5 0.5\nNs inf\nnewmtl\nmap_Kd\n");
        assert_eq!(m.len(), 1);
        assert_eq!(m[0].kd, None);
        assert_eq!(m[0].ns, Some(10_000.0));
        assert_eq!(w.len(), 4, "{w:?}");
        assert!(
            w[0].starts_with("MTL file x.mtl:2: material `a`: Kd"),
            "{w:?}"
        );
        assert!(
            w[1].contains("x.mtl:3") && w[1].contains("clamped"),
            "{w:?}"
        );
        assert!(w[2].contains("x.mtl:4") && w[2].contains("newmtl"), "{w:?}");
        let (_, w) = p(&"newmtl a\nKs\n".repeat(20));
        assert_eq!(w.len(), SHOWN + 1, "{w:?}");
        assert!(w[SHOWN].contains("15 more"), "{w:?}");
    }
}
