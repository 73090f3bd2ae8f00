//! What the retention profile can tell about λ on a sample of a few grains: the scatter of the
//! slices about the fitted σ(x) ∝ e^(−λx) widens the counting-noise intervals of both profile
//! estimates (quasi-likelihood, `overdispersion`), and a sample with λL below
//! [`PROFILE_MIN_LAMBDA_L`] is flagged as too short for a profile estimate (PHYSICS.md §1: a
//! profile estimate needs λL of order one or more).

use super::found::Found;
use super::lambda::{
    binned_profile_fit, lambda_from_profile, profile_slice_expectation, slice_counts, Estimate,
};
use super::overdispersion::{pearson_chi2, widen, Scatter};
use serde::Serialize;

/// Smallest λL for which the retention profile is taken as a measurement of λ: σ must fall by
/// at least a factor e over the sample for its decay to stand out of the grain-scale scatter
/// of σ between slices.
pub const PROFILE_MIN_LAMBDA_L: f64 = 1.0;

/// Parameters of both profile fits: a level and λ.
const FITTED: usize = 2;

/// The profile likelihood estimate ([`lambda_from_profile`]) with its interval widened for the
/// scatter of the positions counted in `slices` slices about the fit.
pub fn profile_with_scatter(
    x: &[f64],
    length: f64,
    slices: usize,
) -> (Found<Estimate>, Found<Scatter>) {
    let Some(counting) = lambda_from_profile(x, length) else {
        let why = format!(
            "{} capture positions: the profile estimate needs at least two, spread over the sample",
            x.len()
        );
        return (Found::missing(why.clone()), Found::missing(why));
    };
    let observed = slice_counts(x, length, slices);
    let expected = profile_slice_expectation(counting.value, length, slices, x.len() as f64);
    widened(counting, pearson_chi2(&observed, &expected), observed.len())
}

/// The binned slope of ln σ with its interval widened for the slices' scatter about it.
pub fn binned_with_scatter(centres: &[f64], counts: &[f64]) -> (Found<Estimate>, Found<Scatter>) {
    match binned_profile_fit(centres, counts) {
        Some(fit) => widened(fit.estimate, fit.chi2, fit.points),
        None => {
            let why = "fewer than three slices hold a retained particle".to_string();
            (Found::missing(why.clone()), Found::missing(why))
        }
    }
}

fn widened(counting: Estimate, chi2: f64, bins: usize) -> (Found<Estimate>, Found<Scatter>) {
    match widen(&counting, chi2, bins, FITTED) {
        Some((e, s)) => (Found::Value(e), Found::Value(s)),
        None => (
            Found::Value(counting),
            Found::missing(format!(
                "{bins} slices leave no degree of freedom to measure their scatter: the interval counts counting noise only"
            )),
        ),
    }
}

/// Whether the sample is long enough for a profile estimate, judged by λL with λ from an
/// estimator that does not use the profile.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ProfileCheck {
    /// λL with λ from `lambda_from`.
    pub lambda_l: f64,
    pub lambda_from: String,
    /// [`PROFILE_MIN_LAMBDA_L`].
    pub min_lambda_l: f64,
    pub too_short: bool,
    /// The reading, one sentence.
    pub note: String,
}

