//! Stage 3: particles injected into the flow and coupled to it (native flow + native DEM);
//! the per-particle record (events.csv), the interval table, and the filtration summary.

use super::checkpoint::CheckpointOptions;
use super::flow_stage::{stokes_params, FlowOutcome};
use super::foam_flow::FoamFlow;
use super::plan::{FlowPlan, FlowSolverKind, ParticlePlan, ParticleSolverKind};
use crate::coupling::native::{NativeFlow, NativeParticles};
use crate::coupling::run::{
    run_loop_from, AtBoundary, CoupledRun, IntervalRecord, LoopState, Schedule,
};
use crate::coupling::{Balance, FlowSolver, ParticleSolver, ParticleWork};
use crate::geom::Axis;
use crate::image::voxel::PoreMask;
use crate::liggghts::{ExchangeStats, LiggghtsParticles, LiggghtsSetup};
use crate::native::dem::{EventKind, Mechanism};
use crate::post::lambda::{lambda_from_effluent, lambda_from_profile, Estimate};
use crate::progress::Stage;
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::path::Path;

/// results.json → filtration.
#[derive(Debug, Serialize)]
pub struct Filtration {
    #[serde(flatten)]
    pub balance: Balance,
    pub mechanisms: Mechanisms,
    pub lambda: LambdaEstimates,
    pub pore_volumes_injected: f64,
    pub flow_solves: usize,
    /// Time at which the pore space stopped percolating, s (absent: it did not clog).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clogged_at_s: Option<f64>,
    /// Permeability at the end over the clean value.
    pub final_k_over_k0: f64,
    /// Particle steps and time the particle solver spent.
    pub work: WorkReport,
    /// "native" or "liggghts".
    pub particle_solver: &'static str,
    /// LIGGGHTS runs: what the drag exchanges cost.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exchange: Option<ExchangeStats>,
}

/// results.json → filtration.work.
#[derive(Debug, Serialize)]
pub struct WorkReport {
    #[serde(flatten)]
    pub work: ParticleWork,
    pub particle_steps_per_s_per_thread: f64,
}

#[derive(Debug, Default, Serialize)]
pub struct Mechanisms {
    pub straining: u64,
    pub bridging: u64,
    pub deposition: u64,
}

/// λ (1/m) from the effluent and from the retention profile, 95 % intervals.
#[derive(Debug, Serialize)]
pub struct LambdaEstimates {
    pub effluent_per_m: Option<Estimate>,
    pub profile_per_m: Option<Estimate>,
}

/// Everything the particle stage hands back to the run.
pub struct ParticleOutcome {
    pub clean_flow: FlowOutcome,
    pub run: CoupledRun,
    pub filtration: Filtration,
}

