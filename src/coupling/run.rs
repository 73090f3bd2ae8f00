//! The loop itself: advance, record, paint and re-solve, until the planned pore volumes are
//! injected or the sample clogs.

use super::paint::paint_spheres;
use super::{Balance, FlowSolver, ParticleSolver, ParticleWork, SolvedFlow};
use crate::geom::Axis;
use crate::image::pore_space::{PoreSpace, PoreSpaceError};
use crate::image::voxel::PoreMask;
use crate::native::dem::{ParticleEvent, WallField};
use anyhow::{Context, Result};
use serde::Serialize;

/// When to stop and when to re-solve.
#[derive(Clone, Debug)]
pub struct Schedule {
    pub axis: Axis,
    /// Coupling interval, s.
    pub interval: f64,
    /// Total simulated time, s.
    pub duration: f64,
    /// Retained volume since the last re-solve, as a fraction of the pore volume, that triggers
    /// a re-solve.
    pub flow_update: f64,
    /// Time to inject one pore volume, s (for reporting in pore volumes).
    pub pore_volume_time: f64,
}

/// One row per coupling interval.
#[derive(Clone, Debug, Serialize)]
pub struct IntervalRecord {
    /// End of the interval, s.
    pub time_s: f64,
    pub pore_volumes: f64,
    #[serde(flatten)]
    pub balance: Balance,
    /// Permeability of the current (possibly clogged) pore space, m².
    pub permeability_m2: f64,
    /// Pressure drop needed for the injection rate, Pa.
    pub pressure_drop_pa: f64,
    /// Voxels painted solid by retained particles.
    pub painted_voxels: usize,
}

/// What the loop produced.
#[derive(Debug)]
pub struct CoupledRun {
    pub intervals: Vec<IntervalRecord>,
    pub events: Vec<ParticleEvent>,
    pub flow_solves: usize,
    /// Set when the sample stopped percolating: the time, s.
    pub clogged_at: Option<f64>,
    /// What the particle solver spent.
    pub particle_work: ParticleWork,
}

/// Run the loop from a solved clean flow.
pub fn run_loop(
    clean: &PoreMask,
    schedule: &Schedule,
    flow_solver: &mut dyn FlowSolver,
    mut flow: Box<dyn SolvedFlow>,
    particles: &mut dyn ParticleSolver,
    mut on_interval: impl FnMut(&IntervalRecord),
) -> Result<CoupledRun> {
    let pore_volume = clean.pore.iter().filter(|&&p| p).count() as f64 * clean.voxel_size.powi(3);
    let mut walls =
        WallField::from_mask_closed(clean, schedule.axis).context("particles: pore walls")?;
    let mut events = Vec::new();
    let mut intervals = Vec::new();
    let mut t = 0.0;
    let mut painted_volume = 0.0;
    let mut painted_voxels = 0;
    let mut flow_solves = 1;
    let mut clogged_at = None;
    let steps = (schedule.duration / schedule.interval).ceil().max(1.0) as usize;
    for step in 0..steps {
        let dt = (schedule.duration - t).min(schedule.interval);
        particles.advance(flow.as_ref(), &walls, dt, &mut events)?;
        t = if step + 1 == steps {
            schedule.duration
        } else {
            t + dt
        };
        let retained = particles.retained();
        let retained_volume: f64 = retained
            .iter()
            .map(|(_, r)| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
            .sum();
        if (retained_volume - painted_volume) > schedule.flow_update * pore_volume {
            let (painted, n) = paint_spheres(clean, &retained);
            match PoreSpace::analyse(&painted, schedule.axis) {
                Ok(space) => {
                    flow = flow_solver.solve(&space.fluid)?;
                    flow_solves += 1;
                    walls = WallField::from_mask_closed(&painted, schedule.axis)
                        .context("particles: pore walls after painting")?;
                    particles.flow_changed(flow.as_ref(), &mut events);
                    painted_volume = retained_volume;
                    painted_voxels = n;
                }
                Err(PoreSpaceError::NotPercolating { .. }) => {
                    clogged_at = Some(t);
                }
                Err(e) => return Err(e.into()),
            }
        }
        let record = IntervalRecord {
            time_s: t,
            pore_volumes: t / schedule.pore_volume_time,
            balance: particles.balance(),
            permeability_m2: if clogged_at.is_some() {
                0.0
            } else {
                flow.permeability()
            },
            pressure_drop_pa: if clogged_at.is_some() {
                f64::INFINITY
            } else {
                flow.pressure_drop()
            },
            painted_voxels,
        };
        on_interval(&record);
        intervals.push(record);
        if clogged_at.is_some() {
            break;
        }
    }
    Ok(CoupledRun {
        intervals,
        events,
        flow_solves,
        clogged_at,
        particle_work: particles.work(),
    })
}
