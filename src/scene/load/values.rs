//! Checks of single values shared by the tables: finite vectors, colours, magnitudes.

use super::*;

/// `x > limit`, false for NaN.
pub(super) fn above(x: f64, limit: f64) -> bool {
    x > limit
}

pub(super) fn vec3(v: [f64; 3]) -> DVec3 {
    DVec3::from_array(v)
}

pub(super) fn finite3(
    cx: &Cx,
    v: &Spanned<Vec3>,
    context: &str,
    key: &str,
) -> Result<DVec3, SceneError> {
    let x = vec3(**v.get_ref());
    if x.is_finite() {
        Ok(x)
    } else {
        Err(cx.invalid(
            v.span(),
            context,
            format!(
                "{key} = {:?} is not finite: expected 3 finite numbers",
                v.get_ref()
            ),
        ))
    }
}

/// A colour: finite and >= 0 (and <= 1 when `at_most_one`).
pub(super) fn colour(
    cx: &Cx,
    v: &Spanned<Vec3>,
    context: &str,
    key: &str,
    at_most_one: bool,
) -> Result<[f64; 3], SceneError> {
    let c = **v.get_ref();
    let ok = c
        .iter()
        .all(|x| x.is_finite() && *x >= 0.0 && (!at_most_one || *x <= 1.0));
    if ok {
        Ok(c)
    } else {
        let range = if at_most_one { "in [0, 1]" } else { ">= 0" };
        Err(cx.invalid(
            v.span(),
            context,
            format!("{key} = {c:?}: expected 3 finite numbers {range}"),
        ))
    }
}
