//! Independent answers: the irradiance integral by Gauss-Legendre quadrature in the angle
//! variable (no closed form involved), and the stratified-sampling error bound that
//! Embree comparisons are held to.

use glam::DVec3;

use crate::light::{Emission, LinearLight};

/// Gauss-Legendre nodes and weights on [-1, 1] (Newton on P_n).
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// E(x) over the visible intervals `visible` of the light parameter, horizon clip
/// included, by quadrature.
///
/// With sigma the signed distance along the light from the foot of the perpendicular and
/// sigma = h tan(u), the isotropic integrand `g / r^3 d sigma` becomes
/// `(a_n cos u + b_n h sin u) / h^2 du` and the tube's `h g / r^4 d sigma` becomes
/// `(a_n cos^2 u + b_n h sin u cos u) / h^2 du`: smooth on [-pi/2, pi/2] and non-negative
/// where g is, so a 16 x 20-point Gauss-Legendre rule sums positive terms and is accurate
/// to ~1e-15 relative for any h > 0. h = 0 (end-on) uses the exact `b_n (1/v0 - 1/v1)`.
pub fn irradiance(light: &LinearLight, x: DVec3, n: DVec3, visible: &[[f64; 2]]) -> f64 {
    let gl = gauss_legendre(20);
    let len = light.length();
    let u = (light.b - light.a) / len;
    // The perpendicular, projected twice (Gram-Schmidt): one projection leaves a residual
    // along u of ~1 ulp of |x - a|, which would dominate h for a receiver at h << |x - a|.
    let xa = x - light.a;
    let t_f = xa.dot(u);
    let w = t_f * u - xa;
    let w = w - w.dot(u) * u;
    let h = w.length();
    let (a_n, b_n) = (n.dot(w), n.dot(u));
    let mut sum = 0.0;
    for iv in visible {
        let (mut q0, mut q1) = (iv[0] * len - t_f, iv[1] * len - t_f);
        if b_n > 0.0 {
            q0 = q0.max(-a_n / b_n);
        } else if b_n < 0.0 {
            q1 = q1.min(-a_n / b_n);
        } else if !(a_n > 0.0) {
            continue;
        }
        if !(q1 > q0) {
            continue;
        }
        if h > 0.0 {
            let (u0, u1) = ((q0 / h).atan(), (q1 / h).atan());
            const PANELS: usize = 16;
            let du = (u1 - u0) / PANELS as f64;
            for p in 0..PANELS {
                let mid = u0 + (p as f64 + 0.5) * du;
                for &(xi, wt) in &gl {
                    let t = mid + 0.5 * du * xi;
                    let (s, c) = t.sin_cos();
                    let f = match light.emission {
                        Emission::Isotropic => a_n * c + b_n * h * s,
                        Emission::Tube => (a_n * c + b_n * h * s) * c,
                    };
                    sum += 0.5 * du * wt * f.max(0.0) / (h * h);
                }
            }
        } else if light.emission == Emission::Isotropic && (q0 > 0.0 || q1 < 0.0) {
            // g = b_n sigma; integrand b_n sign / v^2 with v = |sigma|.
            let (v0, v1, sign) = if q0 > 0.0 {
                (q0, q1, 1.0)
            } else {
                (-q1, -q0, -1.0)
            };
            sum += (b_n * sign).max(0.0) * (v1 - v0) / (v0 * v1);
        }
    }
    light.intensity * sum
}

/// The largest value of the unoccluded, horizon-clipped integrand `I0 f g / d^3` over the
/// light, from 4097 samples, raised by 10% for what lies between them (the integrand is
/// smooth: between samples 1/4096 of the light apart it exceeds its sampled maximum by far
/// less than that).
pub fn integrand_max(light: &LinearLight, x: DVec3, n: DVec3) -> f64 {
    let mut m: f64 = 0.0;
    for k in 0..=4096 {
        let p = light.point(k as f64 / 4096.0);
        let w = p - x;
        let d = w.length();
        let g = n.dot(w).max(0.0);
        let f = match light.emission {
            Emission::Isotropic => 1.0,
            Emission::Tube => {
                let along = w.dot(light.axis());
                (d * d - along * along).max(0.0).sqrt() / d
            }
        };
        if d > 0.0 {
            m = m.max(f * g / (d * d * d));
        }
    }
    1.1 * light.intensity * m
}

/// Bound on `|E_N - E|` for N stratified samples (one jittered point per stratum of width
/// L/N) when the visible set has `jumps` visibility discontinuities inside the light.
///
/// Each stratum's error is at most the integrand's oscillation over it times L/N; the
/// oscillations add up to at most the integrand's total variation: at most 4 M for the
/// smooth unoccluded integrand (at most three monotone pieces: a linear g over a power of
/// a quadratic), plus 2 M per visibility jump and 2 M for the horizon cut. Embree's rays
/// are f32: the receiver and the direction carry ~2^-24 relative rounding, which moves a
/// jump by ~1e-7 of the light; 2e-6 L M per jump covers it with the magnification of a
/// nearby occluder.
pub fn sampled_bound(m: f64, len: f64, n: u32, jumps: usize) -> f64 {
    let j = jumps as f64;
    len * m * ((6.0 + 2.0 * j) / n as f64 + 2e-6 * (j + 1.0))
}

/// Visibility jumps inside the light of a visible set: its endpoints strictly inside (0, 1).
pub fn jumps(visible: &[[f64; 2]]) -> usize {
    visible
        .iter()
        .flat_map(|iv| [iv[0], iv[1]])
        .filter(|&s| s > 0.0 && s < 1.0)
        .count()
}
