//! Stage 3: particles injected into the flow and coupled to it (native or OpenFOAM flow, native
//! DEM or LIGGGHTS); the per-particle record (events.csv) and the interval table, written as the
//! run goes so that `poretrap post` can analyse an interrupted run.

use super::checkpoint::CheckpointOptions;
use super::flow_stage::{
    openfoam_case_dir, openfoam_setup, outcome_of_native, outcome_of_openfoam, stokes_params,
    surface_grid, FlowOutcome,
};
use super::output::{write_atomic, write_json};
use super::particle_frames::FrameWriter;
use super::plan::{FlowPlan, FlowSolverKind, ParticlePlan, ParticleSolverKind};
use super::post_stage::SAMPLE_FILE;
use crate::coupling::native::{NativeFlow, NativeParticles};
use crate::coupling::openfoam::OpenfoamFlow;
use crate::coupling::run::{run_loop_from, AtBoundary, IntervalRecord, LoopState, Schedule};
use crate::coupling::FlowSolveRecord;
use crate::coupling::{FlowSolver, ParticleSolver, ParticleWork};
use crate::geom::Axis;
use crate::image::distance::{pore_distance, Outside};
use crate::image::surface_percolation::{surface_percolation, PoreSurface};
use crate::image::voxel::PoreMask;
use crate::liggghts::{ExchangeStats, LiggghtsParticles, LiggghtsSetup};
use crate::native::dem::{
    choose_near_wall, near_wall_fraction, near_wall_radius, wall_mask, wall_refinement, EventKind,
    Mechanism, NearWallChoice, ParticleEvent, WallField,
};
use crate::post::records::{FateRecord, EVENTS_HEADER};
use crate::post::sample::SampleInfo;
use crate::progress::Stage;
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::path::Path;

/// results.json → filtration.work: what the particle solver spent (not in the records, so the
/// run adds it to the post stage's filtration section).
#[derive(Debug, Serialize)]
pub struct WorkReport {
    #[serde(flatten)]
    pub work: ParticleWork,
    pub particle_steps_per_s_per_thread: f64,
    /// The particles' walls were on a grid this many times finer than the image.
    pub wall_refine: usize,
    /// The wall correction of the drag, and why.
    pub near_wall: NearWallChoice,
    /// The straining threshold of the walls the particles met ([`wall_percolation_diameter`]),
    /// m; null when they do not percolate.
    pub wall_percolation_diameter_m: Option<f64>,
}

/// The refinement of the particles' wall grid: the manifest's `particles.wall_refine`, else
/// `native::dem::wall_refinement`'s rule for `fluid` (the refinement `inspect` takes the
/// straining threshold at).
pub fn wall_refine_of(fluid: &PoreMask, particles: &ParticlePlan) -> usize {
    particles
        .wall_refine
        .unwrap_or_else(|| wall_refinement(fluid.dims))
}

/// The particles' straining threshold along `axis`, m: the percolation diameter of the pore
/// space their walls bound (`surface` around `fluid` on the grid `refine` times finer, the
/// pore space `native::dem::wall_mask` builds; the side walls are added as the DEM's), taken as
/// `inspect` takes it (`image::surface_percolation`), the largest sphere whose centre can
/// cross from inlet to outlet where it fits. `None` when that pore space does not percolate.
/// `plan` and the run report this value beside the image's analysis.
pub fn wall_percolation_diameter(
    fluid: &PoreMask,
    refine: usize,
    surface: PoreSurface,
    axis: Axis,
) -> Result<Option<f64>> {
    let p = surface_percolation(fluid, surface, refine, &[axis])
        .context("particles: percolation diameter of the walls' pore space")?;
    Ok(p.diameters[axis.index()].map(|p| p.diameter_m))
}

