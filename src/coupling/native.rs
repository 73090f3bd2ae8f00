//! The native solvers behind the coupling traits: the voxel Stokes solver (scaled to the
//! injection's Darcy velocity) and the DEM.

use super::{Balance, FlowSolver, ParticleSnapshot, ParticleSolver, SolvedFlow};
use crate::image::voxel::PoreMask;
use crate::native::dem::{
    Dem, DemParams, FluidVelocity, Injector, ParticleEvent, ParticleSet, ParticleState, WallField,
};
use crate::native::stokes::{self, FluidField, StokesParams, VelocitySampler};
use anyhow::{bail, Context, Result};

/// The Stokes solution scaled so that its Darcy velocity is the injection's (Stokes flow is
/// linear in the drive: constant rate = the same field times Δp_needed/Δp_solved).
pub struct ScaledStokes {
    sampler: VelocitySampler,
    scale: f64,
    permeability: f64,
    pressure_drop: f64,
}

impl FluidVelocity for ScaledStokes {
    fn velocity(&self, x: [f64; 3]) -> [f64; 3] {
        self.sampler.velocity(x).map(|v| v * self.scale)
    }
}

impl SolvedFlow for ScaledStokes {
    fn permeability(&self) -> f64 {
        self.permeability
    }
    fn pressure_drop(&self) -> f64 {
        self.pressure_drop
    }
}

/// Native flow with warm starts between re-solves.
pub struct NativeFlow {
    pub params: StokesParams,
    pub darcy_velocity: f64,
    last: Option<FluidField>,
    /// Iterations of every solve so far.
    pub iterations: Vec<usize>,
}

impl NativeFlow {
    pub fn new(params: StokesParams, darcy_velocity: f64) -> Self {
        NativeFlow {
            params,
            darcy_velocity,
            last: None,
            iterations: Vec::new(),
        }
    }
}

impl NativeFlow {
    /// The last solved field (the clean bed after the first solve).
    pub fn last_field(&self) -> Option<&FluidField> {
        self.last.as_ref()
    }
}

impl FlowSolver for NativeFlow {
    fn solve(&mut self, fluid: &PoreMask) -> Result<Box<dyn SolvedFlow>> {
        let field = stokes::solve(fluid, &self.params, self.last.as_ref(), &mut |_| {})
            .context("flow re-solve (native Stokes)")?;
        if !field.converged {
            bail!(
                "flow re-solve (native Stokes): not converged after {} iterations",
                field.iterations
            );
        }
        self.iterations.push(field.iterations);
        let scale = self.darcy_velocity / field.darcy_velocity;
        let drop = match self.params.drive {
            stokes::Drive::PressureDrop { pa } => pa * scale,
            stokes::Drive::BodyForce { pa_per_m } => {
                pa_per_m * scale * fluid.dims[self.params.axis.index()] as f64 * fluid.voxel_size
            }
        };
        let flow = ScaledStokes {
            sampler: field.sampler(),
            scale,
            permeability: field.permeability_m2,
            pressure_drop: drop,
        };
        self.last = Some(field);
        Ok(Box::new(flow))
    }
}

/// The native DEM with its injector.
pub struct NativeParticles {
    dem: Dem,
    set: ParticleSet,
    injector: Injector,
}

impl NativeParticles {
    /// `fluid`: the clean pore space (inlet flux weights come from its first flow).
    pub fn new(
        params: DemParams,
        fluid: &PoreMask,
        flow: &dyn SolvedFlow,
        axis: crate::geom::Axis,
        concentration: f64,
    ) -> Result<Self> {
        let injector = Injector::new(fluid, flow, axis, concentration, &params)
            .context("particles: setting up the injection at the inlet face")?;
        Ok(NativeParticles {
            dem: Dem::new(params).context("particles")?,
            set: ParticleSet::new(),
            injector,
        })
    }

    pub fn set(&self) -> &ParticleSet {
        &self.set
    }

    /// Counts now (also through the trait).
    pub fn balance_now(&self) -> Balance {
        ParticleSolver::balance(self)
    }
}

impl ParticleSolver for NativeParticles {
    fn advance(
        &mut self,
        flow: &dyn SolvedFlow,
        walls: &WallField,
        duration: f64,
        events: &mut Vec<ParticleEvent>,
    ) -> Result<()> {
        let stats = self.dem.advance_with_injection(
            &mut self.set,
            flow,
            walls,
            &mut self.injector,
            duration,
            events,
        );
        if stats.non_finite {
            bail!(
                "particles: non-finite particle state at t = {:e} s (time step too long for the contact stiffness?)",
                self.set.time
            );
        }
        Ok(())
    }

    fn flow_changed(&mut self, flow: &dyn SolvedFlow, events: &mut Vec<ParticleEvent>) {
        self.dem.release_check(&mut self.set, flow, events);
    }

    fn retained(&self) -> Vec<([f64; 3], f64)> {
        (0..self.set.len())
            .filter(|&i| matches!(self.set.state[i], ParticleState::Retained { .. }))
            .map(|i| (self.set.position[i], self.set.radius[i]))
            .collect()
    }

    fn snapshot(&self) -> Vec<ParticleSnapshot> {
        (0..self.set.len())
            .map(|i| ParticleSnapshot {
                id: self.set.id[i],
                position: self.set.position[i],
                velocity: self.set.velocity[i],
                diameter: 2.0 * self.set.radius[i],
                retained: match self.set.state[i] {
                    ParticleState::Retained { mechanism, .. } => Some(mechanism),
                    ParticleState::Free => None,
                },
            })
            .collect()
    }

    fn balance(&self) -> Balance {
        Balance {
            injected: self.set.injected,
            exited: self.set.exited,
            retained: self.set.retained(),
            in_flight: self.set.in_flight(),
        }
    }
}
