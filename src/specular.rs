//! The glossy term of the light model: a normalised Phong lobe (Lafortune and Willems
//! 1994), integrated exactly over the visible light intervals on the analytic side and
//! evaluated at each light sample on the sampled side.
//!
//! BRDF: `f_s(w) = ks (m + 2) / (2 pi) max(0, r . w)^m`, with r the mirror image of the
//! direction to the eye about the shading normal and m the exponent (`shininess`). The
//! factor (m + 2) / (2 pi) makes the lobe energy-conserving: its directional albedo (the
//! cosine-weighted integral over the hemisphere) is at most ks, and equals it for the view
//! along the normal; with albedo + ks <= 1 per channel the surface reflects at most what it
//! receives. Phong rather than Blinn-Phong because its peak along a light's line has a
//! closed form (below), which the quadrature splits at.
//!
//! The radiance a receiver reflects from one light is `ks * color * S`, with
//!     S = I0 * integral over t of V f(alpha) max(0, n . w) f_lobe(w) / d^2 dt,
//! f_lobe = (m + 2)/(2 pi) max(0, r . w)^m: docs/light-model.md's irradiance integrand times the
//! lobe, over the same visible intervals and the same horizon clip.
//!
//! ## The analytic side
//! Along the light's line (sigma from the foot of the perpendicular, h the distance to the
//! line), put sigma = h tan(phi): then dt / d^2 = dphi / h and w = cos(phi) w_hat + sin(phi) u
//! turns at unit speed in the plane of the receiver and the line, so that n . w, r . w and
//! the tube factor sin(alpha) = cos(phi) are all trigonometric in phi:
//!     S = (I0 / h) * integral of F(cos phi) (n_h cos phi + n_u sin phi)
//!                  (m + 2)/(2 pi) max(0, r_h cos phi + r_u sin phi)^m dphi.
//! The integrand is smooth and bounded, whatever h (twelve decades of distances change the
//! limits, not the integrand). The lobe r . w peaks along the line at sigma* = b_r h^2 /
//! a_r (a_r = r . w_perp > 0). Each visible interval, after the horizon clip and the lobe's
//! own clip (r . w > 0), is split at the foot, at sigma = +-h and at sigma*: on each piece
//! the angle is measured from whichever of the perpendicular or the axis is nearer (so it
//! stays in [0, pi/4] and its sine and cosine keep their relative precision), the width of
//! the piece is `atan(h (b - a) / (h^2 + a b))` (no cancellation for limits of one sign),
//! and adaptive Gauss-Kronrod (7, 15) bisects it, largest error first, until the summed
//! |K15 - G7| estimates are below `REL_TOL` (1e-10) of the piece's integral: a tenfold
//! margin on the stated bound of 1e-9 relative, checked against high-order quadrature in
//! sigma for exponents 1 to 10,000 and h/L from 1e-6 to 1e6 (the tests below).

use std::f64::consts::PI;

use glam::DVec3;

use crate::light::{Emission, Kernel, LightGeometry};

/// Target of the adaptive quadrature: the error estimate relative to the integral. The
/// stated (and tested) bound is 1e-9.
pub const REL_TOL: f64 = 1e-10;
/// Subintervals per piece at most (a guard; the tests need at most a few dozen).
const MAX_SEGMENTS: usize = 2000;

/// The glossy lobe of a receiver: mirror direction and exponent. `Gloss::NONE` (r = 0) is
/// a purely diffuse receiver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gloss {
    /// Unit mirror direction of the view about the shading normal, or zero.
    pub r: DVec3,
    /// Phong exponent m >= 0.
    pub exponent: f64,
}

impl Gloss {
    /// No glossy term.
    pub const NONE: Gloss = Gloss {
        r: DVec3::ZERO,
        exponent: 0.0,
    };