/// The wall correction of the drag for particles in the percolating pore space `fluid` along
/// `axis` (`native::dem::near_wall`): the manifest's setting, `auto` decided from the fraction
/// of the reachable volume within one radius of a wall, on the image's distance map with walls
/// on the four sides (the DEM's walls). `poretrap plan` prints the same choice.
pub fn near_wall_choice(
    fluid: &PoreMask,
    axis: Axis,
    particles: &ParticlePlan,
) -> Result<NearWallChoice> {
    let a = near_wall_radius(&particles.dem.diameter);
    let distance = pore_distance(fluid, Outside::FeatureOnSides(axis))
        .context("particles.near_wall: distance map of the pore space")?;
    let fraction = near_wall_fraction(&distance, fluid.voxel_size, a);
    Ok(choose_near_wall(particles.near_wall, fraction, a))
}

/// Everything the particle stage hands back to the run.
pub struct ParticleOutcome {
    pub clean_flow: FlowOutcome,
    pub run: crate::coupling::run::CoupledRun,
    pub work: WorkReport,
    /// "native" or "liggghts".
    pub particle_solver: &'static str,
    /// LIGGGHTS runs: what the drag exchanges cost.
    pub exchange: Option<ExchangeStats>,
    /// How the run ended; NaN, mass balance and energy checks.
    pub checks: super::run_checks::RunChecks,
}

