//! Histories and profiles read off a run's records: the effluent c_out/c_in against injected
//! pore volumes, the retention profile σ(x) in slices, the bed retention σ(t), the measured rate
//! of entrapment against λ times the particles' own flux, and k(σ) at the flow re-solves. σ is retained particle volume
//! per bulk volume and c suspended particle volume per pore volume (PHYSICS.md §1).

use super::records::{EventRow, FateRecord, IntervalRow};
use super::sample::SampleInfo;
use super::travel::{travel_during, Transit};
use crate::native::dem::Mechanism;
use serde::Serialize;

/// Whether an exit went through the outlet face (downstream half of the sample).
pub fn is_outlet_exit(position: &[f64; 3], sample: &SampleInfo) -> bool {
    position[sample.axis.index()] >= 0.5 * sample.length_m
}

/// c_out/c_in over one bin of injected pore volumes: particle volume that left through the
/// outlet during the bin over the volume injected during it.
#[derive(Clone, Debug, Serialize)]
pub struct EffluentBin {
    pub pv_from: f64,
    pub pv_to: f64,
    pub injected: usize,
    pub exited: usize,
    pub ratio: Option<f64>,
}

/// The effluent history in `bins` equal bins of time from 0 to `t_end`.
pub fn effluent_history(
    events: &[EventRow],
    sample: &SampleInfo,
    t_end: f64,
    bins: usize,
) -> Vec<EffluentBin> {
    let bins = bins.max(1);
    let dt = t_end / bins as f64;
    let mut vin = vec![0.0; bins];
    let mut vout = vec![0.0; bins];
    let mut nin = vec![0; bins];
    let mut nout = vec![0; bins];
    let bin = |t: f64| ((t / dt) as usize).min(bins - 1);
    for e in events {
        let k = bin(e.injected_s);
        vin[k] += e.volume();
        nin[k] += 1;
        if let FateRecord::Exited { time, position } = e.fate {
            if is_outlet_exit(&position, sample) && time <= t_end {
                let k = bin(time);
                vout[k] += e.volume();
                nout[k] += 1;
            }
        }
    }
    (0..bins)
        .map(|k| EffluentBin {
            pv_from: k as f64 * dt / sample.pore_volume_time_s,
            pv_to: (k + 1) as f64 * dt / sample.pore_volume_time_s,
            injected: nin[k],
            exited: nout[k],
            ratio: (vin[k] > 0.0).then(|| vout[k] / vin[k]),
        })
        .collect()
}

/// One slice of the final retention profile.
#[derive(Clone, Debug, Serialize)]
pub struct Slice {
    /// Slice bounds along the flow axis, m.
    pub x_from: f64,
    pub x_to: f64,
    pub retained: usize,
    pub straining: usize,
    pub bridging: usize,
    pub deposition: usize,
    /// Retained particle volume per bulk volume of the slice.
    pub sigma: f64,
}

/// σ(x) of the particles retained at the end, in `slices` equal slices.
pub fn retention_profile(events: &[EventRow], sample: &SampleInfo, slices: usize) -> Vec<Slice> {
    let n = slices.max(1);
    let dx = sample.length_m / n as f64;
    let slice_volume = sample.cross_section_m2 * dx;
    let mut out: Vec<Slice> = (0..n)
        .map(|i| Slice {
            x_from: i as f64 * dx,
            x_to: (i + 1) as f64 * dx,
            retained: 0,
            straining: 0,
            bridging: 0,
            deposition: 0,
            sigma: 0.0,
        })
        .collect();
    for e in events {
        if let FateRecord::Retained {
            position,
            mechanism,
            ..
        } = e.fate
        {
            let x = position[sample.axis.index()].clamp(0.0, sample.length_m);
            let s = &mut out[((x / dx) as usize).min(n - 1)];
            s.retained += 1;
            match mechanism {
                Mechanism::Straining => s.straining += 1,
                Mechanism::Bridging => s.bridging += 1,
                Mechanism::Deposition => s.deposition += 1,
            }
            s.sigma += e.volume() / slice_volume;
        }
    }
    out
}

/// Mean particle volume, m³: of the retained particles, else of all (0 for no particles).
pub fn mean_particle_volume(events: &[EventRow]) -> f64 {
    let mean = |it: Vec<f64>| {
        if it.is_empty() {
            None
        } else {
            Some(it.iter().sum::<f64>() / it.len() as f64)
        }
    };
    let retained: Vec<f64> = events
        .iter()
        .filter(|e| matches!(e.fate, FateRecord::Retained { .. }))
        .map(EventRow::volume)
        .collect();
    mean(retained)
        .or_else(|| mean(events.iter().map(EventRow::volume).collect()))
        .unwrap_or(0.0)
}

/// Bed retention σ(t) of the whole sample at 0 and at the end of every interval: the retained
/// count of the interval table times the mean particle volume, over the bulk volume.
pub fn sigma_history(
    intervals: &[IntervalRow],
    sample: &SampleInfo,
    particle_volume: f64,
) -> Vec<(f64, f64)> {
    std::iter::once((0.0, 0.0))
        .chain(intervals.iter().map(|r| {
            (
                r.time_s,
                r.retained as f64 * particle_volume / sample.bulk_volume(),
            )
        }))
        .collect()
}

