//! A `[[light]]` table.

use super::*;

pub(super) fn light(
    cx: &Cx,
    i: usize,
    desc: &Spanned<LightDesc>,
) -> Result<LinearLight, SceneError> {
    let l = desc.get_ref();
    let ctx = format!("light {}", i + 1);
    let a = vec3(**l.a.get_ref());
    let b = vec3(**l.b.get_ref());
    let color = l.color.as_ref().map_or([1.0; 3], |c| **c.get_ref());
    let intensity = l.intensity.as_ref().map_or(1.0, |v| *v.get_ref());
    let emission = l.emission.unwrap_or(Emission::Isotropic);
    let mut light = LinearLight::new(a, b, color, intensity, emission).map_err(|e| {
        let span = match &e {
            LightError::NonFinite { what: "endpoint" } if !a.is_finite() => l.a.span(),
            LightError::NonFinite { what: "endpoint" } => l.b.span(),
            LightError::NonFinite { what: "color" } | LightError::Negative { what: "color" } => {
                l.color.as_ref().map_or(desc.span(), Spanned::span)
            }
            LightError::NonFinite { .. } | LightError::Negative { .. } => {
                l.intensity.as_ref().map_or(desc.span(), Spanned::span)
            }
            LightError::ZeroLength { .. }
            | LightError::TooShort { .. }
            | LightError::TooLong { .. }
            | LightError::Reach { .. } => l.b.span(),
        };
        cx.err(Some(span), Some(ctx.clone()), ErrorKind::Light(e))
    })?;
    if let Some(r) = &l.radius {
        let v = *r.get_ref();
        if !(v.is_finite() && v >= 0.0) {
            return Err(cx.invalid(
                r.span(),
                &ctx,
                format!("radius = {v}: expected a finite display radius >= 0 (0: lamp not drawn)"),
            ));
        }
        light.radius = v;
    }
    // Caught here with the line, as the renderer would refuse the scene without one.
    if let Err(p) = light.check_power() {
        let span = l.intensity.as_ref().map_or(desc.span(), Spanned::span);
        return Err(cx.invalid(
            span,
            &ctx,
            format!(
                "intensity {} x length {} x colour {} = {p:e}: expected values whose products stay finite in f32 (at most 3.4e38)",
                light.intensity,
                light.length(),
                light.color.iter().cloned().fold(0.0, f64::max)
            ),
        ));
    }
    Ok(light)
}