/// Solve the clean flow (native or OpenFOAM), then run the coupling loop with the native DEM
/// or LIGGGHTS (its case in `out`/cases/liggghts), from its checkpoint when resuming (native
/// flow + native DEM only: the external solvers cannot checkpoint). The clean flow is always
/// solved afresh (a cold start: the same bits as the first run) since the injector and the
/// clean-bed outputs derive from it. `analysed`: the straining threshold the pore-space analysis
/// took on `fluid` along `axis` and its refinement; the walls' is the same number when their
/// grid is (the default), and is not taken again.
#[allow(clippy::too_many_arguments)]
pub fn run_particles(
    fluid: &PoreMask,
    flow_plan: &FlowPlan,
    particles: &ParticlePlan,
    axis: Axis,
    name: &str,
    out: &Path,
    checkpoints: &CheckpointOptions,
    analysed: Option<(usize, f64)>,
) -> Result<ParticleOutcome> {
    // external solvers' case folders, kept to rerun by hand
    let cases_dir = &out.join("cases");
    let native_pair = flow_plan.solver == FlowSolverKind::Native
        && particles.solver == ParticleSolverKind::Native;
    if flow_plan.refine > 1 {
        // the manifest refuses this with the same reason; a plan built in code is held to it too
        bail!(
            "flow.refine: {} is for flow-only runs; the particle stage works on the image grid",
            flow_plan.refine
        );
    }
    if checkpoints.resume && !native_pair {
        bail!("--resume: checkpoints are written by native flow + native particle runs only");
    }
    let mut native_flow: Option<NativeFlow> = None;
    let mut foam_flow: Option<OpenfoamFlow> = None;
    let flow_solver: &mut dyn FlowSolver = match flow_plan.solver {
        FlowSolverKind::Native => native_flow.insert(NativeFlow::new(
            stokes_params(flow_plan, axis),
            particles.darcy_velocity,
        )),
        FlowSolverKind::OpenFoam => {
            let (foam, spec) = openfoam_setup(flow_plan, axis)?;
            foam_flow.insert(OpenfoamFlow::new(
                foam,
                spec,
                openfoam_case_dir(cases_dir, flow_plan.mesh, axis),
                particles.darcy_velocity,
            ))
        }
    };
    // The pore space the flow is solved in (flow.surface at the image grid); the particles'
    // walls are the same surface, refined (`wall_mask`).
    let flow_space = surface_grid(fluid, flow_plan.surface, 1);
    let stage = Stage::start(&format!("clean-bed flow along {axis}"));
    let flow = flow_solver.solve(&flow_space)?;
    stage.finish();

    let k0 = flow.permeability();
    let length = flow_space.dims[axis.index()] as f64 * fluid.voxel_size;
    let porosity = flow_space.porosity();
    let pore_volume_time = porosity * length / particles.darcy_velocity;
    let duration = particles.pore_volumes * pore_volume_time;
    let cross_section =
        flow_space.dims.iter().product::<usize>() as f64 * flow_space.voxel_size.powi(3) / length;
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
        plan_sha256: Some(checkpoints.plan_sha256.clone()),
    };
    write_json(&out.join(SAMPLE_FILE), &sample)?;
    let schedule = Schedule {
        axis,
        interval: particles.interval.unwrap_or(pore_volume_time / 50.0),
        duration,
        flow_update: particles.flow_update,
        pore_volume_time,
        wall_refine: wall_refine_of(fluid, particles),
    };
    let near_wall = near_wall_choice(fluid, axis, particles)?;
    // The walls' pore space is built once: its percolation diameter is reported, and the DEM's
    // signed distance is taken from it.
    let wall_space = wall_mask(
        fluid,
        schedule.wall_refine,
        flow_plan.surface.pore_surface(),
    )
    .context("particles: pore walls")?;
    let wall_percolation_diameter_m = match analysed {
        Some((refine, d)) if refine == schedule.wall_refine => Some(d),
        _ => wall_percolation_diameter(
            fluid,
            schedule.wall_refine,
            flow_plan.surface.pore_surface(),
            axis,
        )?,
    };
    let walls = WallField::from_mask_closed(&wall_space, axis).context("particles: pore walls")?;
    drop(wall_space);
    let mut dem = particles.dem.clone();
    dem.faxen = near_wall.faxen;
    let mut native: Option<NativeParticles> = None;
    let mut external: Option<LiggghtsParticles> = None;
    let solver: &mut dyn ParticleSolver = match particles.solver {
        ParticleSolverKind::Native => native.insert(NativeParticles::new(
            dem.clone(),
            &flow_space,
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
                wall_mesh: particles.liggghts_walls,
                library: None,
                step_time_limit: particles.step_time_limit,
            };
            external.insert(
                LiggghtsParticles::new(
                    dem.clone(),
                    &flow_space,
                    flow.as_ref(),
                    Some((axis, particles.concentration)),
                    &setup,
                )
                .context("particles (LIGGGHTS)")?,
            )
        }
    };
    // The records are rewritten after every interval (events.csv by the frame writer after the
    // particles advanced, the interval table here), so an interrupted run can be post-processed;
    // the frame writer's series is part of the checkpoint, so it restores through it.
    let mut frames = FrameWriter::new(solver, out.to_path_buf());
    let (state, flow) = match checkpoints.restore(axis, flow_solver, &mut frames)? {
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
    // a resumed run's table starts with the intervals of its checkpoint
    let mut rows: Vec<IntervalRecord> = state.intervals.clone();
    let mut record_error = None;
    let run = run_loop_from(
        &flow_space,
        &walls,
        &schedule,
        flow_solver,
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
        boundary,
    )?;
    if let Some(e) = frames.error().or(record_error) {
        return Err(e.context("writing the records during the run"));
    }
    stage.finish();
    let exchange = match external {
        Some(lg) => Some(lg.close().context("particles (LIGGGHTS): closing")?),
        None => None,
    };
    let solves = match (&native_flow, &foam_flow) {
        (Some(n), _) => Some(("native", &n.solves)),
        (None, Some(f)) => Some(("OpenFOAM", &f.solves)),
        (None, None) => None,
    };
    if let Some((solver_name, solves)) = solves {
        // the warm start's saving, solve by solve (the clean bed starts from rest)
        write_atomic(
            &out.join("tables").join(format!("flow_solves_{axis}.csv")),
            flow_solves_csv(solves, out).as_bytes(),
        )?;
        if !crate::progress::is_quiet() {
            for (n, s) in solves.iter().enumerate() {
                eprintln!("{}", flow_solve_line(solver_name, n, s, out));
            }
        }
    }
    let clean_flow = match (native_flow, &foam_flow) {
        (Some(n), _) => n.into_clean_field().map(|f| outcome_of_native(f, 1)),
        (None, Some(f)) => f.first_solve().map(outcome_of_openfoam),
        (None, None) => None,
    }
    .context("particles: the clean-bed flow is missing")?;
    let checks = super::run_checks::check_run(&run, &run.intervals, &dem, pore_volume_time);
    let work = WorkReport {
        work: run.particle_work,
        particle_steps_per_s_per_thread: run.particle_work.steps_per_s_per_thread(),
        wall_refine: schedule.wall_refine,
        near_wall,
        wall_percolation_diameter_m,
    };
    Ok(ParticleOutcome {
        clean_flow,
        run,
        work,
        particle_solver: match particles.solver {
            ParticleSolverKind::Native => "native",
            ParticleSolverKind::Liggghts => "liggghts",
        },
        exchange,
        checks,
    })
}

