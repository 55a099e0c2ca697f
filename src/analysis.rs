//! Fits of the study's results (docs/model.md §6, §9): the power law E = A λ^b of the resting
//! and threshold energies, and the quadratic form E = E₀ + ½Γ(Δ − Δ₀)² of the energy along the
//! pre-buckled load path (the paper's eq. for the ridge's response to load), with E₀ fixed to
//! the resting energy (the paper's form) or free; and the straight line of the mode slopes
//! dK/dσ̃.

use serde::{Deserialize, Serialize};

/// A least-squares fit of ln y = ln A + b ln x.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PowerFit {
    /// The prefactor A.
    pub prefactor: f64,
    /// The exponent b.
    pub exponent: f64,
    /// Standard error of b from the residuals (NaN with two points: no degrees of freedom).
    pub exponent_stderr: f64,
    /// Root-mean-square residual of ln y.
    pub rms_log_residual: f64,
    /// Number of points fitted.
    pub points: usize,
}

/// Fit y = A x^b by least squares in log–log. None with fewer than two points, a non-positive
/// or non-finite value, or all x equal.
pub fn power_fit(x: &[f64], y: &[f64]) -> Option<PowerFit> {
    let n = x.len();
    if n < 2 || y.len() != n || x.iter().chain(y).any(|v| !(v.is_finite() && *v > 0.0)) {
        return None;
    }
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let nf = n as f64;
    let (mx, my) = (lx.iter().sum::<f64>() / nf, ly.iter().sum::<f64>() / nf);
    let sxx: f64 = lx.iter().map(|a| (a - mx).powi(2)).sum();
    if !(sxx > 0.0) {
        return None;
    }
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let b = sxy / sxx;
    let a = my - b * mx;
    let ss: f64 = lx.iter().zip(&ly).map(|(u, v)| (v - a - b * u).powi(2)).sum();
    let exponent_stderr = if n > 2 { (ss / (nf - 2.0) / sxx).sqrt() } else { f64::NAN };
    Some(PowerFit { prefactor: a.exp(), exponent: b, exponent_stderr, rms_log_residual: (ss / nf).sqrt(), points: n })
}

/// Least-squares line y = a x + b: (a, b); None with fewer than two distinct x.
pub fn linear_fit(x: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let n = x.len() as f64;
    if x.len() < 2 {
        return None;
    }
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let a = sxy / sxx;
    (sxx > 0.0 && a.is_finite()).then_some((a, my - a * mx))
}

/// Least-squares slope dy/dx ([`linear_fit`]).
pub fn slope(x: &[f64], y: &[f64]) -> Option<f64> {
    linear_fit(x, y).map(|f| f.0)
}

/// d ln y / d ln x over the pairs with x > 0 and y > 0 ([`slope`] of the logarithms).
pub fn log_slope(x: &[f64], y: &[f64]) -> Option<f64> {
    let (lx, ly): (Vec<f64>, Vec<f64>) = x.iter().zip(y).filter(|(a, b)| **a > 0.0 && **b > 0.0).map(|(a, b)| (a.ln(), b.ln())).unzip();
    slope(&lx, &ly)
}

/// A least-squares fit of E = E₀ + ½Γ(Δ − Δ₀)².
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct QuadraticFit {
    /// E₀: fitted, or the value it was fixed to.
    pub e0: f64,
    /// Γ, the ridge's stiffness against Δ (κ/X² in the code's units).
    pub gamma: f64,
    /// Δ₀, the offset of the parabola's vertex.
    pub delta0: f64,
    /// Root-mean-square residual of E over the fitted points.
    pub rms: f64,
    /// Whether E₀ was fixed (the paper's form) rather than fitted.
    pub e0_fixed: bool,
    /// Number of points fitted.
    pub points: usize,
}

impl QuadraticFit {
    /// The fitted energy at Δ.
    pub fn energy(&self, delta: f64) -> f64 {
        self.e0 + 0.5 * self.gamma * (delta - self.delta0).powi(2)
    }

    fn with_rms(mut self, delta: &[f64], energy: &[f64]) -> Self {
        let ss: f64 = delta.iter().zip(energy).map(|(&d, &e)| (e - self.energy(d)).powi(2)).sum();
        self.rms = (ss / delta.len() as f64).sqrt();
        self
    }
}

fn valid(delta: &[f64], energy: &[f64], min_points: usize) -> bool {
    delta.len() >= min_points && energy.len() == delta.len() && delta.iter().chain(energy).all(|v| v.is_finite())
}