/// Solve the clean flow (native or OpenFOAM), then run the coupling loop with the native DEM
/// or LIGGGHTS (its case in `cases_dir/liggghts`), from its checkpoint when resuming (native
/// flow + native DEM only: the external solvers cannot checkpoint). The clean flow is always
/// solved afresh (a cold start: the same bits as the first run) since the injector and the
/// clean-bed outputs derive from it.
pub fn run_particles(
    fluid: &PoreMask,
    flow_plan: &FlowPlan,
    particles: &ParticlePlan,
    axis: Axis,
    checkpoints: &CheckpointOptions,
    cases_dir: &Path,
    name: &str,
) -> Result<ParticleOutcome> {
    let native_pair = flow_plan.solver == FlowSolverKind::Native
        && particles.solver == ParticleSolverKind::Native;
    if checkpoints.resume && !native_pair {
        bail!("--resume: checkpoints are written by native flow + native particle runs only");
    }
    let mut native_flow: Option<NativeFlow> = None;
    let mut foam_flow: Option<FoamFlow> = None;
    let flow_solver: &mut dyn FlowSolver = match flow_plan.solver {
        FlowSolverKind::Native => native_flow.insert(NativeFlow::new(
            stokes_params(flow_plan, axis),
            particles.darcy_velocity,
        )),
        FlowSolverKind::OpenFoam => foam_flow.insert(FoamFlow::new(
            flow_plan.clone(),
            axis,
            particles.darcy_velocity,
            cases_dir.to_path_buf(),
        )),
    };
    let stage = Stage::start(&format!("clean-bed flow along {axis}"));
    let flow = flow_solver.solve(fluid)?;
    stage.finish();
    let k0 = flow.permeability();
    let length = fluid.dims[axis.index()] as f64 * fluid.voxel_size;
    let porosity = fluid.porosity();
    let pore_volume_time = porosity * length / particles.darcy_velocity;
    let duration = particles.pore_volumes * pore_volume_time;
    let schedule = Schedule {
        axis,
        interval: particles.interval.unwrap_or(pore_volume_time / 50.0),
        duration,
        flow_update: particles.flow_update,
        pore_volume_time,
    };
    let mut native: Option<NativeParticles> = None;
    let mut external: Option<LiggghtsParticles> = None;
    let solver: &mut dyn ParticleSolver = match particles.solver {
        ParticleSolverKind::Native => native.insert(NativeParticles::new(
            particles.dem.clone(),
            fluid,
            flow.as_ref(),
            axis,
            particles.concentration,
        )?),
        ParticleSolverKind::Liggghts => {
            let mut closed = [true; 3];
            closed[axis.index()] = false;
            let setup = LiggghtsSetup {
                name: name.to_string(),
                worker_exe: std::env::current_exe().context(
                    "particles: finding the poretrap executable for the LIGGGHTS worker",
                )?,
                case_dir: cases_dir.join("liggghts"),
                closed,
                grain_walls: true,
                journal_until: schedule.interval,
                library: None,
            };
            external.insert(
                LiggghtsParticles::new(
                    particles.dem.clone(),
                    fluid,
                    flow.as_ref(),
                    Some((axis, particles.concentration)),
                    &setup,
                )
                .context("particles (LIGGGHTS)")?,
            )
        }
    };
    let (state, flow) = match checkpoints.restore(axis, flow_solver, solver)? {
        Some(restored) => restored,
        None => (LoopState::start(), flow),
    };
    let intervals_total = (schedule.duration / schedule.interval).ceil().max(1.0) as usize;
    let mut at_boundary = checkpoints.at_boundary(axis, intervals_total, pore_volume_time);
    let mut no_checkpoints =
        |_: &LoopState, _: &dyn FlowSolver, _: &dyn ParticleSolver| -> Result<()> { Ok(()) };
    let boundary: &mut AtBoundary<'_> = if native_pair {
        &mut at_boundary
    } else {
        &mut no_checkpoints
    };
    let stage = Stage::start("particles");
    let run = run_loop_from(
        fluid,
        &schedule,
        flow_solver,
        flow,
        solver,
        state,
        |r: &IntervalRecord| {
            stage.note(&format!(
                "{:.2} PV, injected {}, exited {}, retained {}",
                r.pore_volumes, r.balance.injected, r.balance.exited, r.balance.retained
            ));
        },
        boundary,
    )?;
    stage.finish();
    let balance = solver.balance();
    let exchange = match external {
        Some(lg) => Some(lg.close().context("particles (LIGGGHTS): closing")?),
        None => None,
    };
    let clean_flow = match (&native_flow, foam_flow.as_mut()) {
        (Some(n), _) => n.last_field().map(super::flow_stage::outcome_of_native),
        (None, Some(f)) => f.first.take(),
        (None, None) => None,
    }
    .context("particles: the clean-bed flow is missing")?;
    let mut filtration = summarise(&run, balance, length, axis, k0, schedule.pore_volume_time);
    if particles.solver == ParticleSolverKind::Liggghts {
        filtration.particle_solver = "liggghts";
    }
    filtration.exchange = exchange;
    Ok(ParticleOutcome {
        clean_flow,
        run,
        filtration,
    })
}

