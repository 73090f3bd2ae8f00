//! Estimators of the filtration coefficient λ from particle fates (PHYSICS.md §1):
//! from the effluent, λ = −ln(c_out/c_in)/L, and from the retention profile, the decay rate of
//! σ(x) ∝ e^(−λx). Each comes with a 95 % interval from counting statistics alone; the
//! profile's slice-to-slice scatter widens its interval in `profile_scatter`.

use serde::Serialize;

/// 1.96: the two-sided 95 % normal quantile.
pub const Z95: f64 = 1.959963984540054;

/// An estimate with a 95 % interval, 1/m.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Estimate {
    pub value: f64,
    pub low: f64,
    pub high: f64,
    /// Particles the estimate rests on.
    pub count: usize,
}

/// λ from the fraction of decided particles that left through the outlet.
///
/// `exited` and `retained` count particles whose fate is known; the pass fraction p = exited /
/// (exited + retained) is c_out/c_in of a clean bed, so λ = −ln p / L. The interval is Wilson's
/// score interval on p mapped through the same formula. `None` when no particle is decided or
/// none passed (λ unbounded above).
pub fn lambda_from_effluent(exited: usize, retained: usize, length: f64) -> Option<Estimate> {
    let n = exited + retained;
    if n == 0 || exited == 0 || length <= 0.0 {
        return None;
    }
    let p = exited as f64 / n as f64;
    let (lo_p, hi_p) = wilson_interval(exited, n);
    Some(Estimate {
        value: -p.ln() / length,
        low: -hi_p.ln() / length,
        high: -lo_p.max(f64::MIN_POSITIVE).ln() / length,
        count: n,
    })
}

