//! The shadow pass: one shadow method over the receivers, the one dispatch over
//! [`Method`] that every command runs.

use super::*;

/// Receivers per batch of a sampled pass: enough to keep every thread busy, few enough
/// batches (about 75 on a 640 x 480 image) for a smooth progress bar. Each receiver's
/// result does not depend on the batching.
const SAMPLED_BATCH: usize = 4096;

/// Runs one shadow method over `receivers`, as the renderer does (`PassOptions::default`).
pub fn shadow_pass(
    scene: &Scene,
    prepared: &Prepared,
    receivers: &[crate::shadows::Receiver],
    method: &Method,
) -> Result<ShadowResult, RenderError> {
    shadow_pass_with(scene, prepared, receivers, method, &PassOptions::default())
}

/// The shadow pass of every command: one method over `receivers`, run as `pass` says.
/// None and analytic shadows are `analytic::irradiance` (the one receiver x light loop, lights
/// streamed); sampled shadows trace Embree shadow rays in batches of receivers. Progress
/// counts receiver-light pairs for every method.
pub fn shadow_pass_with(
    scene: &Scene,
    prepared: &Prepared,
    receivers: &[crate::shadows::Receiver],
    method: &Method,
    pass: &PassOptions,
) -> Result<ShadowResult, RenderError> {
    shadow_pass_cancellable(scene, prepared, receivers, method, pass, &|| false)
}

/// [`shadow_pass_with`], stopped with [`RenderError::Cancelled`] when `cancelled()` turns
/// true: polled between batches of receivers (`PassOptions::cancel`), for either method.
pub fn shadow_pass_cancellable(
    scene: &Scene,
    prepared: &Prepared,
    receivers: &[crate::shadows::Receiver],
    method: &Method,
    pass: &PassOptions,
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<ShadowResult, RenderError> {
    let rays = sampled::EmbreeOcclusion {
        scene: prepared.shadow_scene(),
        origin: scene.origin,
    };
    let pass = &PassOptions {
        cancel: cancelled,
        occlusion: pass.occlusion.or(Some(&rays)),
        ..*pass
    };
    let analytic = |clipper| -> Result<ShadowResult, RenderError> {
        let r = analytic::irradiance(scene, receivers, clipper, pass)?;
        // A pass stopped part way is incomplete: dropped, never returned.
        if cancelled() {
            return Err(RenderError::Cancelled);
        }
        Ok(r)
    };
    Ok(match method {
        Method::None => analytic(None)?,
        Method::Analytic { selection, opts } => analytic(Some((*selection, opts)))?,
        Method::Sampled { samples, sampling } => {
            let nl = scene.lights.len() as u64;
            let total = receivers.len() as u64 * nl;
            (pass.progress)(0, total);
            let mut out = ShadowResult {
                lights: scene.lights.len(),
                ..Default::default()
            };
            for (k, b) in receivers.chunks(SAMPLED_BATCH).enumerate() {
                if cancelled() {
                    return Err(RenderError::Cancelled);
                }
                let at = k * SAMPLED_BATCH;
                out.append(sampled::irradiance_at(
                    prepared.shadow_scene(),
                    scene.origin,
                    &scene.lights,
                    b,
                    pass.kernel_at.map(|x| &x[at..at + b.len()]),
                    *samples,
                    *sampling,
                ));
                (pass.progress)((at + b.len()) as u64 * nl, total);
            }
            out
        }
    })
}