/// The check for a sample of `length` m, λ (1/m) from the estimator named `from`, and the
/// likelihood profile's scatter (when measured).
pub fn profile_check(
    lambda: f64,
    from: &str,
    length: f64,
    scatter: Option<&Scatter>,
) -> ProfileCheck {
    let lambda_l = lambda * length;
    let too_short = lambda_l < PROFILE_MIN_LAMBDA_L;
    let scatter_text = match scatter {
        Some(s) => format!(
            "the slices scatter {:.1} times the counting noise (dispersion ĉ = {:.1} over {} degrees of freedom)",
            s.dispersion.sqrt(),
            s.dispersion,
            s.dof
        ),
        None => "their scatter could not be measured".into(),
    };
    let note = if lambda <= 0.0 {
        format!("The sample is too short for a profile estimate: the {from} gives λ = {lambda:.0} /m, no decay of σ(x) to measure.")
    } else if too_short {
        format!(
            "The sample is too short for a profile estimate: λL = {lambda_l:.3} (λ from the {from}) is below {PROFILE_MIN_LAMBDA_L}, so σ(x) ∝ e^(−λx) falls by only {:.0} % over the sample while {scatter_text}; its slope measures grain-scale heterogeneity more than filtration, and a sample at least 1/λ = {:.2} mm long ({:.1} times this one) would be needed. The profile estimates are reported with their widened intervals but not used.",
            100.0 * -(-lambda_l).exp_m1(),
            1e3 / lambda,
            1.0 / lambda_l
        )
    } else {
        format!(
            "λL = {lambda_l:.3} (λ from the {from}) is at least {PROFILE_MIN_LAMBDA_L}: σ(x) falls by {:.0} % over the sample and the profile measures λ; {scatter_text}.",
            100.0 * -(-lambda_l).exp_m1()
        )
    };
    ProfileCheck {
        lambda_l,
        lambda_from: from.to_string(),
        min_lambda_l: PROFILE_MIN_LAMBDA_L,
        too_short,
        note,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// `n` positions on [0, L] whose slice counts are exactly the expected counts of
    /// σ ∝ e^(−λx) when those are whole numbers: evenly spaced within each slice.
    fn positions_with_counts(counts: &[usize], length: f64) -> Vec<f64> {
        let dx = length / counts.len() as f64;
        counts
            .iter()
            .enumerate()
            .flat_map(|(i, &c)| (0..c).map(move |j| (i as f64 + (j as f64 + 0.5) / c as f64) * dx))
            .collect()
    }

    #[test]
    fn homogeneous_slices_keep_the_poisson_interval() {
        // Equal counts in every slice: λ = 0, X² = 0, the interval is the Fisher one.
        let length = 1e-3;
        let x = positions_with_counts(&[40; 10], length);
        let (e, s) = profile_with_scatter(&x, length, 10);
        let (e, s) = (e.value().unwrap(), s.value().unwrap());
        let counting = lambda_from_profile(&x, length).unwrap();
        assert_eq!(*e, counting);
        assert!(s.pearson_chi2 < 1e-9, "{s:?}");
        assert_eq!((s.widening, s.dof), (1.0, 8));
    }

    #[test]
    fn heterogeneous_slices_widen_the_interval_by_the_measured_scatter() {
        // The same 400 positions and the same mean (so the same λ), but the slices alternate
        // 10 and 70: the interval widens by t95(8)/1.96 · √(X²/8).
        let length = 1e-3;
        let homogeneous = positions_with_counts(&[40; 10], length);
        let lumpy = positions_with_counts(&[10, 70, 10, 70, 10, 70, 10, 70, 10, 70], length);
        let (h, _) = profile_with_scatter(&homogeneous, length, 10);
        let (l, s) = profile_with_scatter(&lumpy, length, 10);
        let (h, l, s) = (h.value().unwrap(), l.value().unwrap(), s.value().unwrap());
        // counting noise alone: the same interval to rounding (the alternation shifts the
        // mean by a fraction of a slice, so λ moves a little)
        let counting = lambda_from_profile(&lumpy, length).unwrap();
        assert_eq!(
            (s.counting_low, s.counting_high),
            (counting.low, counting.high)
        );
        // X² against the fitted expectation (about 40 per slice): 10 · 30²/40 = 225 at λ = 0
        let expected = profile_slice_expectation(l.value, length, 10, 400.0);
        let observed = slice_counts(&lumpy, length, 10);
        assert!((s.pearson_chi2 - pearson_chi2(&observed, &expected)).abs() < 1e-12);
        assert!((s.pearson_chi2 / 225.0 - 1.0).abs() < 0.05, "{s:?}");
        let factor = 2.306_004_135 / 1.959_963_985 * (s.pearson_chi2 / 8.0).sqrt();
        assert!((s.widening - factor).abs() < 1e-6, "{s:?}");
        let ratio = (l.high - l.low) / (counting.high - counting.low);
        assert!((ratio - s.widening).abs() < 1e-12, "{ratio}: {s:?}");
        assert!((l.high - l.low) > 5.0 * (h.high - h.low), "{h:?} {l:?}");
    }

    #[test]
    fn the_binned_slope_widens_too() {
        let centres: Vec<f64> = (0..10).map(|i| (i as f64 + 0.5) * 1e-4).collect();
        // exact exponential counts 100·2^(−i/3) rounded, then made lumpy
        let smooth: Vec<f64> = (0..10)
            .map(|i| (100.0 * 2f64.powf(-(i as f64) / 3.0)).round())
            .collect();
        let lumpy: Vec<f64> = smooth
            .iter()
            .enumerate()
            .map(|(i, c)| if i % 2 == 0 { c * 3.0 } else { c / 3.0 })
            .collect();
        let (_, s_smooth) = binned_with_scatter(&centres, &smooth);
        let (e, s_lumpy) = binned_with_scatter(&centres, &lumpy);
        assert_eq!(s_smooth.value().unwrap().widening, 1.0);
        let s = s_lumpy.value().unwrap();
        assert!(s.widening > 3.0, "{s:?}");
        let e = e.value().unwrap();
        assert!(((e.high - e.low) / (s.counting_high - s.counting_low) - s.widening).abs() < 1e-9);
    }

    #[test]
    fn widened_intervals_cover_lambda_in_heterogeneous_beds() {
        // Each slice's λ is the mean λ times a log-normal factor (grain-scale heterogeneity,
        // 0.5 in ln): the counting-noise interval of the profile then covers the truth far
        // less than 95 % of the time (0.16 here), the widened one close to 95 % (0.92: the
        // quasi-likelihood takes the slices as scattering independently about the fit, while
        // the flux a slice receives also carries the upstream slices' deviations).
        let (lambda, length, slices) = (1000.0, 2e-3, 10);
        let dx = length / slices as f64;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let trials = 300;
        let (mut hit_counting, mut hit_widened) = (0, 0);
        for _ in 0..trials {
            // the slices' own λ: a particle crossing slice i is caught there with probability
            // 1 − e^(−λ_i Δx)
            let lambdas: Vec<f64> = (0..slices)
                .map(|_| {
                    let g: f64 = (0..12).map(|_| rng.gen::<f64>()).sum::<f64>() - 6.0;
                    lambda * (0.5 * g - 0.125).exp()
                })
                .collect();
            let mut x = Vec::new();
            for _ in 0..4000 {
                for (i, &li) in lambdas.iter().enumerate() {
                    let u: f64 = rng.gen();
                    let d = -(1.0 - u).ln() / li;
                    if d < dx {
                        x.push(i as f64 * dx + d);
                        break;
                    }
                }
            }
            let counting = lambda_from_profile(&x, length).unwrap();
            let (w, _) = profile_with_scatter(&x, length, slices);
            let w = w.value().unwrap();
            hit_counting += (counting.low <= lambda && lambda <= counting.high) as usize;
            hit_widened += (w.low <= lambda && lambda <= w.high) as usize;
        }
        let (c, w) = (
            hit_counting as f64 / trials as f64,
            hit_widened as f64 / trials as f64,
        );
        println!("coverage: counting noise {c}, widened {w}");
        assert!(c < 0.8, "counting-noise coverage {c}");
        assert!(w > 0.9, "widened coverage {w}");
    }

    #[test]
    fn a_sample_a_few_grains_long_is_flagged() {
        let short = profile_check(265.0, "effluent", 3.2e-4, None);
        assert!(short.too_short);
        assert!((short.lambda_l - 0.0848).abs() < 1e-12);
        assert!(short.note.starts_with("The sample is too short for a profile estimate: λL = 0.085 (λ from the effluent) is below 1, so σ(x) ∝ e^(−λx) falls by only 8 % over the sample"), "{}", short.note);
        assert!(
            short
                .note
                .contains("1/λ = 3.77 mm long (11.8 times this one)"),
            "{}",
            short.note
        );
        let long = profile_check(265.0, "effluent", 4e-3, None);
        assert!(!long.too_short && long.lambda_l > 1.0);
        let none = profile_check(0.0, "path length", 4e-3, None);
        assert!(
            none.too_short && !none.note.contains("inf"),
            "{}",
            none.note
        );
    }
}
