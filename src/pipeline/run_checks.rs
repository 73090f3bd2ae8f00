//! results.json → filtration.checks: what every coupled run is held to (the hard cases of
//! issue 8): how it ended (ran to the end, or clogged: k → 0 with the time), no non-finite
//! state, the exact mass balance at every interval, and a bound on the particles' energy.
//!
//! The energy bound: a particle carried by Stokes drag moves at the fluid velocity plus its
//! settling velocity v_s = (ρ_p − ρ_f) g d² / (18 μ) (PHYSICS.md §3); contacts only take energy
//! out (restitution < 1). So the fastest particle's kinetic energy over that of a particle
//! moving at the bound, (v_max / (u_max + v_s))², stays near or below 1 in a sound run; a
//! contact force blowing up (too long a step for the stiffness) shows as a ratio of 100s.
//! [`ENERGY_RATIO_LIMIT`] allows transients (a particle overtaking the local flow after
//! leaving a fast throat) and is what the hard cases assert.

use crate::coupling::run::{CoupledRun, IntervalRecord};
use crate::native::dem::DemParams;
use serde::Serialize;

/// Largest accepted (v_max / (u_max + v_s))²: twice the bound speed.
pub const ENERGY_RATIO_LIMIT: f64 = 4.0;

/// How the run ended and what it was checked for.
#[derive(Clone, Debug, Serialize)]
pub struct RunChecks {
    /// "completed" (the planned pore volumes were injected) or "clogged".
    pub outcome: &'static str,
    /// Clogged: the time the pore space stopped percolating (k = 0), s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clogged_at_s: Option<f64>,
    /// Clogged: pore volumes injected by then.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clogged_at_pore_volumes: Option<f64>,
    /// Pore volumes injected when the run ended.
    pub pore_volumes: f64,
    /// One line saying the above, as the terminal shows it.
    pub message: String,
    /// Any non-finite permeability, pressure drop (before clogging) or particle speed. (A
    /// non-finite particle position or velocity stops the run with an error instead.)
    pub non_finite: bool,
    /// Coupling intervals whose balance was checked.
    pub intervals: usize,
    /// Largest |injected − exited − retained − in flight| over the intervals: 0 when exact.
    pub mass_balance_max_residual: u64,
    /// Fastest particle at any DEM macro-step end, m/s (`None`: the particle solver does not
    /// report it).
    pub max_particle_speed_m_s: Option<f64>,
    /// Bound of the fluid speed over the flows of the run, m/s.
    pub max_fluid_speed_m_s: Option<f64>,
    /// Stokes settling speed of the largest particle, m/s (0 without gravity).
    pub settling_speed_m_s: f64,
    /// (max particle speed / (max fluid speed + settling speed))².
    pub energy_ratio: Option<f64>,
    pub energy_ratio_limit: f64,
    /// energy_ratio ≤ energy_ratio_limit (`None` when unknown).
    pub energy_bounded: Option<bool>,
}

/// Stokes settling speed of the largest particle of `p`, m/s.
pub fn settling_speed(p: &DemParams) -> f64 {
    let g = p.gravity.iter().map(|g| g * g).sum::<f64>().sqrt();
    let d = p.diameter.range().1;
    (p.density - p.fluid_density).abs() * g * d * d / (18.0 * p.fluid_viscosity)
}

/// The checks of a finished loop; `intervals` are all the rows of the run (a resumed run's
/// from its start), `pore_volume_time` s per pore volume.
pub fn check_run(
    run: &CoupledRun,
    intervals: &[IntervalRecord],
    params: &DemParams,
    pore_volume_time: f64,
) -> RunChecks {
    let residual = intervals
        .iter()
        .map(|r| {
            let b = r.balance;
            (b.injected as i128 - (b.exited + b.retained + b.in_flight) as i128).unsigned_abs()
                as u64
        })
        .max()
        .unwrap_or(0);
    let end = intervals.last().map(|r| r.pore_volumes).unwrap_or(0.0);
    let flow_finite = intervals.iter().all(|r| {
        r.permeability_m2.is_finite()
            && (r.permeability_m2 <= 0.0 || r.pressure_drop_pa.is_finite())
    });
    let v_p = run.particle_work.max_particle_speed_m_s;
    let v_s = settling_speed(params);
    let energy_ratio = match (v_p, run.max_fluid_speed_m_s) {
        (Some(v), Some(u)) if u + v_s > 0.0 => Some((v / (u + v_s)).powi(2)),
        _ => None,
    };
    let (outcome, message) = match run.clogged_at {
        Some(t) => (
            "clogged",
            format!(
                "clogged at t = {t:.4e} s after {:.3} PV: no percolating path left (k → 0); the run stopped there",
                t / pore_volume_time
            ),
        ),
        None => ("completed", format!("ran to the end: {end:.3} PV injected")),
    };
    RunChecks {
        outcome,
        clogged_at_s: run.clogged_at,
        clogged_at_pore_volumes: run.clogged_at.map(|t| t / pore_volume_time),
        pore_volumes: end,
        message,
        non_finite: !flow_finite || v_p.is_some_and(|v| !v.is_finite()),
        intervals: intervals.len(),
        mass_balance_max_residual: residual,
        max_particle_speed_m_s: v_p,
        max_fluid_speed_m_s: run.max_fluid_speed_m_s,
        settling_speed_m_s: v_s,
        energy_ratio,
        energy_ratio_limit: ENERGY_RATIO_LIMIT,
        energy_bounded: energy_ratio.map(|e| e <= ENERGY_RATIO_LIMIT),
    }
}

impl RunChecks {
    /// The terminal's lines about them.
    pub fn lines(&self) -> Vec<String> {
        let balance = if self.mass_balance_max_residual == 0 {
            format!("mass balance exact at all {} intervals", self.intervals)
        } else {
            format!(
                "MASS BALANCE OFF by up to {} particles",
                self.mass_balance_max_residual
            )
        };
        let energy = match (
            self.max_particle_speed_m_s,
            self.max_fluid_speed_m_s,
            self.energy_ratio,
        ) {
            (Some(v), Some(u), Some(e)) => format!(
                "fastest particle {v:.3e} m/s against the fluid bound {u:.3e} m/s + settling {:.3e} m/s: energy ratio {e:.3} ({} {})",
                self.settling_speed_m_s,
                if e <= self.energy_ratio_limit { "within" } else { "ABOVE" },
                self.energy_ratio_limit
            ),
            _ => "particle energy not reported by this particle solver".to_string(),
        };
        vec![
            format!(
                "checks: {}; {balance}; {energy}",
                if self.non_finite {
                    "NON-FINITE values"
                } else {
                    "no NaN"
                }
            ),
            format!("outcome: {}", self.message),
        ]
    }
}
