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
    /// The particles' walls are on a grid this many times finer than the image, from the
    /// smoothed pore space (`WallField::from_mask_refined`); 1: the image grid.
    pub wall_refine: usize,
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
    /// Largest fluid-speed bound ([`SolvedFlow::max_speed`]) of the flows this loop used (a
    /// resumed loop: since the resume), m/s; `None` when the flow solver does not tell.
    pub max_fluid_speed_m_s: Option<f64>,
}

/// The loop's own progress: with the solvers' states (`save_state`), all a resumed run needs.
#[derive(Clone, Debug)]
pub struct LoopState {
    /// Coupling intervals done.
    pub step: usize,
    /// Simulated time, s.
    pub time: f64,
    /// Retained particle volume when the pore space was last painted, m³.
    pub painted_volume: f64,
    pub painted_voxels: usize,
    /// Spheres (centre m, radius m) painted at the last re-solve.
    pub painted: Vec<([f64; 3], f64)>,
    pub flow_solves: usize,
    pub clogged_at: Option<f64>,
    pub events: Vec<ParticleEvent>,
    pub intervals: Vec<IntervalRecord>,
}

impl LoopState {
    /// Before the first interval (the clean flow is solved: one solve).
    pub fn start() -> Self {
        LoopState {
            step: 0,
            time: 0.0,
            painted_volume: 0.0,
            painted_voxels: 0,
            painted: Vec::new(),
            flow_solves: 1,
            clogged_at: None,
            events: Vec::new(),
            intervals: Vec::new(),
        }
    }
}

/// Run the loop from a solved clean flow.
pub fn run_loop(
    clean: &PoreMask,
    schedule: &Schedule,
    flow_solver: &mut dyn FlowSolver,
    flow: Box<dyn SolvedFlow>,
    particles: &mut dyn ParticleSolver,
    on_interval: impl FnMut(&IntervalRecord),
) -> Result<CoupledRun> {
    let walls = WallField::from_mask_refined(clean, schedule.axis, schedule.wall_refine)
        .context("particles: pore walls")?;
    run_loop_from(
        clean,
        &walls,
        schedule,
        flow_solver,
        flow,
        particles,
        LoopState::start(),
        on_interval,
        &mut |_, _, _| Ok(()),
    )
}

/// Called after every interval with the loop state and both solvers (checkpoints); an error
/// ends the loop.
pub type AtBoundary<'a> =
    dyn FnMut(&LoopState, &dyn FlowSolver, &dyn ParticleSolver) -> Result<()> + 'a;

/// Run (or continue) the loop from `state`, with `flow` the current flow of `flow_solver` and
/// `walls` the particles' walls of the clean grains (`WallField::from_mask_refined` of `clean`
/// at `schedule.wall_refine`, built by the caller, which also reports their threshold).
/// `at_boundary` sees the state and both solvers after every interval (checkpoints); an error
/// from it (a stop request) ends the loop with that error.
#[allow(clippy::too_many_arguments)]
pub fn run_loop_from(
    clean: &PoreMask,
    walls: &WallField,
    schedule: &Schedule,
    flow_solver: &mut dyn FlowSolver,
    mut flow: Box<dyn SolvedFlow>,
    particles: &mut dyn ParticleSolver,
    mut state: LoopState,
    mut on_interval: impl FnMut(&IntervalRecord),
    at_boundary: &mut AtBoundary<'_>,
) -> Result<CoupledRun> {
    let pore_volume = clean.pore.iter().filter(|&&p| p).count() as f64 * clean.voxel_size.powi(3);
    // The particles' walls are the clean grains, always: retained particles stay in the particle
    // solver as fixed spheres, and their sphere contacts are what holds the others. Painting
    // them into the walls as well (as this loop did first) counted each such contact twice, and
    // put a released particle, and any particle touching a newly painted one, deep inside voxel
    // walls: the hard cases (cases/hard/clog) saw particles at 3 m/s in a 0.04 m/s flow.
    let mut max_fluid_speed = flow.max_speed();
    let steps = (schedule.duration / schedule.interval).ceil().max(1.0) as usize;
    let first = if state.clogged_at.is_some() {
        steps
    } else {
        state.step
    };
    for step in first..steps {
        let t = state.time;
        let dt = (schedule.duration - t).min(schedule.interval);
        crate::fault::reached(crate::fault::Point::Dem);
        particles.advance(flow.as_ref(), walls, dt, &mut state.events)?;
        state.time = if step + 1 == steps {
            schedule.duration
        } else {
            t + dt
        };
        let t = state.time;
        let retained = particles.retained();
        let retained_volume: f64 = retained
            .iter()
            .map(|(_, r)| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
            .sum();
        if (retained_volume - state.painted_volume) > schedule.flow_update * pore_volume {
            let (painted, n) = paint_spheres(clean, &retained);
            match PoreSpace::percolating_fluid(&painted, schedule.axis) {
                Ok(fluid) => {
                    crate::fault::reached(crate::fault::Point::FlowSolve);
                    flow = flow_solver.solve(&fluid)?;
                    state.flow_solves += 1;
                    max_fluid_speed = match (max_fluid_speed, flow.max_speed()) {
                        (Some(a), Some(b)) => Some(a.max(b)),
                        _ => None,
                    };
                    particles.flow_changed(flow.as_ref(), &mut state.events);
                    state.painted_volume = retained_volume;
                    state.painted_voxels = n;
                    state.painted = retained;
                }
                Err(PoreSpaceError::NotPercolating { .. }) => {
                    state.clogged_at = Some(t);
                }
                Err(e) => return Err(e.into()),
            }
        }
        let clogged = state.clogged_at.is_some();
        let record = IntervalRecord {
            time_s: t,
            pore_volumes: t / schedule.pore_volume_time,
            balance: particles.balance(),
            permeability_m2: if clogged { 0.0 } else { flow.permeability() },
            pressure_drop_pa: if clogged {
                f64::INFINITY
            } else {
                flow.pressure_drop()
            },
            painted_voxels: state.painted_voxels,
        };
        on_interval(&record);
        state.intervals.push(record);
        state.step = step + 1;
        at_boundary(&state, &*flow_solver, &*particles)?;
        if clogged {
            break;
        }
    }
    Ok(CoupledRun {
        intervals: state.intervals,
        events: state.events,
        flow_solves: state.flow_solves,
        clogged_at: state.clogged_at,
        particle_work: particles.work(),
        max_fluid_speed_m_s: max_fluid_speed,
    })
}
