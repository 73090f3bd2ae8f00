//! λ as captures per distance travelled (PHYSICS.md §1): if each particle is caught with
//! probability λ per unit axial distance, the likelihood of k captures over a total distance D
//! travelled by all particles (the captured ones up to their capture point, the others to where
//! they left) is λ^k e^(−λD), so λ̂ = k/D is the maximum-likelihood estimate of an exponential
//! capture distance with censoring, it uses every particle, and its interval is that of a
//! Poisson mean: the exact (Garwood) limits of k over D. The rate estimator has the same form,
//! with the captures and the distance of a time window (`travel::travel_during`), and D known
//! only within bounds when some particles are still in flight.

use super::lambda::Estimate;
use super::poisson::poisson_interval;

/// λ (1/m) from `captures` over an axial distance known to lie in [`least`, `most`] (m): value
/// k / ((least + most)/2), 95 % interval from k_low/most to k_high/least with (k_low, k_high)
/// the exact Poisson limits. `None` without any distance.
pub fn lambda_per_distance(captures: u64, least: f64, most: f64) -> Option<Estimate> {
    if !(least > 0.0 && most >= least && most.is_finite()) {
        return None;
    }
    let (k_low, k_high) = poisson_interval(captures);
    Some(Estimate {
        value: captures as f64 / (0.5 * (least + most)),
        low: k_low / most,
        high: k_high / least,
        count: captures as usize,
    })
}

/// The path-length estimate: `captures` over the total axial distance `distance` (m).
pub fn lambda_from_path_length(captures: u64, distance: f64) -> Option<Estimate> {
    lambda_per_distance(captures, distance, distance)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn captures_over_distance_with_garwoods_limits() {
        // 10 captures over 0.04 m: 250 /m, 95 % from 4.795389/0.04 to 18.39036/0.04
        let e = lambda_from_path_length(10, 0.04).unwrap();
        assert!((e.value - 250.0).abs() < 1e-12);
        assert!((e.low - 4.795_389 / 0.04).abs() < 1e-3, "{e:?}");
        assert!((e.high - 18.390_36 / 0.04).abs() < 1e-3, "{e:?}");
        assert_eq!(e.count, 10);
        // none caught: 0, up to ln 40 / D
        let z = lambda_from_path_length(0, 0.5).unwrap();
        assert_eq!(z.value, 0.0);
        assert!((z.high - 40f64.ln() / 0.5).abs() < 1e-9);
        assert!(lambda_from_path_length(3, 0.0).is_none());
    }

    #[test]
    fn a_distance_known_within_bounds_widens_the_interval() {
        let exact = lambda_from_path_length(100, 1.0).unwrap();
        let bounded = lambda_per_distance(100, 0.9, 1.1).unwrap();
        assert!((bounded.value - 100.0).abs() < 1e-12);
        assert!((bounded.low - exact.low / 1.1).abs() < 1e-9);
        assert!((bounded.high - exact.high / 0.9).abs() < 1e-9);
    }
}
