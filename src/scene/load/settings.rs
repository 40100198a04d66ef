//! The `[render]` table.

use super::*;

pub(super) fn render(cx: &Cx, desc: Option<&RenderDesc>) -> Result<RenderSettings, SceneError> {
    let mut s = RenderSettings::default();
    let Some(r) = desc else {
        return Ok(s);
    };
    let ctx = "render";
    let range = |v: &Option<Spanned<u32>>, key: &str, max: u32, default: u32| {
        let Some(v) = v else { return Ok(default) };
        let n = *v.get_ref();
        crate::limits::count(n, max).map_err(|_| {
            cx.invalid(
                v.span(),
                ctx,
                format!("{key} = {n}: expected a value in 1..={max}"),
            )
        })
    };
    s.samples = range(&r.samples, "samples", MAX_SAMPLES, s.samples)?;
    s.spp = range(&r.spp, "spp", MAX_SPP, s.spp)?;
    s.sectors = range(&r.sectors, "sectors", MAX_SECTORS_OR_BANDS, s.sectors)?;
    s.bands = range(&r.bands, "bands", MAX_SECTORS_OR_BANDS, s.bands)?;
    if let Err(cells) = crate::limits::cells(s.sectors, s.bands) {
        let span = r
            .bands
            .as_ref()
            .or(r.sectors.as_ref())
            .map_or(0..0, Spanned::span);
        return Err(cx.invalid(
            span,
            ctx,
            format!(
                "sectors x bands = {} x {} = {cells}: expected at most 2^26 = {MAX_BUFFER_CELLS} buffer cells",
                s.sectors, s.bands
            ),
        ));
    }
    if let Some(m) = r.shadows {
        s.shadows = m;
    }
    if let Some(m) = r.sampling {
        s.sampling = m;
    }
    if let Some(a) = &r.ambient {
        s.ambient = colour(cx, a, ctx, "ambient", false)?.map(|x| x as f32);
    }
    if let Some(b) = &r.background {
        s.background = colour(cx, b, ctx, "background", false)?.map(|x| x as f32);
    }
    Ok(s)
}