/// Per particle id: its final fate (the type `post::records` reads back), from the event record.
pub fn final_fates(events: &[ParticleEvent]) -> std::collections::BTreeMap<u64, FateRecord> {
    let mut fates = std::collections::BTreeMap::new();
    for e in events {
        let fate = match e.kind {
            EventKind::Injected | EventKind::Released => FateRecord::InFlight,
            EventKind::Exited => FateRecord::Exited {
                time: e.time,
                position: e.position,
            },
            EventKind::Retained(mechanism) => FateRecord::Retained {
                time: e.time,
                position: e.position,
                mechanism,
            },
        };
        fates.insert(e.id, fate);
    }
    fates
}

/// events.csv: one row per injected particle, its final fate and where it was injected (the
/// columns of `post::records::EVENTS_HEADER`).
pub fn events_csv(events: &[ParticleEvent]) -> String {
    let mut injected = std::collections::BTreeMap::new();
    for e in events {
        if e.kind == EventKind::Injected {
            injected.insert(e.id, (e.diameter, e.time, e.position));
        }
    }
    let fates = final_fates(events);
    let mut csv = format!("{EVENTS_HEADER}\n");
    for (id, (d, t0, p0)) in &injected {
        let (fate, t, p, m) = match fates.get(id) {
            Some(FateRecord::Exited { time, position }) => {
                ("exited", Some(*time), Some(*position), "")
            }
            Some(FateRecord::Retained {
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
            "{id},{d:e},{t0:e},{fate},{},{},{},{},{m},{:e},{:e},{:e}\n",
            num(t),
            num(p.map(|p| p[0])),
            num(p.map(|p| p[1])),
            num(p.map(|p| p[2])),
            p0[0],
            p0[1],
            p0[2]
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

/// A case folder as the run shows it: relative to the run folder `out` when inside it.
fn shown_case(dir: &Path, out: &Path) -> String {
    dir.strip_prefix(out).unwrap_or(dir).display().to_string()
}

/// tables/flow_solves_<axis>.csv: one row per flow solve of a coupled run (case: the external
/// solver's folder, `-` for the native solver).
pub fn flow_solves_csv(solves: &[FlowSolveRecord], out: &Path) -> String {
    let mut csv = String::from("solve,start,iterations,cells,permeability_m2,time_s,case\n");
    for (n, s) in solves.iter().enumerate() {
        csv.push_str(&format!(
            "{n},{},{},{},{:e},{:.3},{}\n",
            if s.warm_start { "warm" } else { "cold" },
            s.iterations,
            s.cells,
            s.permeability,
            s.time_s,
            s.case_dir
                .as_deref()
                .map_or_else(|| "-".to_string(), |d| shown_case(d, out))
        ));
    }
    csv
}

/// The run log's line for one flow solve of `solver`.
fn flow_solve_line(solver: &str, n: usize, s: &FlowSolveRecord, out: &Path) -> String {
    let what = if n == 0 {
        "clean bed".to_string()
    } else {
        format!("re-solve {n}")
    };
    let case = s
        .case_dir
        .as_deref()
        .map(|d| format!(" ({})", shown_case(d, out)))
        .unwrap_or_default();
    format!(
        "{solver} {what}: {} start, {} iterations, {} cells, k = {:.4e} m2, {:.1} s{case}",
        if s.warm_start { "warm" } else { "cold" },
        s.iterations,
        s.cells,
        s.permeability,
        s.time_s,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::post::records::events_from_reader;
    use std::path::PathBuf;

    fn event(id: u64, kind: EventKind, time: f64, x: f64) -> ParticleEvent {
        ParticleEvent {
            id,
            kind,
            time,
            position: [x, 1e-5, 2e-5],
            diameter: 1e-5,
        }
    }

    #[test]
    fn events_csv_reads_back_with_injection_positions_and_final_fates() {
        let events = [
            event(0, EventKind::Injected, 1e-3, 5.1e-6),
            event(1, EventKind::Injected, 2e-3, 5.2e-6),
            event(2, EventKind::Injected, 3e-3, 5.3e-6),
            event(0, EventKind::Exited, 4e-2, 3.2e-4),
            event(1, EventKind::Retained(Mechanism::Bridging), 5e-2, 1e-4),
            event(2, EventKind::Retained(Mechanism::Straining), 6e-2, 2e-4),
            event(2, EventKind::Released, 7e-2, 2e-4),
        ];
        let text = events_csv(&events);
        assert!(text.starts_with(&format!("{EVENTS_HEADER}\n")));
        let rows = events_from_reader(text.as_bytes(), "events.csv").unwrap();
        assert_eq!(rows.len(), 3);
        for (r, x0) in rows.iter().zip([5.1e-6, 5.2e-6, 5.3e-6]) {
            assert_eq!(r.injected_position, Some([x0, 1e-5, 2e-5]));
        }
        assert_eq!(
            rows[0].fate,
            FateRecord::Exited {
                time: 4e-2,
                position: [3.2e-4, 1e-5, 2e-5]
            }
        );
        assert!(matches!(
            rows[1].fate,
            FateRecord::Retained {
                mechanism: Mechanism::Bridging,
                ..
            }
        ));
        // released after its capture: in flight again
        assert_eq!(rows[2].fate, FateRecord::InFlight);
        assert_eq!(rows[2].injected_s, 3e-3);
    }

    #[test]
    fn flow_solves_are_tabled_for_either_solver() {
        let record = |warm, dir: Option<&str>| FlowSolveRecord {
            warm_start: warm,
            iterations: 12,
            permeability: 1.5e-12,
            cells: 1000,
            time_s: 2.25,
            case_dir: dir.map(PathBuf::from),
        };
        let out = Path::new("out/run");
        let csv = flow_solves_csv(
            &[
                record(false, None),
                record(true, Some("out/run/cases/openfoam_x_resolve1")),
            ],
            out,
        );
        assert_eq!(
            csv,
            "solve,start,iterations,cells,permeability_m2,time_s,case\n\
             0,cold,12,1000,1.5e-12,2.250,-\n\
             1,warm,12,1000,1.5e-12,2.250,cases/openfoam_x_resolve1\n"
        );
        assert_eq!(
            flow_solve_line("native", 0, &record(false, None), out),
            "native clean bed: cold start, 12 iterations, 1000 cells, k = 1.5000e-12 m2, 2.2 s"
        );
        assert_eq!(
            flow_solve_line("OpenFOAM", 1, &record(true, Some("out/run/cases/of")), out),
            "OpenFOAM re-solve 1: warm start, 12 iterations, 1000 cells, k = 1.5000e-12 m2, 2.2 s (cases/of)"
        );
    }
}
