//! Stage 3: particles injected into the flow and coupled to it (native flow + native DEM);
//! the records post-processing reads: sample.json (before the loop), the per-particle record
//! (events.csv) and the interval table, plus the particle VTK series while the loop runs.

use super::checkpoint::CheckpointOptions;
use super::flow_stage::{stokes_params, FlowOutcome};
use super::output::{write_atomic, write_json};
use super::particle_frames::FrameWriter;
use super::plan::{FlowPlan, ParticlePlan};
use super::post_stage::SAMPLE_FILE;
use crate::coupling::native::{NativeFlow, NativeParticles};
use crate::coupling::run::{run_loop_from, CoupledRun, IntervalRecord, LoopState, Schedule};
use crate::coupling::{FlowSolver, ParticleWork};
use crate::geom::Axis;
use crate::image::voxel::PoreMask;
use crate::native::dem::{EventKind, Mechanism, ParticleEvent};
use crate::post::sample::SampleInfo;
use crate::progress::Stage;
use anyhow::{bail, Result};
use serde::Serialize;
use std::path::Path;

/// results.json → filtration.work: what the particle solver spent (not in the records, so the
/// run adds it to the post stage's filtration section).
#[derive(Debug, Serialize)]
pub struct WorkReport {
    #[serde(flatten)]
    pub work: ParticleWork,
    pub particle_steps_per_s_per_thread: f64,
}

/// Everything the particle stage hands back to the run.
pub struct ParticleOutcome {
    pub clean_flow: FlowOutcome,
    pub run: CoupledRun,
    pub work: WorkReport,
}

/// Solve the clean flow, write `out`/sample.json, then run the coupling loop (from its
/// checkpoint when resuming), writing the records and the particle series into `out` as it
/// goes. The clean flow is always solved afresh (a cold start: the same bits as the first run)
/// since the injector and the clean-bed outputs derive from it.
pub fn run_particles(
    fluid: &PoreMask,
    flow_plan: &FlowPlan,
    particles: &ParticlePlan,
    axis: Axis,
    name: &str,
    out: &Path,
    checkpoints: &CheckpointOptions,
) -> Result<ParticleOutcome> {
    if flow_plan.solver != super::plan::FlowSolverKind::Native {
        bail!(
            "particles: coupled runs use the native flow solver for now; set flow.solver: native"
        );
    }
    let mut flow_solver = NativeFlow::new(stokes_params(flow_plan, axis), particles.darcy_velocity);
    let stage = Stage::start(&format!("clean-bed Stokes flow along {axis}"));
    let flow = flow_solver.solve(fluid)?;
    stage.finish();
    let clean_flow = flow_solver
        .last_field()
        .map(super::flow_stage::outcome_of_native)
        .expect("solved");
    let k0 = flow.permeability();
    let length = fluid.dims[axis.index()] as f64 * fluid.voxel_size;
    let porosity = fluid.porosity();
    let pore_volume_time = porosity * length / particles.darcy_velocity;
    let duration = particles.pore_volumes * pore_volume_time;
    let cross_section =
        fluid.dims.iter().product::<usize>() as f64 * fluid.voxel_size.powi(3) / length;
    let sample = SampleInfo {
        name: name.to_string(),
        axis,
        length_m: length,
        cross_section_m2: cross_section,
        voxel_size_m: fluid.voxel_size,
        porosity,
        darcy_velocity_m_s: particles.darcy_velocity,
        concentration: particles.concentration,
        pore_volume_time_s: pore_volume_time,
        planned_pore_volumes: particles.pore_volumes,
        clean_permeability_m2: k0,
    };
    write_json(&out.join(SAMPLE_FILE), &sample)?;
    let schedule = Schedule {
        axis,
        interval: particles.interval.unwrap_or(pore_volume_time / 50.0),
        duration,
        flow_update: particles.flow_update,
        pore_volume_time,
    };
    let mut solver = NativeParticles::new(
        particles.dem.clone(),
        fluid,
        flow.as_ref(),
        axis,
        particles.concentration,
    )?;
    let (state, flow) = match checkpoints.restore(axis, &mut flow_solver, &mut solver)? {
        Some(restored) => restored,
        None => (LoopState::start(), flow),
    };
    let intervals_total = (schedule.duration / schedule.interval).ceil().max(1.0) as usize;
    let mut at_boundary = checkpoints.at_boundary(axis, intervals_total, pore_volume_time);
    let stage = Stage::start("particles");
    // The records are rewritten after every interval (events.csv by the frame writer after the
    // particles advanced, the interval table here), so an interrupted run can be post-processed.
    let mut frames = FrameWriter::new(&mut solver, out.to_path_buf());
    let mut rows: Vec<IntervalRecord> = Vec::new();
    let mut record_error = None;
    let run = run_loop_from(
        fluid,
        &schedule,
        &mut flow_solver,
        flow,
        &mut frames,
        state,
        |r: &IntervalRecord| {
            stage.note(&format!(
                "{:.2} PV, injected {}, exited {}, retained {}",
                r.pore_volumes, r.balance.injected, r.balance.exited, r.balance.retained
            ));
            rows.push(r.clone());
            if record_error.is_none() {
                record_error = write_atomic(
                    &out.join("tables").join("intervals.csv"),
                    intervals_csv(&rows).as_bytes(),
                )
                .err();
            }
        },
        &mut at_boundary,
    )?;
    if let Some(e) = frames.error().or(record_error) {
        return Err(e.context("writing the records during the run"));
    }
    stage.finish();
    let work = WorkReport {
        work: run.particle_work,
        particle_steps_per_s_per_thread: run.particle_work.steps_per_s_per_thread(),
    };
    Ok(ParticleOutcome {
        clean_flow,
        run,
        work,
    })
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
pub fn final_fates(events: &[ParticleEvent]) -> std::collections::BTreeMap<u64, Fate> {
    let mut fates = std::collections::BTreeMap::new();
    for e in events {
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
pub fn events_csv(events: &[ParticleEvent]) -> String {
    let mut injected = std::collections::BTreeMap::new();
    for e in events {
        if e.kind == EventKind::Injected {
            injected.insert(e.id, (e.diameter, e.time));
        }
    }
    let fates = final_fates(events);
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
pub fn intervals_csv(intervals: &[IntervalRecord]) -> String {
    let mut csv = String::from(
        "time_s,pore_volumes,injected,exited,retained,in_flight,permeability_m2,pressure_drop_pa,painted_voxels\n",
    );
    for r in intervals {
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
