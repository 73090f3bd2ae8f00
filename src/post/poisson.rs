//! The exact (Garwood 1936) two-sided 95 % interval for the mean μ of a Poisson count k:
//! μ_low solves P(X ≥ k | μ_low) = 0.025 (0 for k = 0) and μ_high solves P(X ≤ k | μ_high) =
//! 0.025, with P(X ≤ k | μ) = Σ_{j ≤ k} e^(−μ) μ^j / j!. Garwood, "Fiducial limits for the
//! Poisson distribution", Biometrika 28 (1936) 437–442; the limits equal the χ² quantiles
//! χ²_{2k}(0.025)/2 and χ²_{2k+2}(0.975)/2.

/// Tail probability of each side.
const TAIL: f64 = 0.025;

/// P(X ≤ k) for X ~ Poisson(μ), summed in logarithms so that neither e^(−μ) nor μ^k
/// under- or overflows.
pub fn poisson_cdf(k: u64, mu: f64) -> f64 {
    if mu <= 0.0 {
        return 1.0;
    }
    let ln_mu = mu.ln();
    // ln p_j = −μ + j ln μ − ln j!, from j = k downwards (ln j! − ln (j−1)! = ln j).
    let ln_fact_k: f64 = (2..=k).map(|j| (j as f64).ln()).sum();
    let mut ln_p = -mu + k as f64 * ln_mu - ln_fact_k;
    let mut peak = ln_p;
    let mut terms = Vec::new();
    let mut j = k;
    loop {
        terms.push(ln_p);
        peak = peak.max(ln_p);
        // below the mode the terms only fall: stop once they are negligible
        if j == 0 || ((j as f64) < mu && ln_p < peak - 50.0) {
            break;
        }
        ln_p += (j as f64).ln() - ln_mu;
        j -= 1;
    }
    let sum: f64 = terms.iter().map(|&t| (t - peak).exp()).sum();
    (peak + sum.ln()).exp().min(1.0)
}

/// The μ in [lo, hi] where the decreasing function `f` crosses `target`, by bisection.
fn solve_decreasing(f: impl Fn(f64) -> f64, target: f64, mut lo: f64, mut hi: f64) -> f64 {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-15 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// Exact 95 % interval (μ_low, μ_high) for the mean of a Poisson count `k`.
pub fn poisson_interval(k: u64) -> (f64, f64) {
    let kf = k as f64;
    let top = kf + 20.0 * (kf + 1.0).sqrt() + 20.0;
    let high = solve_decreasing(|mu| poisson_cdf(k, mu), TAIL, 0.0, top);
    let low = if k == 0 {
        0.0
    } else {
        // P(X ≥ k | μ) = 1 − P(X ≤ k − 1 | μ) rises with μ.
        solve_decreasing(|mu| poisson_cdf(k - 1, mu), 1.0 - TAIL, 0.0, top)
    };
    (low, high)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cdf_matches_direct_sums() {
        // e^(−2)(1 + 2 + 2) and e^(−0.5)
        assert!((poisson_cdf(2, 2.0) - 5.0 * (-2.0f64).exp()).abs() < 1e-15);
        assert!((poisson_cdf(0, 0.5) - (-0.5f64).exp()).abs() < 1e-15);
        // a large count far from the mean does not under- or overflow
        assert!(poisson_cdf(10_000, 9_000.0) > 1.0 - 1e-15);
        assert!(poisson_cdf(10_000, 11_000.0) < 1e-15);
        assert!((poisson_cdf(10_000, 10_000.0) - 0.5).abs() < 0.01);
    }

    #[test]
    fn intervals_match_garwoods_table() {
        // k = 0: (0, ln 40); others χ²_{2k}(0.025)/2 and χ²_{2k+2}(0.975)/2
        // to seven digits.
        let cases = [
            (0, 0.0, 40f64.ln()),
            (1, 0.025_317_81, 5.571_643),
            (2, 0.242_209_3, 7.224_688),
            (10, 4.795_389, 18.390_36),
            (100, 81.363_99, 121.626_8),
        ];
        for (k, lo, hi) in cases {
            let (l, h) = poisson_interval(k);
            assert!((l - lo).abs() <= 1e-6 * lo.max(1.0), "k = {k}: low {l}");
            assert!((h - hi).abs() <= 1e-6 * hi, "k = {k}: high {h}");
        }
    }
}
