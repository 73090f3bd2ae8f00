//! Over-dispersion of binned counts and the quasi-likelihood interval it implies. A Poisson
//! (counting-noise) interval assumes the counts in the bins scatter only by Poisson noise about
//! the fitted model; when the bins differ for other reasons (grain-scale heterogeneity of a
//! rock sample), the Pearson statistic X² = Σ (O − E)²/E exceeds its degrees of freedom and the
//! variance of the estimate is larger by the dispersion ĉ = X²/dof (Wedderburn 1974,
//! "Quasi-likelihood functions, generalized linear models, and the Gauss–Newton method",
//! Biometrika 61, 439–447; McCullagh & Nelder, Generalized Linear Models, 2nd ed. 1989, §4.5).
//! Following Burnham & Anderson (Model Selection and Multimodel Inference, 2nd ed. 2002, §6.2),
//! ĉ ≤ 1 is read as no over-dispersion (the Poisson interval stands), and an estimated ĉ > 1
//! scales the standard error by √ĉ with the Student t quantile of dof degrees of freedom, since
//! ĉ itself is estimated from few bins.

use super::lambda::Estimate;
use super::student_t::t95;
use serde::Serialize;

/// 1.96: the two-sided 95 % normal quantile.
const Z95: f64 = 1.959963984540054;

/// How far the bins scatter about the fitted model, and the interval that follows.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Scatter {
    /// Bins compared.
    pub bins: usize,
    /// Pearson X² of the bins against the fit.
    pub pearson_chi2: f64,
    /// bins − fitted parameters.
    pub dof: usize,
    /// ĉ = X²/dof, the variance over the counting variance.
    pub dispersion: f64,
    /// The factor the counting-noise half-width was multiplied by: 1 for ĉ ≤ 1, else
    /// (t95(dof)/1.96) √ĉ.
    pub widening: f64,
    /// The counting-noise (Poisson) interval before widening, 1/m.
    pub counting_low: f64,
    pub counting_high: f64,
}

/// Pearson X² = Σ (O − E)²/E over the bins with E > 0.
pub fn pearson_chi2(observed: &[f64], expected: &[f64]) -> f64 {
    observed
        .iter()
        .zip(expected)
        .filter(|(_, &e)| e > 0.0)
        .map(|(&o, &e)| (o - e) * (o - e) / e)
        .sum()
}

/// The interval of `counting` (a symmetric counting-noise interval value ± half) widened for the
/// scatter X² = `chi2` of `bins` bins about a fit of `parameters` parameters. `None` when the
/// bins leave no degree of freedom to estimate the dispersion from.
pub fn widen(
    counting: &Estimate,
    chi2: f64,
    bins: usize,
    parameters: usize,
) -> Option<(Estimate, Scatter)> {
    let dof = bins.checked_sub(parameters).filter(|&d| d > 0)?;
    let dispersion = chi2 / dof as f64;
    let widening = if dispersion > 1.0 {
        t95(dof as u32) / Z95 * dispersion.sqrt()
    } else {
        1.0
    };
    let half_low = (counting.value - counting.low) * widening;
    let half_high = (counting.high - counting.value) * widening;
    Some((
        Estimate {
            low: counting.value - half_low,
            high: counting.value + half_high,
            ..*counting
        },
        Scatter {
            bins,
            pearson_chi2: chi2,
            dof,
            dispersion,
            widening,
            counting_low: counting.low,
            counting_high: counting.high,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn counting() -> Estimate {
        Estimate {
            value: 100.0,
            low: 80.0,
            high: 120.0,
            count: 50,
        }
    }

    #[test]
    fn no_scatter_beyond_counting_noise_keeps_the_interval() {
        for chi2 in [0.0, 4.0, 8.0] {
            let (e, s) = widen(&counting(), chi2, 10, 2).unwrap();
            assert_eq!(e, counting(), "X² = {chi2}");
            assert_eq!(s.widening, 1.0);
            assert_eq!(s.dof, 8);
        }
    }

    #[test]
    fn over_dispersed_bins_widen_by_t_root_c() {
        // ĉ = 32/8 = 4: half-width 20 · 2 · t95(8)/1.96 = 20 · 2 · 2.306004/1.959964.
        let (e, s) = widen(&counting(), 32.0, 10, 2).unwrap();
        let half = 20.0 * 2.0 * 2.306_004_135 / Z95;
        assert!((s.dispersion - 4.0).abs() < 1e-15);
        assert!((e.high - 100.0 - half).abs() < 1e-5, "{e:?}");
        assert!((100.0 - e.low - half).abs() < 1e-5, "{e:?}");
        assert_eq!((s.counting_low, s.counting_high), (80.0, 120.0));
    }

    #[test]
    fn pearson_counts_only_bins_with_an_expectation() {
        assert_eq!(pearson_chi2(&[3.0, 5.0, 1.0], &[4.0, 4.0, 0.0]), 0.5);
        assert!(widen(&counting(), 1.0, 2, 2).is_none());
    }
}