/// Fit E = E₀ + ½Γ(Δ − Δ₀)² with all three parameters free (a quadratic c₀ + c₁Δ + c₂Δ², solved
/// in Δ scaled to [−1, 1] for conditioning). None with fewer than three points, non-finite
/// values, or a degenerate (flat or collinear) set.
pub fn quadratic_fit(delta: &[f64], energy: &[f64]) -> Option<QuadraticFit> {
    if !valid(delta, energy, 3) {
        return None;
    }
    let scale = delta.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    if !(scale > 0.0) {
        return None;
    }
    let mut a = [[0.0; 3]; 3];
    let mut b = [0.0; 3];
    for (d, e) in delta.iter().zip(energy) {
        let x = d / scale;
        let row = [1.0, x, x * x];
        for i in 0..3 {
            b[i] += row[i] * e;
            for j in 0..3 {
                a[i][j] += row[i] * row[j];
            }
        }
    }
    let c = solve3(a, b)?;
    let (c0, c1, c2) = (c[0], c[1] / scale, c[2] / (scale * scale));
    // No curvature to speak of (collinear data): Γ and Δ₀ are not determined.
    let emax = energy.iter().fold(0.0f64, |m, e| m.max(e.abs())).max(f64::MIN_POSITIVE);
    if !(c[2].abs() > 1e-12 * emax) {
        return None;
    }
    let fit = QuadraticFit {
        e0: c0 - c1 * c1 / (4.0 * c2),
        gamma: 2.0 * c2,
        delta0: -c1 / (2.0 * c2),
        rms: 0.0,
        e0_fixed: false,
        points: delta.len(),
    };
    Some(fit.with_rms(delta, energy))
}

/// Fit E = E₀ + ½Γ(Δ − Δ₀)² with E₀ fixed (the paper's form, E₀ the resting energy). For a given
/// Δ₀ the best Γ is linear least squares; the residual is then minimised over Δ₀ by a scan of
/// [Δ_min − 4 span, Δ_max] followed by golden-section refinement. None with fewer than two points
/// or non-finite values.
pub fn quadratic_fit_fixed_e0(delta: &[f64], energy: &[f64], e0: f64) -> Option<QuadraticFit> {
    if !valid(delta, energy, 2) || !e0.is_finite() {
        return None;
    }
    let (lo, hi) = delta.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &d| (a.min(d), b.max(d)));
    let span = (hi - lo).max(hi.abs().max(lo.abs()) * 1e-3).max(1e-300);
    // Γ and the squared residual for a given Δ₀.
    let at = |d0: f64| -> (f64, f64) {
        let (mut rr, mut ry) = (0.0, 0.0);
        for (&d, &e) in delta.iter().zip(energy) {
            let r = 0.5 * (d - d0).powi(2);
            rr += r * r;
            ry += r * (e - e0);
        }
        let gamma = if rr > 0.0 { ry / rr } else { 0.0 };
        let ss: f64 = delta.iter().zip(energy).map(|(&d, &e)| (e - e0 - gamma * 0.5 * (d - d0).powi(2)).powi(2)).sum();
        (gamma, ss)
    };
    let (a0, b0) = (lo - 4.0 * span, hi);
    let samples = 400;
    let grid = |k: usize| a0 + (b0 - a0) * k as f64 / samples as f64;
    let best = (0..=samples).min_by(|&i, &j| at(grid(i)).1.total_cmp(&at(grid(j)).1))?;
    let (mut a, mut b) = (grid(best.saturating_sub(1)), grid((best + 1).min(samples)));
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..200 {
        let (c, d) = (b - phi * (b - a), a + phi * (b - a));
        if at(c).1 <= at(d).1 {
            b = d;
        } else {
            a = c;
        }
        if (b - a).abs() <= 1e-14 * span {
            break;
        }
    }
    let delta0 = 0.5 * (a + b);
    let (gamma, _) = at(delta0);
    let fit = QuadraticFit { e0, gamma, delta0, rms: 0.0, e0_fixed: true, points: delta.len() };
    Some(fit.with_rms(delta, energy))
}