fn summarise(
    run: &CoupledRun,
    balance: Balance,
    length: f64,
    axis: Axis,
    k0: f64,
    pv_time: f64,
) -> Filtration {
    let mut mechanisms = Mechanisms::default();
    let mut positions = Vec::new();
    let fates = final_fates(run);
    for fate in fates.values() {
        if let Fate::Retained {
            mechanism,
            position,
            ..
        } = fate
        {
            match mechanism {
                Mechanism::Straining => mechanisms.straining += 1,
                Mechanism::Bridging => mechanisms.bridging += 1,
                Mechanism::Deposition => mechanisms.deposition += 1,
            }
            positions.push(position[axis.index()].clamp(0.0, length));
        }
    }
    let exited = fates
        .values()
        .filter(|f| matches!(f, Fate::Exited { .. }))
        .count();
    let last = run.intervals.last();
    Filtration {
        balance,
        mechanisms,
        lambda: LambdaEstimates {
            effluent_per_m: lambda_from_effluent(exited, positions.len(), length),
            profile_per_m: lambda_from_profile(&positions, length),
        },
        pore_volumes_injected: last.map(|r| r.time_s / pv_time).unwrap_or(0.0),
        flow_solves: run.flow_solves,
        clogged_at_s: run.clogged_at,
        final_k_over_k0: last.map(|r| r.permeability_m2 / k0).unwrap_or(1.0),
        work: WorkReport {
            work: run.particle_work,
            particle_steps_per_s_per_thread: run.particle_work.steps_per_s_per_thread(),
        },
        particle_solver: "native",
        exchange: None,
    }
}

/// What finally happened to a particle.
#[derive(Clone, Copy, Debug)]
pub enum Fate {
    InFlight,
    Exited {
        time: f64,
        position: [f64; 3],
    },
    Retained {
        time: f64,
        position: [f64; 3],
        mechanism: Mechanism,
    },
}

/// Per particle id: (diameter, injection time, final fate), from the event record.
pub fn final_fates(run: &CoupledRun) -> std::collections::BTreeMap<u64, Fate> {
    let mut fates = std::collections::BTreeMap::new();
    for e in &run.events {
        let fate = match e.kind {
            EventKind::Injected | EventKind::Released => Fate::InFlight,
            EventKind::Exited => Fate::Exited {
                time: e.time,
                position: e.position,
            },
            EventKind::Retained(mechanism) => Fate::Retained {
                time: e.time,
                position: e.position,
                mechanism,
            },
        };
        fates.insert(e.id, fate);
    }
    fates
}

/// events.csv: one row per injected particle.
pub fn events_csv(run: &CoupledRun) -> String {
    let mut injected = std::collections::BTreeMap::new();
    for e in &run.events {
        if e.kind == EventKind::Injected {
            injected.insert(e.id, (e.diameter, e.time));
        }
    }
    let fates = final_fates(run);
    let mut csv = String::from("id,diameter_m,injected_s,fate,fate_s,x_m,y_m,z_m,mechanism\n");
    for (id, (d, t0)) in &injected {
        let (fate, t, p, m) = match fates.get(id) {
            Some(Fate::Exited { time, position }) => ("exited", Some(*time), Some(*position), ""),
            Some(Fate::Retained {
                time,
                position,
                mechanism,
            }) => (
                "retained",
                Some(*time),
                Some(*position),
                match mechanism {
                    Mechanism::Straining => "straining",
                    Mechanism::Bridging => "bridging",
                    Mechanism::Deposition => "deposition",
                },
            ),
            _ => ("in_flight", None, None, ""),
        };
        let num = |v: Option<f64>| v.map(|v| format!("{v:e}")).unwrap_or_default();
        csv.push_str(&format!(
            "{id},{d:e},{t0:e},{fate},{},{},{},{},{m}\n",
            num(t),
            num(p.map(|p| p[0])),
            num(p.map(|p| p[1])),
            num(p.map(|p| p[2]))
        ));
    }
    csv
}

/// tables/intervals.csv.
pub fn intervals_csv(run: &CoupledRun) -> String {
    let mut csv = String::from(
        "time_s,pore_volumes,injected,exited,retained,in_flight,permeability_m2,pressure_drop_pa,painted_voxels\n",
    );
    for r in &run.intervals {
        csv.push_str(&format!(
            "{:e},{:.6},{},{},{},{},{:e},{:e},{}\n",
            r.time_s,
            r.pore_volumes,
            r.balance.injected,
            r.balance.exited,
            r.balance.retained,
            r.balance.in_flight,
            r.permeability_m2,
            r.pressure_drop_pa,
            r.painted_voxels
        ));
    }
    csv
}