    /// The lobe of a surface with unit shading normal `n` seen from unit direction `wo`
    /// (toward the eye): r = 2 (n . wo) n - wo.
    pub fn mirror(n: DVec3, wo: DVec3, exponent: f64) -> Gloss {
        let r = (2.0 * n.dot(wo) * n - wo).normalize_or_zero();
        Gloss { r, exponent }
    }

    /// True when the receiver has a glossy term.
    #[inline]
    pub fn is_active(&self) -> bool {
        self.r != DVec3::ZERO
    }

    /// The normalised lobe (m + 2)/(2 pi) max(0, r . w)^m toward unit direction w, 0 where
    /// r . w <= 0 for every m: at m = 0 too, where `0^0 = 1` would light the half-space
    /// behind the lobe that the analytic side clips (r . w > 0), so that both sides take the
    /// lobe's limit m -> 0+ (a constant over the half-space it faces).
    #[inline]
    pub fn lobe(&self, w: DVec3) -> f64 {
        let c = self.r.dot(w);
        if !self.is_active() || !(c > 0.0) {
            return 0.0;
        }
        phong_norm(self.exponent) * c.powf(self.exponent)
    }
}

/// The normalisation of the Phong lobe, (m + 2) / (2 pi).
#[inline]
pub fn phong_norm(m: f64) -> f64 {
    (m + 2.0) / (2.0 * PI)
}

/// One receiver seen from one light, for the specular integral.
#[derive(Clone, Copy, Debug)]
pub struct SpecularKernel {
    k: Kernel,
    axis: DVec3,
    /// n . w_hat and r . w_hat (w_hat = w_perp / h), when h > 0.
    n_h: f64,
    r_h: f64,
    /// r . w_perp and r . u.
    a_r: f64,
    b_r: f64,
    n: DVec3,
    gloss: Gloss,
}

impl SpecularKernel {
    /// The kernel of a light at receiver x with unit normal n and lobe `gloss`.
    pub fn new(light: &LightGeometry, x: DVec3, n: DVec3, gloss: Gloss) -> Self {
        let k = Kernel::with_geometry(light, x, n);
        let u = light.axis;
        let xc = x - light.center;
        let w_perp = xc.dot(u) * u - xc;
        let (n_h, r_h) = if k.h > 0.0 {
            let w_hat = w_perp / w_perp.length();
            (n.dot(w_hat), gloss.r.dot(w_hat))
        } else {
            (0.0, 0.0)
        };
        SpecularKernel {
            k,
            axis: u,
            n_h,
            r_h,
            a_r: gloss.r.dot(w_perp),
            b_r: gloss.r.dot(u),
            n,
            gloss,
        }
    }

    /// The integral over the light parameter interval [s0, s1] of f(alpha) max(0, n . w)
    /// f_lobe(w) / d^2 dt, horizon clip included; multiply by I0 for S.
    pub fn integral(&self, s0: f64, s1: f64) -> f64 {
        if !self.gloss.is_active() {
            return 0.0;
        }
        let Some([mut q0, mut q1, _, _]) = self.k.clip_horizon(s0, s1) else {
            return 0.0;
        };
        // The lobe's own clip, r . w > 0, like the horizon's (its numerator is linear).
        if self.b_r == 0.0 {
            if !(self.a_r > 0.0) {
                return 0.0;
            }
        } else {
            let cut = -self.a_r / self.b_r;
            if self.b_r > 0.0 {
                q0 = q0.max(cut);
            } else {
                q1 = q1.min(cut);
            }
        }
        if !(q1 > q0) {
            return 0.0;
        }
        let h = self.k.h;
        if h == 0.0 {
            return self.end_on(q0, q1);
        }
        // Homogeneous of degree -1 in the lengths: evaluated on lengths scaled by a power of
        // two that brings the largest to [1, 2), as the closed forms are.
        let big = h.max(q0.abs()).max(q1.abs());
        let e = (((big.to_bits() >> 52) & 0x7ff) as i32 - 1023).clamp(-1021, 1021);
        let kk = f64::from_bits(((1023 - e) as u64) << 52);
        let (h, q0, q1) = (h * kk, q0 * kk, q1 * kk);
        let mut cuts = [q0, -h, 0.0, h, f64::NAN, q1];
        if self.a_r > 0.0 && self.r_h > 0.0 {
            // The lobe's peak sigma* = b_r h^2 / a_r = h b_r / r_h (a_r = r_h h), in the
            // scaled lengths.
            cuts[4] = h * self.b_r / self.r_h;
        }
        let mut pts: Vec<f64> = cuts
            .into_iter()
            .filter(|c| c.is_finite() && *c >= q0 && *c <= q1)
            .collect();
        pts.sort_by(f64::total_cmp);
        pts.dedup();
        let mut sum = 0.0;
        for w in pts.windows(2) {
            sum += self.piece(h, w[0], w[1]);
        }
        sum * kk
    }

