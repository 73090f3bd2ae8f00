//! How far and how fast the particles travelled, from their own records: each particle's axial
//! distance inside the sample from where it was injected to where its fate was decided, and its
//! time in flight. These are what the path-length and rate estimators of λ need in place of the
//! pore velocity u/φ: particles do not move at u/φ (in rock the ones that cross go through the
//! fast paths), PHYSICS.md §1.

use super::records::{EventRow, FateRecord};
use super::sample::SampleInfo;
use serde::Serialize;

/// How a particle's travel ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    Captured,
    /// Left the sample (through the outlet or any other face).
    Left,
    /// Still in the sample at the end of the record.
    InFlight,
}

/// One particle's travel along the flow axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transit {
    /// Injection time, s.
    pub t0: f64,
    /// Time its fate was decided, s; the end of the record for a particle in flight.
    pub t1: f64,
    /// Axial distance travelled inside the sample, m, as (least, most): the same number for a
    /// decided particle (fate position clamped to [0, L] less the injection position, at least
    /// 0), (0, L − x0) for one still in flight (its position is not recorded).
    pub distance: (f64, f64),
    pub outcome: Outcome,
}

/// The transits of `events` up to `t_end` (s). Injection positions come from the record; a
/// record without them (an events.csv from before they were kept) measures from the inlet face.
pub fn transits(events: &[EventRow], sample: &SampleInfo, t_end: f64) -> Vec<Transit> {
    let (axis, length) = (sample.axis.index(), sample.length_m);
    events
        .iter()
        .map(|e| {
            let x0 = e
                .injected_position
                .map(|p| p[axis].clamp(0.0, length))
                .unwrap_or(0.0);
            let decided = |time: f64, position: [f64; 3], outcome| {
                let d = (position[axis].clamp(0.0, length) - x0).max(0.0);
                Transit {
                    t0: e.injected_s,
                    t1: time,
                    distance: (d, d),
                    outcome,
                }
            };
            match e.fate {
                FateRecord::Retained { time, position, .. } => {
                    decided(time, position, Outcome::Captured)
                }
                FateRecord::Exited { time, position } => decided(time, position, Outcome::Left),
                FateRecord::InFlight => Transit {
                    t0: e.injected_s,
                    t1: t_end.max(e.injected_s),
                    distance: (0.0, length - x0),
                    outcome: Outcome::InFlight,
                },
            }
        })
        .collect()
}

/// Axial distance travelled by all particles during [a, b] (s), m, as (least, most): each
/// particle is taken to move at its own mean speed over its transit, so it contributes its
/// distance times the share of its time in flight that falls in [a, b].
pub fn travel_during(transits: &[Transit], a: f64, b: f64) -> (f64, f64) {
    let mut sum = (0.0, 0.0);
    for t in transits {
        let share = if t.t1 > t.t0 {
            ((t.t1.min(b) - t.t0.max(a)) / (t.t1 - t.t0)).max(0.0)
        } else if a < t.t0 && t.t0 <= b {
            1.0
        } else {
            0.0
        };
        sum.0 += share * t.distance.0;
        sum.1 += share * t.distance.1;
    }
    sum
}

/// The decided particles' travel, for the record (results.json → lambda.travel).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TravelSummary {
    /// Decided particles summed over.
    pub decided: usize,
    /// Of them, captured.
    pub captured: usize,
    /// Σ axial distance, m.
    pub distance_m: f64,
    /// Σ time in flight, s.
    pub particle_time_s: f64,
    /// Σ distance / Σ time: their mean axial speed weighted by time in flight, m/s.
    pub mean_axial_speed_m_s: f64,
    /// That speed over the pore velocity u/φ.
    pub speed_over_pore_velocity: f64,
    /// Median time in flight of the particles that left through the outlet (after more than
    /// half the sample), pore volumes.
    pub median_crossing_pore_volumes: Option<f64>,
    /// Pe = 2 τ̄²/var(τ) of those crossing times τ (at least three): the dispersion a 1D
    /// advection–dispersion model needs for their spread (`dbf_solver`, module doc).
    pub crossing_peclet: Option<f64>,
    /// Where the distances start: the recorded injection positions, or the inlet face.
    pub measured_from: &'static str,
}

