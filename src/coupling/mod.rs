//! The coupling loop: particles advance one coupling interval at a time in the current flow;
//! when enough particle volume has been retained, the retained particles are painted into the
//! pore space as solid voxels and the flow is re-solved (warm start), which is how caught
//! particles clog the rock. Written against two traits so that external solvers plug in.

pub mod bytes;
pub mod cell_flow;
pub mod checkpoint;
pub mod native;
pub mod native_state;
pub mod openfoam;
pub mod paint;
pub mod run;

use crate::image::voxel::PoreMask;
use crate::native::dem::{FluidVelocity, Mechanism, ParticleEvent, WallField};
use anyhow::Result;
use std::path::PathBuf;

/// A solved flow as the particles see it.
pub trait SolvedFlow: FluidVelocity {
    /// Darcy permeability along the flow axis, m².
    fn permeability(&self) -> f64;
    /// Pressure drop that drives the scaled flow (constant-rate injection), Pa.
    fn pressure_drop(&self) -> f64;
    /// An upper bound of the fluid speed |u| anywhere in the sample, m/s (the energy bound of
    /// the particles: a particle carried by the drag moves no faster); `None` when unknown.
    fn max_speed(&self) -> Option<f64> {
        None
    }
}

/// Bound of |u| for a field interpolated with non-negative weights (and mirrored values) from
/// the samples `u`: the interpolated component c never exceeds max |u_c|, so
/// |u| ≤ √(Σ_c max |u_c|²), m/s.
pub fn speed_bound_of(u: impl Iterator<Item = [f64; 3]>) -> f64 {
    let mut m = [0.0f64; 3];
    for v in u {
        for c in 0..3 {
            m[c] = m[c].max(v[c].abs());
        }
    }
    (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt()
}

/// One flow solve of a coupled run (tables/flow_solves_<axis>.csv): what a re-solve cost.
#[derive(Clone, Debug, PartialEq)]
pub struct FlowSolveRecord {
    /// Started from the previous solution.
    pub warm_start: bool,
    pub iterations: u64,
    /// Permeability of the solved pore space, m².
    pub permeability: f64,
    /// Fluid cells (OpenFOAM: mesh cells).
    pub cells: usize,
    /// Wall time, s.
    pub time_s: f64,
    /// The external solver's case folder (kept to rerun by hand).
    pub case_dir: Option<PathBuf>,
}

/// A flow solver the loop can call again after the pore space changed.
pub trait FlowSolver {
    /// Solve on `fluid` (pore = fluid), starting from the previous solution when there is one.
    fn solve(&mut self, fluid: &PoreMask) -> Result<Box<dyn SolvedFlow>>;
    /// Checkpoint: append the solver's state (the current flow and its warm start) to `out`.
    /// Solvers that cannot checkpoint say so.
    fn save_state(&self, _out: &mut bytes::Enc) -> Result<()> {
        anyhow::bail!("this flow solver cannot write checkpoints")
    }
    /// Restore a state written by `save_state`; returns the current flow.
    fn restore_state(&mut self, _input: &mut bytes::Dec) -> Result<Box<dyn SolvedFlow>> {
        anyhow::bail!("this flow solver cannot resume from checkpoints")
    }
}

/// Particle counts; injected = exited + retained + in_flight exactly.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Balance {
    pub injected: u64,
    pub exited: u64,
    pub retained: u64,
    pub in_flight: u64,
}

/// What a particle solver spent, for speed reports (results.json → filtration.work).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ParticleWork {
    /// Particle steps of any length (free flight, adaptive, contact).
    pub particle_steps: u64,
    /// Of those, steps of the contact size.
    pub contact_particle_steps: u64,
    /// Of those, steps in which the particle touched a wall or another particle.
    pub touching_particle_steps: u64,
    /// Wall time inside the particle solver, s.
    pub time_s: f64,
    /// Threads it ran on.
    pub threads: usize,
    /// Largest speed of any particle at the end of any DEM macro step, m/s; `None` when the
    /// solver does not report it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_particle_speed_m_s: Option<f64>,
}

impl ParticleWork {
    /// Particle steps per second of wall time per thread.
    pub fn steps_per_s_per_thread(&self) -> f64 {
        self.particle_steps as f64 / self.time_s.max(1e-300) / self.threads.max(1) as f64
    }
}

impl Balance {
    /// The counts of a particle set (native DEM, or the native mirror of an external one).
    pub fn of(set: &crate::native::dem::ParticleSet) -> Self {
        Balance {
            injected: set.injected,
            exited: set.exited,
            retained: set.retained(),
            in_flight: set.in_flight(),
        }
    }
}

/// A particle solver the loop advances interval by interval.
pub trait ParticleSolver {
    /// Advance `duration` s in `flow` bounded by `walls`, injecting at the inlet; fate events
    /// are appended to `events`.
    fn advance(
        &mut self,
        flow: &dyn SolvedFlow,
        walls: &WallField,
        duration: f64,
        events: &mut Vec<ParticleEvent>,
    ) -> Result<()>;
    /// The flow changed: let retained particles whose surroundings changed go.
    fn flow_changed(&mut self, flow: &dyn SolvedFlow, events: &mut Vec<ParticleEvent>);
    /// Centres (m) and radii (m) of the retained particles.
    fn retained(&self) -> Vec<([f64; 3], f64)>;
    fn balance(&self) -> Balance;
    /// Work done so far (zeros when the solver does not count it).
    fn work(&self) -> ParticleWork {
        ParticleWork::default()
    }
    /// Checkpoint: append the particle state to `out`.
    fn save_state(&self, _out: &mut bytes::Enc) -> Result<()> {
        anyhow::bail!("this particle solver cannot write checkpoints")
    }
    /// Restore a state written by `save_state`.
    fn restore_state(&mut self, _input: &mut bytes::Dec) -> Result<()> {
        anyhow::bail!("this particle solver cannot resume from checkpoints")
    }
    /// The particles in the sample now, in flight and retained, for the VTK time series. A
    /// solver that cannot tell returns none (the default).
    fn snapshot(&self) -> Vec<ParticleSnapshot> {
        Vec::new()
    }
}

/// The snapshot of every particle of a DEM particle set (the native one, or the LIGGGHTS
/// path's mirror of its atoms as of the last exchange).
pub fn snapshot_of(set: &crate::native::dem::ParticleSet) -> Vec<ParticleSnapshot> {
    use crate::native::dem::ParticleState;
    (0..set.len())
        .map(|i| ParticleSnapshot {
            id: set.id[i],
            position: set.position[i],
            velocity: set.velocity[i],
            diameter: 2.0 * set.radius[i],
            retained: match set.state[i] {
                ParticleState::Retained { mechanism, .. } => Some(mechanism),
                ParticleState::Free => None,
            },
        })
        .collect()
}

/// One particle at one instant, as the VTK time series shows it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParticleSnapshot {
    pub id: u64,
    /// Centre, m.
    pub position: [f64; 3],
    /// m/s
    pub velocity: [f64; 3],
    /// m
    pub diameter: f64,
    /// How it is held; `None` in flight.
    pub retained: Option<Mechanism>,
}