/// Wilson score interval for a binomial proportion k/n at 95 %.
pub fn wilson_interval(k: usize, n: usize) -> (f64, f64) {
    let n_f = n as f64;
    let p = k as f64 / n_f;
    let z2 = Z95 * Z95;
    let centre = (p + z2 / (2.0 * n_f)) / (1.0 + z2 / n_f);
    let half = Z95 / (1.0 + z2 / n_f) * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// Mean of x ~ λ e^(−λx) truncated to [0, L]: 1/λ − L/(e^(λL) − 1) (L/2 at λ = 0).
fn truncated_mean(lambda: f64, length: f64) -> f64 {
    let a = lambda * length;
    if a.abs() < 1e-6 {
        return length * (0.5 - a / 12.0);
    }
    1.0 / lambda - length / a.exp_m1()
}

/// Variance of the same truncated exponential.
fn truncated_variance(lambda: f64, length: f64) -> f64 {
    let a = lambda * length;
    if a.abs() < 1e-4 {
        return length * length / 12.0;
    }
    let e = a.exp();
    1.0 / (lambda * lambda) - length * length * e / ((e - 1.0) * (e - 1.0))
}

/// λ from the capture positions `x` (m from the inlet, all in [0, L]) alone: the maximum
/// likelihood decay rate of σ(x) ∝ e^(−λx) on [0, L], i.e. the λ whose truncated-exponential
/// mean equals the sample mean. Interval from the Fisher information N·Var_λ(x). A negative
/// value means retention grows along the sample (not a clean-bed profile). `None` for fewer
/// than two positions.
pub fn lambda_from_profile(x: &[f64], length: f64) -> Option<Estimate> {
    if x.len() < 2 || length <= 0.0 {
        return None;
    }
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    // truncated_mean decreases monotonically in λ from L (λ → −∞) to 0 (λ → ∞).
    let (mut lo, mut hi) = (-1e4 / length, 1e4 / length);
    if mean <= truncated_mean(hi, length) {
        return None;
    }
    if mean >= truncated_mean(lo, length) {
        return None;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if truncated_mean(mid, length) > mean {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let lambda = 0.5 * (lo + hi);
    let half = Z95 / (x.len() as f64 * truncated_variance(lambda, length)).sqrt();
    Some(Estimate {
        value: lambda,
        low: lambda - half,
        high: lambda + half,
        count: x.len(),
    })
}

/// Expected counts of `n` capture positions in `slices` equal slices of [0, L] under
/// σ(x) ∝ e^(−λx) (λ in 1/m, either sign): n e^(−λ x_i) / Σ_j e^(−λ x_j), x_i the slice starts
/// (the common factor (1 − e^(−λ Δx)) of equal slices cancels).
pub fn profile_slice_expectation(lambda: f64, length: f64, slices: usize, n: f64) -> Vec<f64> {
    let dx = length / slices.max(1) as f64;
    let exponents: Vec<f64> = (0..slices).map(|i| -lambda * i as f64 * dx).collect();
    let top = exponents.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let weights: Vec<f64> = exponents.iter().map(|&a| (a - top).exp()).collect();
    let total: f64 = weights.iter().sum();
    weights.iter().map(|w| n * w / total).collect()
}

/// Capture positions (m, in [0, L]) counted in `slices` equal slices.
pub fn slice_counts(x: &[f64], length: f64, slices: usize) -> Vec<f64> {
    let n = slices.max(1);
    let mut counts = vec![0.0; n];
    for &xi in x {
        counts[((xi / length * n as f64) as usize).min(n - 1)] += 1.0;
    }
    counts
}

/// The weighted least-squares fit of ln(count) against the bin centres behind
/// [`lambda_from_binned_profile`], with its scatter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BinnedFit {
    /// λ = −slope, 1/m, with the counting-noise interval.
    pub estimate: Estimate,
    /// Σ w (ln c − fit)², w = c: the Pearson X² of the counts in the delta-method
    /// approximation Var(ln c) ≈ 1/c.
    pub chi2: f64,
    /// Non-empty bins fitted.
    pub points: usize,
}

/// λ from a binned retention profile: weighted least-squares slope of ln(count) against the bin
/// centres (weights = counts, the inverse Poisson variance of ln count). Empty bins are left out.
pub fn binned_profile_fit(centres: &[f64], counts: &[f64]) -> Option<BinnedFit> {
    let pts: Vec<(f64, f64, f64)> = centres
        .iter()
        .zip(counts)
        .filter(|(_, &c)| c > 0.0)
        .map(|(&x, &c)| (x, c.ln(), c))
        .collect();
    if pts.len() < 3 {
        return None;
    }
    let sw: f64 = pts.iter().map(|p| p.2).sum();
    let mx = pts.iter().map(|p| p.2 * p.0).sum::<f64>() / sw;
    let my = pts.iter().map(|p| p.2 * p.1).sum::<f64>() / sw;
    let sxx: f64 = pts.iter().map(|p| p.2 * (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| p.2 * (p.0 - mx) * (p.1 - my)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let half = Z95 / sxx.sqrt();
    let chi2 = pts
        .iter()
        .map(|p| p.2 * (p.1 - my - slope * (p.0 - mx)).powi(2))
        .sum();
    Some(BinnedFit {
        estimate: Estimate {
            value: -slope,
            low: -slope - half,
            high: -slope + half,
            count: counts.iter().sum::<f64>() as usize,
        },
        chi2,
        points: pts.len(),
    })
}

/// λ from a binned retention profile ([`binned_profile_fit`]) with its counting-noise interval.
pub fn lambda_from_binned_profile(centres: &[f64], counts: &[f64]) -> Option<Estimate> {
    binned_profile_fit(centres, counts).map(|f| f.estimate)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Capture positions drawn from the clean-bed solution: each particle travels an
    /// exponential distance with rate λ; it is retained where it stops inside [0, L] and exits
    /// otherwise (c_out/c_in = e^(−λL), σ ∝ e^(−λx)).
    fn draw(lambda: f64, length: f64, n: usize, seed: u64) -> (usize, Vec<f64>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut exited = 0;
        let mut x = Vec::new();
        for _ in 0..n {
            let u: f64 = rng.gen();
            let d = -(1.0 - u).ln() / lambda;
            if d > length {
                exited += 1;
            } else {
                x.push(d);
            }
        }
        (exited, x)
    }

    #[test]
    fn both_estimators_recover_a_known_lambda_within_two_percent() {
        // The profile carries less information than the effluent at λL ≈ 1 (its 95 % interval
        // is ±6 % at 10⁴ captures), so draw enough records that 2 % is over four σ.
        let length = 4e-3;
        for (seed, lambda) in [(1, 250.0), (2, 250.0), (3, 500.0), (4, 125.0)] {
            let (exited, x) = draw(lambda, length, 1_000_000, seed);
            let e = lambda_from_effluent(exited, x.len(), length).unwrap();
            let p = lambda_from_profile(&x, length).unwrap();
            assert!((e.value / lambda - 1.0).abs() < 0.02, "effluent {e:?}");
            assert!((p.value / lambda - 1.0).abs() < 0.02, "profile {p:?}");
            assert!(e.low < e.value && e.value < e.high);
            assert!(p.low < p.value && p.value < p.high);
        }
    }

    #[test]
    fn intervals_cover_the_truth_about_95_percent_of_the_time() {
        let (lambda, length) = (250.0, 4e-3);
        let trials = 400;
        let (mut hit_e, mut hit_p) = (0, 0);
        for seed in 0..trials {
            let (exited, x) = draw(lambda, length, 500, 1000 + seed);
            let e = lambda_from_effluent(exited, x.len(), length).unwrap();
            let p = lambda_from_profile(&x, length).unwrap();
            hit_e += (e.low <= lambda && lambda <= e.high) as usize;
            hit_p += (p.low <= lambda && lambda <= p.high) as usize;
        }
        // Binomial(400, 0.95): mean 380, sd 4.4; accept 0.92–0.98.
        for (name, hit) in [("effluent", hit_e), ("profile", hit_p)] {
            let cover = hit as f64 / trials as f64;
            assert!((0.92..=0.98).contains(&cover), "{name} coverage {cover}");
        }
    }

    #[test]
    fn binned_slope_agrees_with_the_profile_mle() {
        let (lambda, length) = (250.0, 4e-3);
        let (_, x) = draw(lambda, length, 50_000, 9);
        let bins = 20;
        let dx = length / bins as f64;
        let mut counts = vec![0.0; bins];
        for &xi in &x {
            counts[((xi / dx) as usize).min(bins - 1)] += 1.0;
        }
        let centres: Vec<f64> = (0..bins).map(|i| (i as f64 + 0.5) * dx).collect();
        let b = lambda_from_binned_profile(&centres, &counts).unwrap();
        assert!((b.value / lambda - 1.0).abs() < 0.03, "{b:?}");
    }

    #[test]
    fn slice_expectations_follow_the_exponential_and_sum_to_n() {
        // λ Δx = ln 2: each slice expects half the one before.
        let e = profile_slice_expectation(2f64.ln() / 1e-4, 4e-4, 4, 150.0);
        for (got, want) in e.iter().zip([80.0, 40.0, 20.0, 10.0]) {
            assert!((got - want).abs() < 1e-12, "{e:?}");
        }
        assert_eq!(profile_slice_expectation(0.0, 1.0, 5, 10.0), vec![2.0; 5]);
        // a steep growing profile neither overflows nor loses the total
        let g = profile_slice_expectation(-1e7, 1e-3, 10, 7.0);
        assert!((g.iter().sum::<f64>() - 7.0).abs() < 1e-12 && g[9] > 6.99);
        assert_eq!(
            slice_counts(&[0.0, 0.1, 0.45, 0.5, 1.0], 1.0, 4),
            vec![2.0, 1.0, 1.0, 1.0]
        );
    }

    #[test]
    fn degenerate_records_give_none() {
        assert!(lambda_from_effluent(0, 10, 1e-3).is_none());
        assert!(lambda_from_effluent(0, 0, 1e-3).is_none());
        assert!(lambda_from_profile(&[1e-4], 1e-3).is_none());
        let uniform: Vec<f64> = (0..1000).map(|i| (i as f64 + 0.5) * 1e-6).collect();
        let u = lambda_from_profile(&uniform, 1e-3).unwrap();
        assert!(
            u.value.abs() < u.high - u.value,
            "uniform profile: λ ≈ 0, got {u:?}"
        );
    }
}
