//! The native solvers behind the coupling traits: the voxel Stokes solver (scaled to the
//! injection's Darcy velocity) and the DEM.

use super::bytes::{Dec, Enc};
use super::native_state::{
    check_mass, decode_field, decode_injector, decode_particles, encode_field, encode_injector,
    encode_particles,
};
use super::{
    Balance, FlowSolveRecord, FlowSolver, ParticleSnapshot, ParticleSolver, ParticleWork,
    SolvedFlow,
};
use crate::image::voxel::PoreMask;
use crate::native::dem::{
    Dem, DemParams, FluidVelocity, Injector, ParticleEvent, ParticleSet, WallField,
};
use crate::native::stokes::{self, FluidField, StokesParams, VelocitySampler};
use anyhow::{bail, Context, Result};
use std::time::Instant;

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
    fn max_speed(&self) -> Option<f64> {
        Some(self.sampler.speed_bound() * self.scale.abs())
    }
}

/// Native flow with warm starts between re-solves.
pub struct NativeFlow {
    pub params: StokesParams,
    pub darcy_velocity: f64,
    last: Option<FluidField>,
    /// The first solve's field: the clean bed (results.json's k and vtk/flow are of it).
    clean: Option<FluidField>,
    /// Every solve of the run (a resumed run: the interrupted run's, restored from the
    /// checkpoint, then its own), with their wall time.
    pub solves: Vec<FlowSolveRecord>,
}

impl NativeFlow {
    pub fn new(params: StokesParams, darcy_velocity: f64) -> Self {
        NativeFlow {
            params,
            darcy_velocity,
            last: None,
            clean: None,
            solves: Vec::new(),
        }
    }
}

impl NativeFlow {
    /// The last solved field (the clean bed after the first solve).
    pub fn last_field(&self) -> Option<&FluidField> {
        self.last.as_ref()
    }

    /// The first solved field: the clean bed (re-solves after painting do not replace it).
    pub fn clean_field(&self) -> Option<&FluidField> {
        self.clean.as_ref().or(self.last.as_ref())
    }

    /// [`Self::clean_field`], taken (the run's outputs keep it without a copy).
    pub fn into_clean_field(self) -> Option<FluidField> {
        self.clean.or(self.last)
    }
}

impl NativeFlow {
    /// The field as the particles see it: scaled to the injection's Darcy velocity.
    fn scaled(&self, field: &FluidField) -> ScaledStokes {
        let scale = self.darcy_velocity / field.darcy_velocity;
        let drop = match self.params.drive {
            stokes::Drive::PressureDrop { pa } => pa * scale,
            stokes::Drive::BodyForce { pa_per_m } => {
                // body force: no buffer slices, the solved grid is the image
                pa_per_m * scale * field.dims[self.params.axis.index()] as f64 * field.voxel_size
            }
        };
        ScaledStokes {
            sampler: field.sampler(),
            scale,
            permeability: field.permeability_m2,
            pressure_drop: drop,
        }
    }
}

impl FlowSolver for NativeFlow {
    fn solve(&mut self, fluid: &PoreMask) -> Result<Box<dyn SolvedFlow>> {
        let clock = Instant::now();
        let field = stokes::solve(fluid, &self.params, self.last.as_ref(), &mut |_| {})
            .context("flow re-solve (native Stokes)")?;
        if !field.converged {
            bail!(
                "flow re-solve (native Stokes): not converged after {} iterations",
                field.iterations
            );
        }
        self.solves.push(FlowSolveRecord {
            warm_start: self.last.is_some(),
            iterations: field.iterations as u64,
            permeability: field.permeability_m2,
            cells: fluid.pore.iter().filter(|&&p| p).count(),
            time_s: clock.elapsed().as_secs_f64(),
            case_dir: None,
        });
        let flow = self.scaled(&field);
        if self.clean.is_none() {
            self.clean = Some(field.clone());
        }
        self.last = Some(field);
        Ok(Box::new(flow))
    }