/// Sum the decided transits for which `keep` holds.
pub fn summary(
    transits: &[Transit],
    keep: impl Fn(&Transit) -> bool,
    sample: &SampleInfo,
    injection_recorded: bool,
) -> TravelSummary {
    let decided: Vec<&Transit> = transits
        .iter()
        .filter(|t| t.outcome != Outcome::InFlight && keep(t))
        .collect();
    let distance: f64 = decided.iter().map(|t| t.distance.0).sum();
    let time: f64 = decided.iter().map(|t| t.t1 - t.t0).sum();
    let speed = if time > 0.0 { distance / time } else { 0.0 };
    let mut crossing: Vec<f64> = decided
        .iter()
        .filter(|t| t.outcome == Outcome::Left && t.distance.0 > 0.5 * sample.length_m)
        .map(|t| (t.t1 - t.t0) / sample.pore_volume_time_s)
        .collect();
    crossing.sort_by(f64::total_cmp);
    let median = (!crossing.is_empty()).then(|| {
        let n = crossing.len();
        if n % 2 == 1 {
            crossing[n / 2]
        } else {
            0.5 * (crossing[n / 2 - 1] + crossing[n / 2])
        }
    });
    let crossing_peclet = (crossing.len() >= 3).then(|| {
        let n = crossing.len() as f64;
        let mean = crossing.iter().sum::<f64>() / n;
        let var = crossing.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / (n - 1.0);
        if var > 0.0 {
            2.0 * mean * mean / var
        } else {
            f64::INFINITY
        }
    });
    TravelSummary {
        decided: decided.len(),
        captured: decided
            .iter()
            .filter(|t| t.outcome == Outcome::Captured)
            .count(),
        distance_m: distance,
        particle_time_s: time,
        mean_axial_speed_m_s: speed,
        speed_over_pore_velocity: speed * sample.porosity / sample.darcy_velocity_m_s,
        median_crossing_pore_volumes: median,
        crossing_peclet: crossing_peclet.filter(|p| p.is_finite()),
        measured_from: if injection_recorded {
            "the recorded injection positions"
        } else {
            "the inlet face (this events.csv has no injection positions)"
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Axis;
    use crate::native::dem::Mechanism;

    pub(crate) fn sample() -> SampleInfo {
        SampleInfo {
            name: "s".into(),
            axis: Axis::Y,
            length_m: 1e-3,
            cross_section_m2: 1e-6,
            voxel_size_m: 1e-5,
            porosity: 0.25,
            darcy_velocity_m_s: 1e-4,
            concentration: 1e-3,
            pore_volume_time_s: 2.5,
            planned_pore_volumes: 4.0,
            clean_permeability_m2: 1e-12,
            plan_sha256: None,
        }
    }

    fn row(id: u64, t0: f64, y0: Option<f64>, fate: FateRecord) -> EventRow {
        EventRow {
            id,
            diameter: 1e-5,
            injected_s: t0,
            injected_position: y0.map(|y| [0.3, y, 0.2]),
            fate,
        }
    }

    #[test]
    fn distances_run_from_the_injection_point_to_the_fate_inside_the_sample() {
        let s = sample();
        let events = [
            // caught 0.4 mm in after 1 s
            row(
                0,
                0.0,
                Some(1e-5),
                FateRecord::Retained {
                    time: 1.0,
                    position: [0.0, 4.1e-4, 0.0],
                    mechanism: Mechanism::Bridging,
                },
            ),
            // left through the outlet (just past L): counted to L
            row(
                1,
                1.0,
                Some(1e-5),
                FateRecord::Exited {
                    time: 2.0,
                    position: [0.0, 1.0002e-3, 0.0],
                },
            ),
            // back out through the inlet: no distance
            row(
                2,
                1.0,
                Some(1e-5),
                FateRecord::Exited {
                    time: 1.5,
                    position: [0.0, -1e-6, 0.0],
                },
            ),
            // old record: from the inlet face
            row(
                3,
                2.0,
                None,
                FateRecord::Retained {
                    time: 3.0,
                    position: [0.0, 2e-4, 0.0],
                    mechanism: Mechanism::Straining,
                },
            ),
            row(4, 3.0, Some(1e-5), FateRecord::InFlight),
        ];
        let t = transits(&events, &s, 4.0);
        let d: Vec<(f64, f64)> = t.iter().map(|t| t.distance).collect();
        assert_eq!(
            d,
            vec![
                (4.1e-4 - 1e-5, 4.1e-4 - 1e-5),
                (1e-3 - 1e-5, 1e-3 - 1e-5),
                (0.0, 0.0),
                (2e-4, 2e-4),
                (0.0, 1e-3 - 1e-5)
            ]
        );
        assert_eq!((t[4].t1, t[4].outcome), (4.0, Outcome::InFlight));
        // over [0.5, 1.5]: half of particle 0 (0.2 mm), half of particle 1 (0.495 mm) and
        // nothing of particle 2 (no distance)
        let (lo, hi) = travel_during(&t, 0.5, 1.5);
        assert!((lo - 0.5 * (4e-4 + 9.9e-4)).abs() < 1e-15 && lo == hi);
        // over [3, 4] the particle in flight adds between nothing and all its remaining path
        let (lo, hi) = travel_during(&t, 3.0, 4.0);
        assert_eq!((lo, hi), (0.0, 1e-3 - 1e-5));

        let sum = summary(&t, |_| true, &s, true);
        assert_eq!((sum.decided, sum.captured), (4, 2));
        let distance = 4e-4 + 9.9e-4 + 0.0 + 2e-4;
        assert!((sum.distance_m - distance).abs() < 1e-15);
        assert_eq!(sum.particle_time_s, 3.5);
        // u/φ = 4e-4 m/s
        assert!((sum.speed_over_pore_velocity - distance / 3.5 / 4e-4).abs() < 1e-12);
        // one outlet crossing, of 1 s = 0.4 pore volumes
        assert_eq!(sum.median_crossing_pore_volumes, Some(0.4));
    }
}
