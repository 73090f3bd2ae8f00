//! Fits of λ(σ) (filling λ0(1 + εσ), Langmuir blocking λ0(1 − σ/σ_max)) and of the damage
//! coefficient β in k0/k = 1 + βσ (PHYSICS.md §1), with standard errors.

use serde::Serialize;

/// Weighted straight line y = a + b x with the parameters' covariance.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Line {
    pub intercept: f64,
    pub slope: f64,
    pub var_intercept: f64,
    pub var_slope: f64,
    pub cov: f64,
    /// χ² of the weighted residuals.
    pub chi2: f64,
    pub points: usize,
}

/// Weighted least squares for y = a + b x with weights w = 1/var(y). `None` for fewer than two
/// points or no spread in x.
pub fn weighted_line(x: &[f64], y: &[f64], w: &[f64]) -> Option<Line> {
    let n = x.len();
    if n < 2 || y.len() != n || w.len() != n {
        return None;
    }
    let (mut s, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        s += w[i];
        sx += w[i] * x[i];
        sy += w[i] * y[i];
        sxx += w[i] * x[i] * x[i];
        sxy += w[i] * x[i] * y[i];
    }
    let det = s * sxx - sx * sx;
    if det <= 0.0 || !det.is_finite() {
        return None;
    }
    let a = (sxx * sy - sx * sxy) / det;
    let b = (s * sxy - sx * sy) / det;
    let chi2 = (0..n).map(|i| w[i] * (y[i] - a - b * x[i]).powi(2)).sum();
    Some(Line {
        intercept: a,
        slope: b,
        var_intercept: sxx / det,
        var_slope: s / det,
        cov: -sx / det,
        chi2,
        points: n,
    })
}

/// Which form of λ(σ) the data support.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LambdaTrend {
    /// λ grows with σ (ε > 0 by more than two standard errors): filling.
    Filling,
    /// λ falls with σ: Langmuir blocking.
    Blocking,
    /// No slope distinguishable from zero at two standard errors.
    Constant,
}

/// λ(σ) fitted to windows of (σ, λ ± sd).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LambdaOfSigmaFit {
    /// λ0, 1/m, and its standard error.
    pub lambda0: f64,
    pub lambda0_se: f64,
    /// ε of λ0(1 + εσ) and its standard error (first-order propagation).
    pub epsilon: f64,
    pub epsilon_se: f64,
    /// σ_max of λ0(1 − σ/σ_max) (= −1/ε), meaningful only when blocking.
    pub sigma_max: Option<f64>,
    pub sigma_max_se: Option<f64>,
    /// Slope over its standard error.
    pub slope_significance: f64,
    pub trend: LambdaTrend,
    /// χ² per degree of freedom of the straight-line fit (≈ 1 when the form and the errors fit).
    pub reduced_chi2: f64,
}

/// Fit λ = λ0 + λ0 ε σ to windows; `lambda_sd` are the windows' standard deviations.
///
/// Both published forms are straight lines in σ (Langmuir is ε = −1/σ_max), so one weighted
/// line gives both; which one applies is the sign of the slope, accepted when it exceeds two
/// standard errors.
pub fn fit_lambda_of_sigma(
    sigma: &[f64],
    lambda: &[f64],
    lambda_sd: &[f64],
) -> Option<LambdaOfSigmaFit> {
    let w: Vec<f64> = lambda_sd
        .iter()
        .map(|s| 1.0 / (s * s).max(1e-300))
        .collect();
    let line = weighted_line(sigma, lambda, &w)?;
    let (a, b) = (line.intercept, line.slope);
    if a == 0.0 {
        return None;
    }
    let epsilon = b / a;
    // Var(b/a) ≈ (1/a²)Var(b) + (b²/a⁴)Var(a) − 2(b/a³)Cov(a, b).
    let epsilon_var = line.var_slope / (a * a) + b * b / a.powi(4) * line.var_intercept
        - 2.0 * b / a.powi(3) * line.cov;
    let significance = b / line.var_slope.sqrt();
    let trend = if significance > 2.0 {
        LambdaTrend::Filling
    } else if significance < -2.0 {
        LambdaTrend::Blocking
    } else {
        LambdaTrend::Constant
    };
    let (sigma_max, sigma_max_se) = if b < 0.0 {
        // σ_max = −a/b; Var ≈ Var(a)/b² + a²Var(b)/b⁴ − 2a Cov/b³.
        let var = line.var_intercept / (b * b) + a * a * line.var_slope / b.powi(4)
            - 2.0 * a * line.cov / b.powi(3);
        (Some(-a / b), Some(var.max(0.0).sqrt()))
    } else {
        (None, None)
    };
    let dof = line.points.saturating_sub(2).max(1) as f64;
    Some(LambdaOfSigmaFit {
        lambda0: a,
        lambda0_se: line.var_intercept.sqrt(),
        epsilon,
        epsilon_se: epsilon_var.max(0.0).sqrt(),
        sigma_max,
        sigma_max_se,
        slope_significance: significance,
        trend,
        reduced_chi2: line.chi2 / dof,
    })
}

