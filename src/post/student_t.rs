//! Two-sided 95 % quantile of Student's t distribution with ν (whole) degrees of freedom, from
//! the closed form of A(t|ν) = P(|T| ≤ t) for integer ν (Abramowitz & Stegun, Handbook of
//! Mathematical Functions, 26.7.3 and 26.7.4), with θ = atan(t/√ν):
//!
//!     ν odd:  A = (2/π) [θ + sin θ (cos θ + (2/3) cos³θ + … + (2·4…(ν−3))/(1·3…(ν−2)) cos^(ν−2) θ)]
//!             (A = 2θ/π for ν = 1)
//!     ν even: A = sin θ [1 + (1/2) cos²θ + (1·3)/(2·4) cos⁴θ + … + (1·3…(ν−3))/(2·4…(ν−2)) cos^(ν−2) θ]

/// P(|T| ≤ √ν tan θ) for T ~ t(ν), θ in [0, π/2).
fn central_probability(theta: f64, nu: u32) -> f64 {
    let (s, c) = theta.sin_cos();
    let c2 = c * c;
    if nu % 2 == 1 {
        // series cos θ Σ_k a_k cos^(2k) θ, a_0 = 1, a_k = a_(k−1) · 2k/(2k+1), k < (ν−1)/2
        let mut term = c;
        let mut sum = 0.0;
        for k in 0..(nu - 1) / 2 {
            if k > 0 {
                term *= c2 * (2 * k) as f64 / (2 * k + 1) as f64;
            }
            sum += term;
        }
        2.0 / std::f64::consts::PI * (theta + s * sum)
    } else {
        // series Σ_k b_k cos^(2k) θ, b_0 = 1, b_k = b_(k−1) · (2k−1)/(2k), k < ν/2
        let mut term = 1.0;
        let mut sum = 0.0;
        for k in 0..nu / 2 {
            if k > 0 {
                term *= c2 * (2 * k - 1) as f64 / (2 * k) as f64;
            }
            sum += term;
        }
        s * sum
    }
}

/// t such that P(|T| ≤ t) = 0.95 for ν ≥ 1 degrees of freedom (bisection on θ).
pub fn t95(nu: u32) -> f64 {
    let nu = nu.max(1);
    let (mut lo, mut hi) = (0.0, std::f64::consts::FRAC_PI_2);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if central_probability(mid, nu) < 0.95 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (nu as f64).sqrt() * (0.5 * (lo + hi)).tan()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_the_tables() {
        // t_{0.975}(ν), e.g. Abramowitz & Stegun Table 26.10, to seven digits; ν → ∞ gives 1.96.
        let table = [
            (1, 12.706_20),
            (2, 4.302_653),
            (3, 3.182_446),
            (4, 2.776_445),
            (5, 2.570_582),
            (8, 2.306_004),
            (20, 2.085_963),
        ];
        for (nu, t) in table {
            assert!((t95(nu) - t).abs() < 1e-5 * t, "ν = {nu}: {}", t95(nu));
        }
        assert!((t95(100_000) - 1.959_99).abs() < 1e-4);
    }
}