    /// A piece [a, b] within one of the four regions (|sigma| <= h or >= h, either sign),
    /// in scaled lengths: (1/h) times the angle integral.
    fn piece(&self, h: f64, a: f64, b: f64) -> f64 {
        if !(b > a) {
            return 0.0;
        }
        let mid = 0.5 * (a + b);
        // (theta_lo, region): region 0: sigma in [0, h], 1: [-h, 0], 2: >= h, 3: <= -h.
        let (lo, region) = if mid >= 0.0 && mid <= h {
            ((a / h).atan(), 0)
        } else if mid < 0.0 && mid >= -h {
            ((-b / h).atan(), 1)
        } else if mid > h {
            ((h / b).atan(), 2)
        } else {
            ((h / -a).atan(), 3)
        };
        let width = (h * (b - a) / (h * h + a * b)).atan();
        let tube = self.k_emission() == Emission::Tube;
        let m = self.gloss.exponent;
        // An integer exponent (every MTL Ns we have seen, and the README's examples) is
        // raised by repeated squaring, cheaper than powf (docs/performance-log.md, "The
        // glossy term"); its rounding, a few ulps times log2(m), is far below the 1e-9
        // bound.
        let mi = (m == m.round() && m <= i32::MAX as f64).then_some(m as i32);
        let (n_h, n_u, r_h, r_u) = (self.n_h, self.k.b_n, self.r_h, self.b_r);
        let f = |theta: f64| -> f64 {
            let (st, ct) = theta.sin_cos();
            let (c, s) = match region {
                0 => (ct, st),
                1 => (ct, -st),
                2 => (st, ct),
                _ => (st, -ct),
            };
            let cos_n = (n_h * c + n_u * s).max(0.0);
            let cos_r = (r_h * c + r_u * s).max(0.0);
            let e = if tube { c } else { 1.0 };
            let lobe = match mi {
                Some(k) => cos_r.powi(k),
                None => cos_r.powf(m),
            };
            e * cos_n * lobe
        };
        phong_norm(m) * adaptive_gk15(&f, lo, width) / h
    }

    fn k_emission(&self) -> Emission {
        self.k.emission()
    }

    /// A receiver on the light's line beyond an end: w = +-u on the whole interval, which
    /// lies on one side of the receiver (one on the segment receives 0, the convention).
    fn end_on(&self, q0: f64, q1: f64) -> f64 {
        if q0 < 0.0 && q1 > 0.0 || self.k_emission() == Emission::Tube {
            return 0.0;
        }
        let (w, near, far) = if q0 >= 0.0 {
            (self.axis, q0, q1)
        } else {
            (-self.axis, -q1, -q0)
        };
        if !(near > 0.0) {
            return 0.0;
        }
        self.n.dot(w).max(0.0) * self.gloss.lobe(w) * (far - near) / (near * far)
    }

    /// The integral over a set of visible intervals of the light parameter.
    pub fn integral_over(&self, visible: &[[f64; 2]]) -> f64 {
        if !self.gloss.is_active() {
            return 0.0;
        }
        visible.iter().map(|iv| self.integral(iv[0], iv[1])).sum()
    }
}

