//! λ from the rates: the integral over a time window of the rate law ∂σ/∂t = λ u c of the whole
//! sample (PHYSICS.md §1), with the particle flux u c measured from the particles' own travel
//! rather than assumed to be the pore velocity u/φ times the suspended count:
//!
//!     λ = N_retained(t_w) / Σ_i d_i(0, t_w)
//!
//! where N_retained is the net retained count of the interval table at the end t_w of the
//! window and d_i(0, t_w) the axial distance particle i travelled in [0, t_w], each moving at
//! its own mean speed over its transit (`travel`). The window ends at the last interval before
//! the end of the cohort of the other estimators (one pore volume before the end of the record,
//! so that almost every particle in flight during it has a recorded fate) and before any clog.
//! Particles still in flight at the end of the record bound the distance between 0 and their
//! remaining path; the interval (`path_length::lambda_per_distance`) includes that range.

use super::lambda::Estimate;
use super::path_length::lambda_per_distance;
use super::records::IntervalRow;
use super::travel::{travel_during, Transit};
use serde::Serialize;

/// The window the rate estimate integrates over.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RateWindow {
    /// End of the window, s (it starts at 0).
    pub end_s: f64,
    pub end_pore_volumes: f64,
    /// Net retained count at its end (interval table).
    pub retained: u64,
    /// Axial distance travelled by all particles in the window, m: least and most (they differ
    /// by what the particles still in flight at the end of the record may have travelled).
    pub travel_least_m: f64,
    pub travel_most_m: f64,
}

/// λ from the rates over [0, t_w], t_w the last row of `intervals` at or before `window_end`
/// (s) and before the first clogged row (k = 0).
pub fn lambda_from_rates(
    intervals: &[IntervalRow],
    transits: &[Transit],
    window_end: f64,
) -> Result<(Estimate, RateWindow), String> {
    let last = intervals
        .iter()
        .take_while(|r| r.permeability_m2 > 0.0)
        .filter(|r| r.time_s <= window_end)
        .last()
        .ok_or_else(|| {
            "no interval ends before the cohort's end and before the sample clogged: no window for the rates".to_string()
        })?;
    let (least, most) = travel_during(transits, 0.0, last.time_s);
    let window = RateWindow {
        end_s: last.time_s,
        end_pore_volumes: last.pore_volumes,
        retained: last.retained,
        travel_least_m: least,
        travel_most_m: most,
    };
    match lambda_per_distance(last.retained, least, most) {
        Some(e) => Ok((e, window)),
        None => Err(format!(
            "the particles travelled no distance before {:.3} pore volumes: no rate",
            last.pore_volumes
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::post::travel::Outcome;

    fn row(time_s: f64, retained: u64, k: f64) -> IntervalRow {
        IntervalRow {
            time_s,
            pore_volumes: time_s / 2.0,
            injected: 10,
            exited: 0,
            retained,
            in_flight: 10 - retained,
            permeability_m2: k,
            pressure_drop_pa: 1.0,
            painted_voxels: 0,
        }
    }

    fn transit(t0: f64, t1: f64, d: (f64, f64), outcome: Outcome) -> Transit {
        Transit {
            t0,
            t1,
            distance: d,
            outcome,
        }
    }

    #[test]
    fn captures_over_the_window_over_the_particles_own_travel() {
        let intervals = [row(1.0, 1, 1e-12), row(2.0, 3, 1e-12), row(3.0, 4, 1e-12)];
        let transits = [
            // 0.2 mm in [0, 2], fully inside the window
            transit(0.0, 2.0, (2e-4, 2e-4), Outcome::Captured),
            // 0.4 mm over [1, 3]: half of it by t = 2
            transit(1.0, 3.0, (4e-4, 4e-4), Outcome::Left),
            // in flight from 1 to the end (3): half its time in the window, of 0 to 0.4 mm
            transit(1.0, 3.0, (0.0, 4e-4), Outcome::InFlight),
        ];
        let (e, w) = lambda_from_rates(&intervals, &transits, 2.5).unwrap();
        assert_eq!((w.end_s, w.retained), (2.0, 3));
        assert!((w.travel_least_m - 4e-4).abs() < 1e-15);
        assert!((w.travel_most_m - 6e-4).abs() < 1e-15);
        // 3 captures over 0.5 mm (the middle of 0.4–0.6): 6000 /m; Garwood limits for 3 are
        // 0.6187 and 8.7673
        assert!((e.value - 6000.0).abs() < 1e-9, "{e:?}");
        assert!((e.low - 0.618_672 / 6e-4).abs() < 1e-2, "{e:?}");
        assert!((e.high - 8.767_273 / 4e-4).abs() < 1e-1, "{e:?}");
    }

    #[test]
    fn the_window_stops_before_a_clog_and_needs_a_row() {
        let intervals = [row(1.0, 1, 1e-12), row(2.0, 3, 0.0), row(3.0, 4, 1e-12)];
        let transits = [transit(0.0, 2.0, (2e-4, 2e-4), Outcome::Captured)];
        let (_, w) = lambda_from_rates(&intervals, &transits, 10.0).unwrap();
        assert_eq!(w.end_s, 1.0);
        assert!(lambda_from_rates(&intervals, &transits, 0.5).is_err());
    }
}
