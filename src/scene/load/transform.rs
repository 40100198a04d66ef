//! A mesh's transform: scale, rotation in degrees (exact at right angles), translation.

use super::*;

/// Sine and cosine of an angle in degrees, exact at multiples of 90.
pub(super) fn sin_cos_deg(deg: f64) -> (f64, f64) {
    let r = deg.rem_euclid(360.0);
    if r == 0.0 {
        (0.0, 1.0)
    } else if r == 90.0 {
        (1.0, 0.0)
    } else if r == 180.0 {
        (0.0, -1.0)
    } else if r == 270.0 {
        (-1.0, 0.0)
    } else {
        deg.to_radians().sin_cos()
    }
}

pub(super) fn transform(
    cx: &Cx,
    ctx: &str,
    desc: Option<&TransformDesc>,
) -> Result<(DMat3, DVec3), SceneError> {
    let Some(t) = desc else {
        return Ok((DMat3::IDENTITY, DVec3::ZERO));
    };
    let scale = match &t.scale {
        Some(s) => {
            let v = match *s.get_ref() {
                Scale::Uniform(k) => DVec3::splat(k),
                Scale::PerAxis(v) => vec3(v),
            };
            if !v.is_finite() || v.cmpeq(DVec3::ZERO).any() {
                return Err(cx.invalid(
                    s.span(),
                    ctx,
                    format!(
                        "scale = {:?}: expected finite, nonzero factors",
                        v.to_array()
                    ),
                ));
            }
            v
        }
        None => DVec3::ONE,
    };
    let rotate = match &t.rotate_deg {
        Some(r) => finite3(cx, r, ctx, "rotate_deg")?,
        None => DVec3::ZERO,
    };
    let translate = match &t.translate {
        Some(v) => finite3(cx, v, ctx, "translate")?,
        None => DVec3::ZERO,
    };
    let rot = |(s, c): (f64, f64), axis: usize| {
        let cols = match axis {
            0 => [[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]],
            1 => [[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]],
            _ => [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]],
        };
        DMat3::from_cols_array_2d(&cols)
    };
    let r = rot(sin_cos_deg(rotate.z), 2)
        * rot(sin_cos_deg(rotate.y), 1)
        * rot(sin_cos_deg(rotate.x), 0);
    Ok((r * DMat3::from_diagonal(scale), translate))
}
