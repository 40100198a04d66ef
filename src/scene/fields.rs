//! Every number the loader reads from an OBJ or MTL file, checked in one place: [`FIELDS`]
//! says, per keyword, how many numbers its line takes, the range they must lie in and what
//! happens otherwise, and [`read`] applies it. The OBJ validation pass and the MTL reader
//! both go through [`read`], so that one policy holds for all of them (docs/scene-format.md,
//! "Error messages and limits", has the same table).
//!
//! Numbers are parsed as f32, as the meshes store them: `1e39` is infinite, like `inf`.

/// What happens to a line whose numbers are malformed or outside the field's range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Policy {
    /// An error naming the file and line: geometry cannot be guessed.
    Error,
    /// A warning naming the file and line; the field is then unset, and the text says what
    /// is used instead.
    Unset(&'static str),
    /// A warning naming the file and line; the value is clamped into the range.
    Clamp,
}

/// How many numbers a line takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Count {
    /// At least this many; the ones after are not read (OBJ's optional `w`).
    AtLeast(usize),
    /// One (a grey: the MTL format's g = b = r) or three.
    GreyOrRgb,
    /// Exactly one.
    One,
}

/// One keyword's check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Field {
    /// The keyword that starts the line.
    pub key: &'static str,
    /// What the numbers are, for messages.
    pub what: &'static str,
    /// How many numbers.
    pub count: Count,
    /// The range, inclusive. The f32 extremes mean "finite".
    pub min: f64,
    /// See `min`.
    pub max: f64,
    /// For a malformed line, NaN or a value below `min` (-inf included).
    pub bad: Policy,
    /// For a value above `max` (+inf included).
    pub above: Policy,
}

const FINITE_MIN: f64 = f32::MIN as f64;
const FINITE_MAX: f64 = f32::MAX as f64;

/// The numeric fields of OBJ and MTL files and their policy. Keywords not listed are not
/// read as numbers: MTL `Ka` (the ambient term is the scene's `[render] ambient`), `Ni`,
/// `d`, `Tr`, `Tf`, `illum`.
pub const FIELDS: [Field; 7] = [
    Field {
        key: "v",
        what: "vertex",
        count: Count::AtLeast(3),
        min: FINITE_MIN,
        max: FINITE_MAX,
        bad: Policy::Error,
        above: Policy::Error,
    },
    Field {
        key: "vt",
        what: "texture coordinate",
        count: Count::AtLeast(2),
        min: FINITE_MIN,
        max: FINITE_MAX,
        bad: Policy::Error,
        above: Policy::Error,
    },
    Field {
        key: "vn",
        what: "normal",
        count: Count::AtLeast(3),
        min: FINITE_MIN,
        max: FINITE_MAX,
        bad: Policy::Error,
        above: Policy::Error,
    },
    Field {
        key: "Kd",
        what: "diffuse colour",
        count: Count::GreyOrRgb,
        min: 0.0,
        max: 1.0,
        bad: Policy::Unset("using the scene's albedo, or the default grey"),
        above: Policy::Unset("using the scene's albedo, or the default grey"),
    },
    Field {
        key: "Ks",
        what: "specular colour",
        count: Count::GreyOrRgb,
        min: 0.0,
        max: 1.0,
        bad: Policy::Unset("no specular term unless the scene sets one"),
        above: Policy::Unset("no specular term unless the scene sets one"),
    },
    Field {
        key: "Ke",
        what: "emission",
        count: Count::GreyOrRgb,
        min: 0.0,
        max: FINITE_MAX,
        bad: Policy::Unset("read as no emission"),
        above: Policy::Unset("read as no emission"),
    },
    Field {
        key: "Ns",
        what: "specular exponent",
        count: Count::One,
        min: 0.0,
        max: super::MAX_SHININESS,
        bad: Policy::Unset("using the scene's shininess, or the default 32"),
        above: Policy::Clamp,
    },
];

/// The check of `key`, when it is a numeric field.
pub fn field(key: &str) -> Option<&'static Field> {
    FIELDS.iter().find(|f| f.key == key)
}

/// What [`read`] made of a line.
#[derive(Clone, Debug, PartialEq)]
pub enum Reading {
    /// The numbers, in range (a grey expanded to three).
    Ok(Vec<f64>),
    /// Refused: what was wrong and what was expected, and the policy that applies.
    Bad {
        /// `... : expected ...`.
        message: String,
        /// The field's policy for this fault; with `Clamp`, `clamped` holds the values.
        policy: Policy,
        /// The clamped values (with `Policy::Clamp`), else empty.
        clamped: Vec<f64>,
    },
}

impl Field {
    fn expected_count(&self) -> String {
        match self.count {
            Count::AtLeast(n) => format!("{n} numbers"),
            Count::GreyOrRgb => "1 or 3 numbers".into(),
            Count::One => "1 number".into(),
        }
    }

