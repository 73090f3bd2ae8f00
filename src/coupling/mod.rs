//! The coupling loop: particles advance one coupling interval at a time in the current flow;
//! when enough particle volume has been retained, the retained particles are painted into the
//! pore space as solid voxels and the flow is re-solved (warm start), which is how caught
//! particles clog the rock. Written against two traits so that external solvers plug in.

pub mod cell_flow;
pub mod native;
pub mod paint;
pub mod run;

use crate::image::voxel::PoreMask;
use crate::native::dem::{FluidVelocity, ParticleEvent, WallField};
use anyhow::Result;

/// A solved flow as the particles see it.
pub trait SolvedFlow: FluidVelocity {
    /// Darcy permeability along the flow axis, m².
    fn permeability(&self) -> f64;
    /// Pressure drop that drives the scaled flow (constant-rate injection), Pa.
    fn pressure_drop(&self) -> f64;
}

/// A flow solver the loop can call again after the pore space changed.
pub trait FlowSolver {
    /// Solve on `fluid` (pore = fluid), starting from the previous solution when there is one.
    fn solve(&mut self, fluid: &PoreMask) -> Result<Box<dyn SolvedFlow>>;
}

/// Particle counts; injected = exited + retained + in_flight exactly.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Balance {
    pub injected: u64,
    pub exited: u64,
    pub retained: u64,
    pub in_flight: u64,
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
}
