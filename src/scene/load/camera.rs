//! The `[camera]` table.

use super::*;

pub(super) fn camera(cx: &Cx, desc: &Spanned<CameraDesc>) -> Result<Camera, SceneError> {
    let c = desc.get_ref();
    let ctx = "camera";
    let eye = finite3(cx, &c.eye, ctx, "eye")?;
    let look_at = finite3(cx, &c.look_at, ctx, "look_at")?;
    for (key, v, span) in [
        ("eye", eye, c.eye.span()),
        ("look_at", look_at, c.look_at.span()),
    ] {
        if v.abs().max_element() > MAX_COORDINATE {
            return Err(cx.invalid(
                span,
                ctx,
                format!(
                    "{key} = {:?} is too far from the origin to be traced: expected coordinates within +-{MAX_COORDINATE:e} (Embree traces in f32)",
                    v.to_array()
                ),
            ));
        }
    }
    let dir = look_at - eye;
    if !above(dir.length(), 0.0) {
        return Err(cx.invalid(
            c.look_at.span(),
            ctx,
            "look_at equals eye: expected a point different from the eye".into(),
        ));
    }
    let up = match &c.up {
        Some(u) => {
            let up = finite3(cx, u, ctx, "up")?;
            let parallel = dir.normalize().cross(up.normalize()).length();
            if !above(up.length(), 0.0) || !above(parallel, 1e-9) {
                return Err(cx.invalid(
                    u.span(),
                    ctx,
                    format!(
                        "up = {:?}: expected a nonzero vector not parallel to look_at - eye",
                        u.get_ref()
                    ),
                ));
            }
            up
        }
        None => {
            let up = DVec3::Z;
            if !above(dir.normalize().cross(up).length(), 1e-9) {
                return Err(cx.invalid(
                    desc.span(),
                    ctx,
                    "the default up [0, 0, 1] is parallel to the view direction: expected an explicit `up`".into(),
                ));
            }
            up
        }
    };
    let fov_deg = match &c.fov_deg {
        Some(f) => {
            let v = *f.get_ref();
            if !(v > 0.0 && v < 180.0) {
                return Err(cx.invalid(
                    f.span(),
                    ctx,
                    format!("fov_deg = {v}: expected a vertical field of view in (0, 180) degrees"),
                ));
            }
            v
        }
        None => 40.0,
    };
    let (width, height) = (*c.width.get_ref(), *c.height.get_ref());
    for (key, v) in [("width", &c.width), ("height", &c.height)] {
        let n = *v.get_ref();
        if n == 0 {
            return Err(cx.invalid(
                v.span(),
                ctx,
                format!("{key} = 0: expected at least 1 pixel"),
            ));
        }
        if n > MAX_SIDE {
            return Err(cx.invalid(
                v.span(),
                ctx,
                format!("{key} = {n}: expected at most {MAX_SIDE} pixels"),
            ));
        }
    }
    let pixels = width as u64 * height as u64;
    if pixels > MAX_PIXELS {
        return Err(cx.invalid(
            c.width.span(),
            ctx,
            format!(
                "{width} x {height} = {pixels} pixels: expected at most 2^28 = {MAX_PIXELS} pixels"
            ),
        ));
    }
    Ok(Camera {
        eye,
        look_at,
        up,
        fov_deg,
        width,
        height,
    })
}
