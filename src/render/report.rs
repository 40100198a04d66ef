//! What a render reports: the time of each phase and the shadow method's counters, and
//! the summary printed from them.

use super::*;

/// Seconds spent in each phase of a render.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Timings {
    /// Scene load (set by the caller).
    pub load_s: f64,
    /// Embree scene build.
    pub embree_s: f64,
    /// Primary rays.
    pub primary_s: f64,
    /// Shadow structures (buffer build).
    pub shadow_build_s: f64,
    /// Shadows (queries and integration, or shadow rays).
    pub shadows_s: f64,
    /// Shading.
    pub shading_s: f64,
    /// Writing the image (set by the caller).
    pub write_s: f64,
}

/// Everything a render reports besides its image.
#[derive(Clone, Debug)]
pub struct RenderReport {
    /// Phase timings.
    pub timings: Timings,
    /// The shadow pass's statistics.
    pub shadows: crate::shadows::ShadowStats,
    /// Pixel samples that hit a surface.
    pub receivers: usize,
    /// Pixels.
    pub pixels: usize,
    /// Threads used.
    pub threads: usize,
    /// The method used.
    pub method: Method,
}

impl RenderReport {
    /// A human-readable summary: phase times and, for analytic shadows, the buffer's
    /// counters as averages per pixel.
    pub fn summary(&self) -> String {
        let t = &self.timings;
        let mut s = String::new();
        let px = self.pixels.max(1) as f64;
        s += &format!(
            "penumbra: {} pixels, {} receivers, {} threads, {}\n",
            self.pixels,
            self.receivers,
            self.threads,
            self.method.describe()
        );
        s += &format!(
            "  scene load {:.3} s | embree build {:.3} s | primary {:.3} s | shadow build {:.3} s | shadows {:.3} s | shading {:.3} s | write {:.3} s\n",
            t.load_s, t.embree_s, t.primary_s, t.shadow_build_s, t.shadows_s, t.shading_s, t.write_s
        );
        let c = &self.shadows.counters;
        if c.rays > 0 || c.fallbacks > 0 {
            // The events method (`rob::events`): its counters say what its walk found.
            let pairs = (c.receivers + c.fallbacks).max(1) as f64;
            s += &format!(
                "  per pixel: edge entries tested {:.2}, passed the five formulas {:.2}, crossing the light plane {:.2}, events {:.2}; occlusion rays {:.2} a receiver and light; fallbacks to the triangle path {} ({:.4}% of receiver-light pairs)\n",
                c.tested as f64 / px,
                c.passed as f64 / px,
                c.clipped as f64 / px,
                c.events as f64 / px,
                c.rays as f64 / pairs,
                c.fallbacks,
                100.0 * c.fallbacks as f64 / pairs
            );
        } else if c.receivers > 0 {
            s += &format!(
                "  per pixel: spans tested {:.2}, passed the five formulas {:.2}, hid part of the light {:.2}, met the light triangle {:.2}\n",
                c.tested as f64 / px,
                c.passed as f64 / px,
                c.hid as f64 / px,
                c.clipped as f64 / px
            );
        }
        if self.shadows.rays > 0 {
            s += &format!(
                "  shadow rays {} ({:.2} M/s wall)\n",
                self.shadows.rays,
                self.shadows.rays as f64 / self.timings.shadows_s.max(1e-9) / 1e6
            );
        }
        for (i, b) in self.shadows.builds.iter().enumerate() {
            match b {
                Some(crate::visibility::BuildStats {
                    shared_with: Some(first),
                    ..
                }) => {
                    s += &format!(
                        "  light {}: shares the buffer of light {} (one row of collinear lights)\n",
                        i + 1,
                        first + 1
                    );
                }
                Some(b) => {
                    let thinned = if b.thinned > 0 {
                        format!(" ({} left out by the wedge filter)", b.thinned)
                    } else {
                        String::new()
                    };
                    let unseen = if b.unseen > 0 {
                        format!(
                            " ({} edges no light point sees as a silhouette left out)",
                            b.unseen
                        )
                    } else {
                        String::new()
                    };
                    let phases = if b.phases.is_empty() {
                        String::new()
                    } else {
                        let each: Vec<String> = b
                            .phases
                            .iter()
                            .map(|(name, s)| format!("{name} {s:.3}"))
                            .collect();
                        format!(" ({})", each.join(", "))
                    };
                    s += &format!(
                        "  light {}: {} triangles ({} culled, {} edge-on), {} pieces{}, {} spans, {} entries{} in {} cells, {:.1} MiB, built in {:.3} s{}\n",
                        i + 1,
                        b.triangles,
                        b.culled,
                        b.edge_on,
                        b.pieces,
                        unseen,
                        b.spans,
                        b.entries,
                        thinned,
                        b.cells_filled,
                        b.bytes as f64 / (1 << 20) as f64,
                        b.build_s,
                        phases
                    );
                }
                None if matches!(self.method, Method::Analytic { .. }) => {
                    s += &format!(
                        "  light {}: no occluder can shadow a receiver; no buffer kept\n",
                        i + 1
                    );
                }
                None => {}
            }
        }
        s
    }
}

/// Adds one tile's shadow statistics to the render's: times, rays and counters summed; per
/// light, the build of the tile whose structure was largest.
pub(super) fn merge_stats(
    total: &mut crate::shadows::ShadowStats,
    tile: crate::shadows::ShadowStats,
) {
    total.build_s += tile.build_s;
    total.query_s += tile.query_s;
    total.rays += tile.rays;
    total.counters += tile.counters;
    if total.builds.len() < tile.builds.len() {
        total.builds.resize(tile.builds.len(), None);
    }
    for (t, b) in total.builds.iter_mut().zip(tile.builds) {
        if let Some(b) = b {
            if t.as_ref().is_none_or(|t| b.bytes > t.bytes) {
                *t = Some(b);
            }
        }
    }
}