    fn expected_range(&self) -> String {
        match (self.min == FINITE_MIN, self.max == FINITE_MAX) {
            (true, true) => "finite numbers".into(),
            (false, true) => format!("finite numbers >= {}", self.min),
            _ => format!("numbers in [{}, {}]", self.min, self.max),
        }
    }
}

/// Checks the numbers of a line of `field` (the words after the keyword).
pub fn read(field: &Field, words: &[&str]) -> Reading {
    let bad = |message: String| Reading::Bad {
        message,
        policy: field.bad,
        clamped: Vec::new(),
    };
    let what = field.what;
    let n = match field.count {
        Count::AtLeast(n) if words.len() >= n => n,
        Count::GreyOrRgb if words.len() == 1 || words.len() == 3 => words.len(),
        Count::One if words.len() == 1 => 1,
        _ => {
            let hint = if matches!(field.count, Count::AtLeast(_)) {
                " (truncated file?)"
            } else {
                ""
            };
            return bad(format!(
                "{what} with {} numbers{hint}: expected {}",
                words.len(),
                field.expected_count()
            ));
        }
    };
    let mut values = Vec::with_capacity(3);
    for x in &words[..n] {
        let Ok(v) = x.parse::<f32>() else {
            return bad(format!(
                "{what} `{x}` is not a number: expected {}",
                field.expected_count()
            ));
        };
        values.push(v as f64);
    }
    let range = field.expected_range();
    for (x, &v) in words.iter().zip(&values) {
        if v.is_nan() || v < field.min {
            let why = if v.is_finite() {
                format!("is below {}", field.min)
            } else {
                "is not finite".into()
            };
            return bad(format!("{what} `{x}` {why}: expected {range}"));
        }
    }
    if let Some((x, _)) = words.iter().zip(&values).find(|(_, &v)| v > field.max) {
        let why = if field.max == FINITE_MAX {
            "is not finite".to_string()
        } else {
            format!("is above {}", field.max)
        };
        return Reading::Bad {
            message: format!("{what} `{x}` {why}: expected {range}"),
            policy: field.above,
            clamped: match field.above {
                Policy::Clamp => values.iter().map(|v| v.min(field.max)).collect(),
                _ => Vec::new(),
            },
        };
    }
    if values.len() == 1 && field.count == Count::GreyOrRgb {
        values = vec![values[0]; 3];
    }
    Reading::Ok(values)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(key: &str, line: &str) -> Reading {
        read(
            field(key).unwrap(),
            &line.split_whitespace().collect::<Vec<_>>(),
        )
    }

    #[test]
    fn every_field_has_a_finite_range_and_one_entry() {
        for (i, f) in FIELDS.iter().enumerate() {
            assert!(
                f.min <= f.max && f.min.is_finite() && f.max.is_finite(),
                "{f:?}"
            );
            assert!(FIELDS[..i].iter().all(|g| g.key != f.key), "{f:?}");
        }
        assert!(field("Ka").is_none() && field("d").is_none());
    }

    #[test]
    fn obj_coordinates_must_be_finite() {
        assert_eq!(r("v", "1 2 3 1"), Reading::Ok(vec![1.0, 2.0, 3.0]));
        for line in ["nan 0 0", "0 inf 0", "0 0 1e39", "-inf 0 0"] {
            match r("v", line) {
                Reading::Bad {
                    message, policy, ..
                } => {
                    assert_eq!(policy, Policy::Error);
                    assert!(message.contains("not finite"), "{message}");
                }
                x => panic!("{line}: {x:?}"),
            }
        }
        assert!(
            matches!(r("vn", "0 0"), Reading::Bad { message, .. } if message.contains("expected 3 numbers"))
        );
    }

    #[test]
    fn mtl_colours_take_a_grey_or_three_numbers() {
        assert_eq!(r("Kd", "0.5"), Reading::Ok(vec![0.5; 3]));
        assert_eq!(r("Ks", "0 0.5 1"), Reading::Ok(vec![0.0, 0.5, 1.0]));
        for line in ["", "0.5 0.5", "0.1 0.2 0.3 0.4", "x", "1.5", "-0.1", "nan"] {
            assert!(
                matches!(
                    r("Kd", line),
                    Reading::Bad {
                        policy: Policy::Unset(_),
                        ..
                    }
                ),
                "{line:?}"
            );
        }
    }

    #[test]
    fn ns_clamps_above_and_unsets_below() {
        assert_eq!(r("Ns", "50"), Reading::Ok(vec![50.0]));
        for line in ["1e30", "inf", "1e39"] {
            assert!(
                matches!(r("Ns", line), Reading::Bad { policy: Policy::Clamp, clamped, .. } if clamped == [10_000.0]),
                "{line}"
            );
        }
        for line in ["-5", "nan", "-inf", ""] {
            assert!(
                matches!(
                    r("Ns", line),
                    Reading::Bad {
                        policy: Policy::Unset(_),
                        ..
                    }
                ),
                "{line}"
            );
        }
    }
}