/// Mean of the piecewise-linear `history` over [t0, t1] (held constant past its ends).
pub fn mean_over(history: &[(f64, f64)], t0: f64, t1: f64) -> f64 {
    let at = |t: f64| -> f64 {
        let k = history.partition_point(|p| p.0 < t);
        if k == 0 {
            return history.first().map(|p| p.1).unwrap_or(0.0);
        }
        if k == history.len() {
            return history.last().map(|p| p.1).unwrap_or(0.0);
        }
        let (a, b) = (history[k - 1], history[k]);
        a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)
    };
    if t1 <= t0 {
        return at(t0);
    }
    let n = 256;
    (0..n)
        .map(|i| at(t0 + (i as f64 + 0.5) * (t1 - t0) / n as f64))
        .sum::<f64>()
        / n as f64
}

/// The constitutive law checked interval by interval: measured dσ/dt of the whole sample
/// against λ times the particle flux (sample averages of ∂σ/∂t = λuc, where uc is the particle
/// volume flux). The flux is the particles' own: the axial distance they travelled during the
/// interval (`travel::travel_during`, each at its own mean speed) times the particle volume,
/// over the bulk volume and the interval's length, not u c̄ (which assumes they move at u/φ).
#[derive(Clone, Debug, Serialize)]
pub struct RateRow {
    pub time_s: f64,
    pub pore_volumes: f64,
    pub sigma: f64,
    /// Mean suspended concentration over the interval (volume per pore volume).
    pub c_mean: f64,
    /// Axial distance travelled by the particles during the interval, m (particles still in
    /// flight at the end of the record counted at the middle of their possible range).
    pub particle_travel_m: f64,
    /// Measured dσ/dt, 1/s.
    pub measured_dsigma_dt: f64,
    /// λ × particle flux with λ from the effluent, 1/s.
    pub predicted_dsigma_dt: Option<f64>,
}

/// Rows of the rate check, one per interval of the table before the sample clogged.
pub fn rate_check(
    intervals: &[IntervalRow],
    sample: &SampleInfo,
    particle_volume: f64,
    lambda: Option<f64>,
    transits: &[Transit],
) -> Vec<RateRow> {
    let (phi, vb) = (sample.porosity, sample.bulk_volume());
    let mut rows = Vec::new();
    let (mut t0, mut ret0, mut fl0) = (0.0, 0u64, 0u64);
    for r in intervals {
        let dt = r.time_s - t0;
        if dt > 0.0 && r.permeability_m2 > 0.0 {
            let c_mean = 0.5 * (fl0 + r.in_flight) as f64 * particle_volume / (phi * vb);
            let measured = (r.retained as f64 - ret0 as f64) * particle_volume / (vb * dt);
            let (least, most) = travel_during(transits, t0, r.time_s);
            let travel = 0.5 * (least + most);
            rows.push(RateRow {
                time_s: r.time_s,
                pore_volumes: r.pore_volumes,
                sigma: r.retained as f64 * particle_volume / vb,
                c_mean,
                particle_travel_m: travel,
                measured_dsigma_dt: measured,
                predicted_dsigma_dt: lambda.map(|l| l * travel * particle_volume / (vb * dt)),
            });
        }
        (t0, ret0, fl0) = (r.time_s, r.retained, r.in_flight);
    }
    rows
}

/// k/k0 of the pore space after each re-solve against σ, the retained particle volume over the
/// bulk volume at that re-solve (the σ of the DBF model, PHYSICS.md §1, which β is fitted
/// against), and against the voxel volume painted for those particles (less than σ: the parts
/// of particles that overlap solid voxels paint nothing); the clean bed is (0, 1). Clogged rows
/// (k = 0) are left out.
#[derive(Clone, Debug, Serialize)]
pub struct PermeabilityPoint {
    pub time_s: f64,
    pub pore_volumes: f64,
    /// Particles retained (and painted) at this re-solve.
    pub retained: u64,
    pub sigma: f64,
    pub sigma_painted: f64,
    pub k_over_k0: f64,
}

/// The points of the interval table, `particle_volume` the mean retained particle volume, m³.
pub fn permeability_points(
    intervals: &[IntervalRow],
    sample: &SampleInfo,
    particle_volume: f64,
) -> Vec<PermeabilityPoint> {
    let voxel = sample.voxel_size_m.powi(3);
    let mut out = vec![PermeabilityPoint {
        time_s: 0.0,
        pore_volumes: 0.0,
        retained: 0,
        sigma: 0.0,
        sigma_painted: 0.0,
        k_over_k0: 1.0,
    }];
    let mut last_painted = 0;
    for r in intervals {
        if r.painted_voxels != last_painted && r.permeability_m2 > 0.0 {
            out.push(PermeabilityPoint {
                time_s: r.time_s,
                pore_volumes: r.pore_volumes,
                retained: r.retained,
                sigma: r.retained as f64 * particle_volume / sample.bulk_volume(),
                sigma_painted: r.painted_voxels as f64 * voxel / sample.bulk_volume(),
                k_over_k0: r.permeability_m2 / sample.clean_permeability_m2,
            });
            last_painted = r.painted_voxels;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_over_a_linear_history_is_its_midpoint() {
        let h = [(0.0, 0.0), (1.0, 2.0), (2.0, 4.0)];
        assert!((mean_over(&h, 0.5, 1.5) - 2.0).abs() < 1e-12);
        // Held constant past the end: mean of 4 over [2, 3] and the ramp over [1, 2].
        assert!((mean_over(&h, 1.0, 3.0) - 3.5).abs() < 1e-3);
    }
}