    fn save_state(&self, out: &mut Enc) -> Result<()> {
        let field = self
            .last
            .as_ref()
            .context("checkpoint: the flow has not been solved yet")?;
        out.tag("native-flow");
        // every solve's record, so that a resumed run's tables/flow_solves_<axis>.csv goes on
        // from where the interrupted one stopped
        out.usize(self.solves.len());
        for s in &self.solves {
            out.u8(u8::from(s.warm_start));
            out.u64(s.iterations);
            out.f64(s.permeability);
            out.usize(s.cells);
            out.f64(s.time_s);
        }
        encode_field(out, field);
        Ok(())
    }

    fn restore_state(&mut self, input: &mut Dec) -> Result<Box<dyn SolvedFlow>> {
        input.tag("native-flow")?;
        // warm start (1 byte) and four 8-byte values
        let n = input.count(33, "flow solve count")?;
        let mut solves = Vec::with_capacity(n);
        for _ in 0..n {
            solves.push(FlowSolveRecord {
                warm_start: input.u8("warm start")? != 0,
                iterations: input.u64("solver iterations")?,
                permeability: input.f64("permeability")?,
                cells: input.usize("fluid cells")?,
                time_s: input.f64("solve time")?,
                case_dir: None,
            });
        }
        // the clean flow this process solved before the restore is the record's first solve
        self.solves = solves;
        let field = decode_field(input)?;
        // the clean flow is solved afresh before a restore: the saved field must be on its grid
        let Some(clean) = &self.last else {
            bail!("checkpoint: the clean flow is solved before a restore (the saved flow's grid is checked against it)");
        };
        if field.dims != clean.dims {
            bail!(
                "checkpoint: the saved flow is on a {:?} voxel grid, this run's on {:?}",
                field.dims,
                clean.dims
            );
        }
        check_mass(&field)?;
        if field.axis != self.params.axis {
            bail!(
                "checkpoint: the saved flow is along {}, this run along {}",
                field.axis,
                self.params.axis
            );
        }
        let flow = self.scaled(&field);
        self.last = Some(field);
        Ok(Box::new(flow))
    }
}

/// The native DEM with its injector.
pub struct NativeParticles {
    dem: Dem,
    set: ParticleSet,
    injector: Injector,
    work: ParticleWork,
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
            work: ParticleWork {
                threads: rayon::current_num_threads(),
                ..ParticleWork::default()
            },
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
        let start = std::time::Instant::now();
        let stats = self.dem.advance_with_injection(
            &mut self.set,
            flow,
            walls,
            &mut self.injector,
            duration,
            events,
        );
        self.work.time_s += start.elapsed().as_secs_f64();
        self.work.particle_steps += stats.particle_steps;
        self.work.contact_particle_steps += stats.contact_particle_steps;
        self.work.touching_particle_steps += stats.touching_particle_steps;
        let fastest = self.work.max_particle_speed_m_s.unwrap_or(0.0);
        self.work.max_particle_speed_m_s = Some(fastest.max(stats.max_speed));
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
        self.set.retained_spheres()
    }

    fn snapshot(&self) -> Vec<ParticleSnapshot> {
        super::snapshot_of(&self.set)
    }

    fn balance(&self) -> Balance {
        Balance::of(&self.set)
    }

    fn work(&self) -> ParticleWork {
        self.work
    }

    fn save_state(&self, out: &mut Enc) -> Result<()> {
        out.tag("native-dem");
        encode_injector(out, &self.injector.progress());
        encode_particles(out, &self.set);
        // step counters, so a resumed run reports the work of the whole run
        out.u64(self.work.particle_steps);
        out.u64(self.work.contact_particle_steps);
        out.u64(self.work.touching_particle_steps);
        out.f64(self.work.time_s);
        out.opt_f64(self.work.max_particle_speed_m_s);
        Ok(())
    }

    fn restore_state(&mut self, input: &mut Dec) -> Result<()> {
        input.tag("native-dem")?;
        let progress = decode_injector(input)?;
        let set = decode_particles(input)?;
        self.work.particle_steps = input.u64("particle steps")?;
        self.work.contact_particle_steps = input.u64("contact particle steps")?;
        self.work.touching_particle_steps = input.u64("touching particle steps")?;
        self.work.time_s = input.f64("particle solver time")?;
        self.work.max_particle_speed_m_s = input.opt_f64("largest particle speed")?;
        self.injector.restore_progress(progress);
        self.set = set;
        Ok(())
    }
}