/// Gauss-Kronrod (7, 15) nodes on [-1, 1] (the non-negative half), QUADPACK's qk15.
const XGK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];
/// Kronrod weights for XGK.
const WGK: [f64; 8] = [
    0.022_935_322_010_529_22,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_2,
    0.140_653_259_715_525_9,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_8,
];
/// Gauss weights for the odd-indexed nodes XGK[1], XGK[3], XGK[5], XGK[7].
const WG: [f64; 4] = [
    0.129_484_966_168_869_7,
    0.279_705_391_489_276_7,
    0.381_830_050_505_118_9,
    0.417_959_183_673_469_4,
];

/// K15 and |K15 - G7| over [a, a + w].
pub fn gk15(f: &dyn Fn(f64) -> f64, a: f64, w: f64) -> (f64, f64) {
    let half = 0.5 * w;
    let c = a + half;
    let mut k = WGK[7] * f(c);
    let mut g = WG[3] * f(c);
    for j in 0..7 {
        let d = half * XGK[j];
        let s = f(c - d) + f(c + d);
        k += WGK[j] * s;
        if j % 2 == 1 {
            g += WG[j / 2] * s;
        }
    }
    (k * half, ((k - g) * half).abs())
}

/// Globally adaptive Gauss-Kronrod over [a, a + w] (w >= 0): bisect the segment of largest
/// error estimate until the summed estimates fall below REL_TOL of the integral (or below
/// 1e-300, for an integral that underflows).
pub fn adaptive_gk15(f: &dyn Fn(f64) -> f64, a: f64, w: f64) -> f64 {
    if !(w > 0.0) {
        return 0.0;
    }
    let (v, e) = gk15(f, a, w);
    // (error, start, width, value)
    let mut segs: Vec<(f64, f64, f64, f64)> = vec![(e, a, w, v)];
    let (mut total, mut err) = (v, e);
    while err > REL_TOL * total.abs() && err > 1e-300 && segs.len() < MAX_SEGMENTS {
        let (i, _) = segs
            .iter()
            .enumerate()
            .max_by(|x, y| x.1 .0.total_cmp(&y.1 .0))
            .expect("at least one segment");
        let (e0, a0, w0, v0) = segs.swap_remove(i);
        let hw = 0.5 * w0;
        let (v1, e1) = gk15(f, a0, hw);
        let (v2, e2) = gk15(f, a0 + hw, hw);
        total += v1 + v2 - v0;
        err += e1 + e2 - e0;
        segs.push((e1, a0, hw, v1));
        segs.push((e2, a0 + hw, hw, v2));
        if segs.len().is_multiple_of(64) {
            // Re-sum now and then: the running sums drift by rounding.
            total = segs.iter().map(|s| s.3).sum();
            err = segs.iter().map(|s| s.0).sum();
        }
    }
    segs.iter().map(|s| s.3).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::LinearLight;

    #[test]
    fn gk15_is_exact_for_polynomials_and_adaptive_for_peaks() {
        // K15 integrates degree 22 exactly; G7 degree 13.
        let (v, _) = gk15(&|x: f64| x.powi(22), 0.0, 1.0);
        assert!((v - 1.0 / 23.0).abs() < 1e-15);
        let (v, e) = gk15(&|x: f64| x.powi(12), -1.0, 2.0);
        assert!((v - 2.0 / 13.0).abs() < 1e-15 && e < 1e-14);
        // A narrow peak: the integral of cos^m over [-pi/2, pi/2] is sqrt(pi) G((m+1)/2) /
        // G(m/2 + 1); for m = 10^4 it is sqrt(2 pi / m) (1 - 1/(4m) + ...).
        let m = 10_000.0;
        let v = adaptive_gk15(&|x: f64| x.cos().powf(m), -PI / 2.0, PI);
        let exact = (2.0 * PI / m).sqrt() * (1.0 - 1.0 / (4.0 * m) + 1.0 / (32.0 * m * m));
        assert!(((v - exact) / exact).abs() < 1e-9, "{v} {exact}");
    }

    // The project's one Gauss-Legendre rule (nodes and weights on [-1, 1]).
    use crate::light::reference::gauss_legendre;

    /// The oracle: 32-point Gauss-Legendre in sigma itself (no change of variable), on
    /// panels graded geometrically toward every point where the integrand has a kink or a
    /// feature (both cuts, the foot, +-h, the lobe's peak) down to 1e-9 of the smaller of h
    /// and the panel's span, evaluating the integrand from the vectors directly.
    fn oracle(l: &LinearLight, x: DVec3, n: DVec3, g: Gloss, s0: f64, s1: f64) -> f64 {
        let gl = gauss_legendre(32);
        let u = l.axis();
        let xc = x - l.center();
        let along = xc.dot(u);
        let w_perp = along * u - xc;
        let h = w_perp.length();
        let sig = |s: f64| (s - 0.5) * l.length() - along;
        let f = |q: f64| {
            let v = w_perp + q * u;
            let d2 = v.length_squared();
            let d = d2.sqrt();
            let w = v / d;
            let e = match l.emission {
                Emission::Isotropic => 1.0,
                Emission::Tube => h / d,
            };
            e * n.dot(w).max(0.0) * g.lobe(w) / d2
        };
        let (q0, q1) = (sig(s0), sig(s1));
        let (a_n, b_n, a_r, b_r) = (n.dot(w_perp), n.dot(u), g.r.dot(w_perp), g.r.dot(u));
        let mut pts = vec![q0, q1, 0.0, h, -h, -a_n / b_n, -a_r / b_r];
        if a_r > 0.0 {
            pts.push(b_r * h * h / a_r);
        }
        let mut pts: Vec<f64> = pts
            .into_iter()
            .filter(|p| p.is_finite() && *p >= q0 && *p <= q1)
            .collect();
        pts.sort_by(f64::total_cmp);
        pts.dedup();
        let panel = |a: f64, b: f64| -> f64 {
            let (c, r) = (0.5 * (a + b), 0.5 * (b - a));
            gl.iter().map(|(t, w)| w * f(c + r * t)).sum::<f64>() * r
        };
        let mut sum = 0.0;
        for w in pts.windows(2) {
            let (a, b) = (w[0], w[1]);
            let mid = 0.5 * (a + b);
            let stop = 1e-9 * h.min(b - a);
            for (from, to) in [(a, mid), (b, mid)] {
                // Panels [from + len 2^-(k+1), from + len 2^-k] toward `from`.
                let len = to - from;
                let mut k = 0;
                loop {
                    let (p, q) = (from + len * 0.5f64.powi(k + 1), from + len * 0.5f64.powi(k));
                    sum += panel(p.min(q), p.max(q));
                    k += 1;
                    if (len * 0.5f64.powi(k)).abs() < stop || k > 80 {
                        let last = from + len * 0.5f64.powi(k);
                        sum += panel(from.min(last), from.max(last));
                        break;
                    }
                }
            }
        }
        sum
    }

    fn unit(v: [f64; 3]) -> DVec3 {
        DVec3::from_array(v).normalize()
    }

    /// The specular integral against the oracle: exponents 0 (the lobe's limit, a constant
    /// over the half-space r . w > 0) and 1 to 10,000 (and a fractional one), receivers at h/L from 1e-6 to 1e6 (twelve decades) beside the light and beyond
    /// its end, lobes aimed at a point of the light and off it, both emission profiles,
    /// whole and partial intervals. The bound asserted is the stated 1e-9 relative.
    #[test]
    fn specular_integral_matches_high_order_quadrature() {
        let mut worst: f64 = 0.0;
        let mut cases = 0;
        for emission in [Emission::Isotropic, Emission::Tube] {
            let l = LinearLight::new(
                DVec3::new(-0.5, 0.0, 0.0),
                DVec3::new(0.5, 0.0, 0.0),
                [1.0; 3],
                1.0,
                emission,
            )
            .unwrap();
            let geom = LightGeometry::of(&l);
            for k in -6..=6 {
                let h = 10f64.powi(k);
                for along in [0.1, -0.45, 0.8] {
                    let x = DVec3::new(along, -0.6 * h, -0.8 * h);
                    for (aim, tilt) in [(0.3, 0.0), (0.9, 0.02), (0.5, 0.3)] {
                        let target = l.point(aim);
                        let to_light = (target - x).normalize();
                        // The lobe aimed at (or beside) a point of the light; the normal
                        // halfway between it and a tilted direction, so that the horizon cut
                        // may fall inside the light.
                        let r = (to_light + DVec3::new(0.0, tilt, -tilt)).normalize();
                        let n = (to_light + unit([0.7, 0.1, 0.2])).normalize();
                        for m in [0.0, 1.0, 2.0, 7.0, 37.5, 100.0, 1000.0, 5000.0, 10000.0] {
                            let g = Gloss { r, exponent: m };
                            let sk = SpecularKernel::new(&geom, x, n, g);
                            for (s0, s1) in [(0.0, 1.0), (0.2, 0.7), (0.85, 0.86)] {
                                let got = sk.integral(s0, s1);
                                let want = oracle(&l, x, n, g, s0, s1);
                                let err = (got - want).abs() / want.abs().max(1e-300);
                                if want > 1e-290 {
                                    worst = worst.max(err);
                                    assert!(
                                        err < 1e-9,
                                        "{emission:?} h {h} along {along} aim {aim} tilt {tilt} m {m} [{s0}, {s1}]: {got} vs {want} ({err:e})"
                                    );
                                    cases += 1;
                                } else {
                                    assert!(got.abs() <= 1e-280, "{got} vs {want}");
                                }
                            }
                        }
                    }
                }
            }
        }
        assert!(cases > 1000, "{cases}");
        eprintln!("specular integral: {cases} cases, worst relative error {worst:e}");
    }

    /// With m = 0 and a lobe that sees the whole light, the specular integral is 1/pi times
    /// the irradiance integral, whose closed forms are independent of the quadrature.
    #[test]
    fn zero_exponent_is_the_closed_form_over_pi() {
        for emission in [Emission::Isotropic, Emission::Tube] {
            let l = LinearLight::new(
                DVec3::new(0.0, 0.0, 1.0),
                DVec3::new(2.0, 0.0, 1.0),
                [1.0; 3],
                1.0,
                emission,
            )
            .unwrap();
            let geom = LightGeometry::of(&l);
            for h in [1e-7, 1e-3, 0.3, 1.0, 30.0, 1e5] {
                for along in [0.5, 2.5, -1.0] {
                    let x = DVec3::new(along, 0.0, 1.0 - h);
                    let n = DVec3::Z;
                    let g = Gloss {
                        r: DVec3::Z,
                        exponent: 0.0,
                    };
                    let s = SpecularKernel::new(&geom, x, n, g).integral(0.0, 1.0);
                    let e = Kernel::with_geometry(&geom, x, n).integral(0.0, 1.0);
                    assert!(
                        ((s - e / PI) / (e / PI)).abs() < 1e-9,
                        "{emission:?} h {h} along {along}: {s} vs {}",
                        e / PI
                    );
                }
            }
        }
    }

    /// The normalised lobe's directional albedo at normal incidence is 1: the cosine-
    /// weighted integral of (m + 2)/(2 pi) cos^m over the hemisphere.
    #[test]
    fn lobe_is_normalised() {
        for m in [1.0, 10.0, 100.0, 1000.0] {
            // integral over theta of 2 pi sin cos (m+2)/(2 pi) cos^m = 1.
            let v = adaptive_gk15(
                &|t: f64| 2.0 * PI * t.sin() * t.cos() * phong_norm(m) * t.cos().powf(m),
                0.0,
                PI / 2.0,
            );
            assert!((v - 1.0).abs() < 1e-9, "{m}: {v}");
        }
    }
}