/// β fitted to k0/k − 1 = βσ through the origin.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BetaFit {
    pub beta: f64,
    pub beta_se: f64,
    pub points: usize,
}

/// Least squares of y = k0/k − 1 against σ through the origin; the standard error from the
/// residual scatter (None for no point with σ > 0).
pub fn fit_beta(sigma: &[f64], k_over_k0: &[f64]) -> Option<BetaFit> {
    let pts: Vec<(f64, f64)> = sigma
        .iter()
        .zip(k_over_k0)
        .filter(|(&s, &k)| s > 0.0 && k > 0.0)
        .map(|(&s, &k)| (s, 1.0 / k - 1.0))
        .collect();
    if pts.is_empty() {
        return None;
    }
    let sxx: f64 = pts.iter().map(|p| p.0 * p.0).sum();
    let sxy: f64 = pts.iter().map(|p| p.0 * p.1).sum();
    let beta = sxy / sxx;
    let n = pts.len();
    let beta_se = if n > 1 {
        let rss: f64 = pts.iter().map(|p| (p.1 - beta * p.0).powi(2)).sum();
        (rss / (n - 1) as f64 / sxx).sqrt()
    } else {
        f64::NAN
    };
    Some(BetaFit {
        beta,
        beta_se,
        points: n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr_free::normal;

    /// Box–Muller normal draws (no extra crate).
    mod rand_distr_free {
        use rand::Rng;
        pub fn normal(rng: &mut impl Rng) -> f64 {
            let u1: f64 = rng.gen::<f64>().max(1e-300);
            let u2: f64 = rng.gen();
            (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
        }
    }

    #[test]
    fn filling_fit_recovers_epsilon_within_its_interval() {
        // Windows of λ(σ) = λ0(1 + εσ) with normal noise; the 95 % interval (±1.96 se) must
        // hold ε in about 95 % of 400 independent data sets.
        let (lambda0, epsilon, noise) = (200.0, 500.0, 4.0);
        let sigma: Vec<f64> = (0..12).map(|i| i as f64 * 2e-4).collect();
        let sd = vec![noise; sigma.len()];
        let trials = 400;
        let mut covered = 0;
        for seed in 0..trials {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let lambda: Vec<f64> = sigma
                .iter()
                .map(|s| lambda0 * (1.0 + epsilon * s) + noise * normal(&mut rng))
                .collect();
            let fit = fit_lambda_of_sigma(&sigma, &lambda, &sd).unwrap();
            assert_eq!(fit.trend, LambdaTrend::Filling);
            assert!(fit.sigma_max.is_none());
            covered += ((fit.epsilon - epsilon).abs() <= 1.96 * fit.epsilon_se) as usize;
        }
        let coverage = covered as f64 / trials as f64;
        assert!((0.92..=0.98).contains(&coverage), "coverage {coverage}");
    }

    #[test]
    fn blocking_fit_gives_sigma_max() {
        let (lambda0, sigma_max) = (200.0, 5e-3);
        let sigma: Vec<f64> = (0..10).map(|i| i as f64 * 3e-4).collect();
        let lambda: Vec<f64> = sigma
            .iter()
            .map(|s| lambda0 * (1.0 - s / sigma_max))
            .collect();
        let sd = vec![1.0; sigma.len()];
        let fit = fit_lambda_of_sigma(&sigma, &lambda, &sd).unwrap();
        assert_eq!(fit.trend, LambdaTrend::Blocking);
        assert!((fit.sigma_max.unwrap() / sigma_max - 1.0).abs() < 1e-9);
    }

    #[test]
    fn beta_through_the_origin() {
        let beta = 150.0;
        let sigma = [0.0, 1e-3, 2e-3, 4e-3];
        let k: Vec<f64> = sigma.iter().map(|s| 1.0 / (1.0 + beta * s)).collect();
        let fit = fit_beta(&sigma, &k).unwrap();
        assert!((fit.beta / beta - 1.0).abs() < 1e-12);
        assert_eq!(fit.points, 3);
    }
}