/// Solve a 3×3 system by Cramer's rule (the normal equations of the quadratic fit).
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d0 = det(a);
    let norm = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    if !(d0.abs() > 1e-13 * norm.powi(3)) {
        return None;
    }
    let mut c = [0.0; 3];
    for k in 0..3 {
        let mut m = a;
        for i in 0..3 {
            m[i][k] = b[i];
        }
        c[k] = det(m) / d0;
    }
    Some(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn power_fit_recovers_known_coefficients() {
        let x = [1.25e-3, 4e-4, 1.25e-4, 4e-5, 1.77e-5];
        let y: Vec<f64> = x.iter().map(|l: &f64| 0.83 * l.powf(-0.32)).collect();
        let f = power_fit(&x, &y).unwrap();
        assert!((f.prefactor - 0.83).abs() < 1e-12 * 0.83, "{f:?}");
        assert!((f.exponent + 0.32).abs() < 1e-12, "{f:?}");
        assert!(f.exponent_stderr < 1e-12 && f.rms_log_residual < 1e-12);
        assert_eq!(f.points, 5);
    }

    #[test]
    fn power_fit_stderr_matches_a_hand_computed_case() {
        // ln y = 0 + 1·ln x with residuals +e, −2e, +e at ln x = −1, 0, 1: b stays 1, the
        // residual sum of squares is 6e², Sxx = 2, so stderr(b) = sqrt(6e²/(3−2)/2) = √3·e.
        let e = 0.01;
        let lx = [-1.0f64, 0.0, 1.0];
        let x: Vec<f64> = lx.iter().map(|v| v.exp()).collect();
        let y: Vec<f64> = lx.iter().zip([e, -2.0 * e, e]).map(|(v, r)| (v + r).exp()).collect();
        let f = power_fit(&x, &y).unwrap();
        assert!((f.exponent - 1.0).abs() < 1e-12);
        assert!((f.exponent_stderr - 3f64.sqrt() * e).abs() < 1e-12, "{f:?}");
    }

    #[test]
    fn power_fit_rejects_bad_input() {
        assert!(power_fit(&[1.0], &[1.0]).is_none());
        assert!(power_fit(&[1.0, 2.0], &[1.0, -1.0]).is_none());
        assert!(power_fit(&[2.0, 2.0], &[1.0, 3.0]).is_none());
        assert!(power_fit(&[1.0, f64::NAN], &[1.0, 2.0]).is_none());
    }

    #[test]
    fn quadratic_fit_recovers_known_coefficients() {
        let (e0, gamma, delta0) = (8.45, 3.2e4, -1.5e-3);
        let d: Vec<f64> = (0..12).map(|k| 1e-3 * k as f64).collect();
        let e: Vec<f64> = d.iter().map(|x| e0 + 0.5 * gamma * (x - delta0).powi(2)).collect();
        let f = quadratic_fit(&d, &e).unwrap();
        assert!((f.e0 - e0).abs() < 1e-9 * e0, "{f:?}");
        assert!((f.gamma - gamma).abs() < 1e-9 * gamma, "{f:?}");
        assert!((f.delta0 - delta0).abs() < 1e-9, "{f:?}");
        assert!(f.rms < 1e-9 && !f.e0_fixed);
    }

    #[test]
    fn quadratic_fit_with_fixed_e0_recovers_known_coefficients() {
        let (e0, gamma, delta0) = (8.45, 3.2e4, -1.5e-3);
        let d: Vec<f64> = (1..10).map(|k| 7e-4 * k as f64).collect();
        let e: Vec<f64> = d.iter().map(|x| e0 + 0.5 * gamma * (x - delta0).powi(2)).collect();
        let f = quadratic_fit_fixed_e0(&d, &e, e0).unwrap();
        assert!(f.e0_fixed && f.e0 == e0);
        assert!((f.gamma - gamma).abs() < 1e-7 * gamma, "{f:?}");
        assert!((f.delta0 - delta0).abs() < 1e-9, "{f:?}");
        assert!(f.rms < 1e-8, "{f:?}");
    }

    #[test]
    fn fixed_e0_fit_differs_from_free_fit_when_the_data_are_not_a_parabola() {
        // E = E₀ + cΔ³ is not of the quadratic form: the free fit moves E₀, the fixed one cannot,
        // and both leave a residual.
        let d: Vec<f64> = (1..10).map(|k| 1e-3 * k as f64).collect();
        let e: Vec<f64> = d.iter().map(|x| 5.0 + 1e7 * x.powi(3)).collect();
        let free = quadratic_fit(&d, &e).unwrap();
        let fixed = quadratic_fit_fixed_e0(&d, &e, 5.0).unwrap();
        assert!(free.rms > 1e-6 && fixed.rms > 1e-6);
        assert!(fixed.rms >= free.rms * (1.0 - 1e-9), "the free fit has one more parameter: {free:?} {fixed:?}");
        assert!((free.e0 - 5.0).abs() > 1e-6);
    }

    #[test]
    fn quadratic_fits_reject_degenerate_input() {
        assert!(quadratic_fit(&[1.0, 2.0], &[1.0, 2.0]).is_none());
        assert!(quadratic_fit(&[0.0, 0.0, 0.0], &[1.0, 2.0, 3.0]).is_none());
        assert!(quadratic_fit(&[1.0, 2.0, 3.0], &[1.0, 2.0, 3.0]).is_none(), "collinear: no curvature");
        assert!(quadratic_fit_fixed_e0(&[1.0], &[1.0], 0.0).is_none());
    }
}
