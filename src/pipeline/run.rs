//! `poretrap run`: the whole pipeline for a plan, writing plan.yaml, results.json,
//! provenance.json, tables/ and vtk/ into the output folder.

use super::checkpoint::{sha256_hex, CheckpointOptions, Interrupted};
use super::flow_stage::{flow_grid, solve_flow, FlowOutcome, FlowSummary, Permeability};
use super::flow_vti::write_flow_vti;
use super::load::load_pore_mask;
use super::output::{write_atomic, write_json};
use super::particle_stage::run_particles;
use super::plan::{OutputPlan, Plan};
use super::post_stage::post_outputs;
use super::provenance::{hash_file, host_name, Provenance};
use super::run_folder::{Claim, RunFolder};
use crate::image::pore_space::{PerAxis, PoreAnalysis};
use crate::image::voxel::PoreMask;
use crate::post::vtk_polydata::{to_vtp_bytes, voxel_surface, voxel_surface_faces};
use crate::progress::Stage;
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Where and how to write a run.
pub struct RunOptions {
    pub out: PathBuf,
    /// The resolved manifest text (plan.yaml).
    pub plan_yaml: String,
    /// The command line, for provenance.
    pub command: Vec<String>,
    /// Wall-clock seconds between checkpoints of a coupled run (0: every coupling interval).
    pub checkpoint_every_s: f64,
    /// Continue from `out/checkpoints/` (plan.yaml is then the one already in `out`).
    pub resume: bool,
    /// Clear poretrap's outputs from `out` first (else a fresh run needs a new or empty
    /// folder).
    pub force: bool,
}

/// results.json.
#[derive(Debug, Serialize)]
pub struct RunResults {
    pub name: String,
    /// The grey threshold that segmented the image (Otsu's for `image.threshold: otsu`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub segmentation_threshold: Option<f64>,
    pub porosity: f64,
    /// Connected porosity along the first flow axis.
    pub connected_porosity: f64,
    /// The straining threshold along each flow axis of the run (`None` along an axis the run
    /// does not flow along, or that does not percolate; `poretrap inspect` takes all three).
    pub percolation_diameter_m: PerAxis<Option<f64>>,
    /// Along the first flow axis.
    pub permeability: Permeability,
    /// Every solved axis.
    pub permeability_by_axis: Vec<Permeability>,
    /// Ratios of the diagonal permeabilities, when two or three axes were solved.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub anisotropy: Option<crate::post::flow_report::Anisotropy>,
    pub flow: Vec<FlowSummary>,
    /// Particle fates, mechanisms, λ, λ(σ), β and the core prediction (runs with particles),
    /// computed from the run's records by the post stage (`poretrap post` recomputes it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub filtration: Option<crate::post::analysis::Filtration>,
    pub timings_s: Timings,
    /// Also in filtration.checks; for the terminal.
    #[serde(skip)]
    pub checks: Option<super::run_checks::RunChecks>,
}

#[derive(Debug, Default, Serialize)]
pub struct Timings {
    pub load: f64,
    pub pore_space: f64,
    pub flow: f64,
    /// The discretisation-error probes (`resolution.rs`).
    pub resolution: f64,
    pub particles: f64,
    pub output: f64,
    /// Post-processing from the records (tables, plots, report).
    pub post: f64,
    pub total: f64,
}

/// Run `plan` and write its outputs into the folder it claims ([`RunFolder`]); returns the
/// results. A failed run leaves no results.json, and status.json says why.
pub fn run(plan: &Plan, options: &RunOptions) -> Result<RunResults> {
    let claim = match (options.resume, options.force) {
        (true, _) => Claim::Resume,
        (false, true) => Claim::Force,
        (false, false) => Claim::New,
    };
    let folder = RunFolder::claim(&options.out, claim, &options.command)?;
    let outcome = run_in(plan, options);
    match &outcome {
        Ok(_) => folder.finished()?,
        Err(e) if e.chain().any(|c| c.is::<Interrupted>()) => folder.stopped(format!("{e:#}"))?,
        Err(e) => folder.failed(e),
    }
    outcome
}

fn run_in(plan: &Plan, options: &RunOptions) -> Result<RunResults> {
    let start = Instant::now();
    let started_unix_s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let out = &options.out;
    write_atomic(&out.join("plan.yaml"), options.plan_yaml.as_bytes())?;
    let checkpoints = CheckpointOptions {
        out: out.clone(),
        plan_sha256: sha256_hex(options.plan_yaml.as_bytes()),
        every_s: options.checkpoint_every_s,
        resume: options.resume,
    };
    let mut timings = Timings::default();

    let stage = Stage::start("reading the image");
    let loaded = load_pore_mask(&plan.image)?;
    timings.load = stage.finish();
    if !loaded.voxel_size_known {
        bail!(
            "{}: image.voxel_size: the image file does not state a voxel size; set it in the manifest (e.g. '5.345 um')",
            plan.source.display()
        );
    }
    let mask = loaded.mask;
    let segmentation_threshold = loaded.threshold;
    super::scene_bounds::check_scene(plan, &mask)
        .map_err(|m| anyhow::anyhow!("{}: {m}", plan.source.display()))?;

    let mut flows: Vec<(Permeability, FlowSummary)> = Vec::new();
    let mut work = None;
    let mut first_space: Option<(f64, f64, PerAxis<Option<f64>>)> = None;
    // One labelling and one distance transform for every axis; only the percolating cluster
    // goes on to the solve (the distance map, 4 bytes a voxel, 256 MB of the 2.9 GB the Berea
    // 400³ solve once held with it, is freed inside), and the labels are let go before the
    // last axis's solve.
    let stage = Stage::start("pore space");
    let mut analysis = Some(
        PoreAnalysis::along(&mask, plan.flow.surface.pore_surface(), &plan.flow.axes)
            .with_context(|| format!("{}: image", plan.source.display()))?,
    );
    timings.pore_space += stage.finish();
    let axes_total = plan.flow.axes.len();
    for (index, &axis) in plan.flow.axes.iter().enumerate() {
        let Some(shared) = analysis.as_ref() else {
            break;
        };
        let stage = Stage::start(&format!("pore space along {axis}"));
        let fluid = shared
            .fluid(axis)
            .with_context(|| format!("{}: flow.axis", plan.source.display()))?;
        let summary = shared.summary(axis);
        let percolation_refine = shared.surface().1;
        if index + 1 == axes_total {
            analysis = None;
        }
        timings.pore_space += stage.finish();
        if first_space.is_none() {
            first_space = Some((
                summary.porosity,
                summary.connected_porosity,
                summary.percolation_diameter_m,
            ));
        }
        let dperc = *summary.percolation_diameter_m.get(axis);
        let t = Instant::now();
        let field = match &plan.particles {
            None => {
                let field = solve_flow(&fluid, &plan.flow, axis, &out.join("cases"))?;
                timings.flow += t.elapsed().as_secs_f64();
                field
            }
            Some(particles) => {
                let outcome = run_particles(
                    &fluid,
                    &plan.flow,
                    particles,
                    axis,
                    &plan.name,
                    out,
                    &checkpoints,
                    dperc.map(|d| (percolation_refine, d)),
                )?;
                // events.csv and tables/intervals.csv were written as the run went
                timings.particles += t.elapsed().as_secs_f64();
                work = Some((
                    outcome.work,
                    outcome.particle_solver,
                    outcome.exchange,
                    outcome.checks,
                ));
                outcome.clean_flow
            }
        };
        let mut field = field;
        let t = Instant::now();
        attach_resolution(&mut field, &fluid, &plan.flow, axis, dperc);
        timings.resolution += t.elapsed().as_secs_f64();
        // Written axis by axis, so that only one solved field is held at a time; the flow
        // outputs are on the flow grid (the image split flow.refine³).
        let t = Instant::now();
        write_flow_outputs(out, &field, &flow_grid(&fluid, &plan.flow), &plan.output)?;
        crate::fault::reached(crate::fault::Point::Outputs);
        timings.output += t.elapsed().as_secs_f64();
        flows.push((field.permeability, field.summary));
    }
    let (porosity, connected_porosity, percolation_diameter_m) =
        first_space.context("flow.axis: no axis to solve")?;
    let t = Instant::now();
    // The same code as `poretrap post`: everything about the particles from the records.
    let checks = work.as_ref().map(|w| w.3.clone());
    let filtration = match work {
        Some((work, particle_solver, exchange, checks)) => {
            let mut f =
                post_outputs(out, &plan.post).context("post-processing the run's records")?;
            f.work = Some(serde_json::to_value(work)?);
            f.particle_solver = Some(particle_solver.to_string());
            f.exchange = exchange.map(serde_json::to_value).transpose()?;
            f.checks = Some(serde_json::to_value(checks)?);
            Some(f)
        }
        None => None,
    };
    timings.post = t.elapsed().as_secs_f64();
    let results = RunResults {
        name: plan.name.clone(),
        segmentation_threshold,
        porosity,
        connected_porosity,
        percolation_diameter_m,
        permeability: flows[0].0.clone(),
        permeability_by_axis: flows.iter().map(|f| f.0.clone()).collect(),
        anisotropy: crate::post::flow_report::anisotropy(
            &flows
                .iter()
                .map(|f| (f.0.axis.name().to_string(), f.0.k_m2))
                .collect::<Vec<_>>(),
        ),
        flow: flows.into_iter().map(|f| f.1).collect(),
        filtration,
        timings_s: Timings {
            total: start.elapsed().as_secs_f64(),
            ..timings
        },
        checks,
    };
    write_json(&out.join("results.json"), &results)?;
    if plan.particles.is_none() {
        write_atomic(&out.join("report.md"), flow_report(&results).as_bytes())?;
    }
    let provenance = Provenance {
        poretrap_version: env!("CARGO_PKG_VERSION"),
        command: options.command.clone(),
        inputs: vec![hash_file(&plan.image.path)?],
        seed: plan.seed,
        host: host_name(),
        threads: rayon::current_num_threads(),
        resumed: options.resume,
        started_unix_s,
        wall_time_s: start.elapsed().as_secs_f64(),
    };
    write_json(&out.join("provenance.json"), &provenance)?;
    // Every result is written: a resume now has nothing left to do.
    checkpoints.remove()?;
    Ok(results)
}

/// Larger voxel-face surfaces are not written (about 100 bytes a face).
const MAX_SURFACE_FACES: usize = 4_000_000;

/// vtk/flow_<axis>.vti (the arrays of `output.flow_fields`: velocity at voxel centres,
/// pressure, fluid mask), vtk/pore_surface.vtp and tables/flow_convergence_<axis>.csv.
fn write_flow_outputs(
    out: &Path,
    field: &FlowOutcome,
    fluid: &PoreMask,
    output: &OutputPlan,
) -> Result<()> {
    let axis = field.summary.axis;
    write_flow_vti(
        &out.join("vtk").join(format!("flow_{axis}.vti")),
        field,
        fluid,
        output,
    )?;
    // The pore surface as voxel faces (a marching-cubes surface is the mesh module's job).
    let faces = voxel_surface_faces(fluid.dims, &fluid.pore);
    if faces <= MAX_SURFACE_FACES {
        let surface = voxel_surface(
            &format!("poretrap pore surface along {axis}: voxel faces between the percolating pore space and solid, m"),
            fluid.dims,
            fluid.voxel_size,
            &fluid.pore,
        );
        let bytes = to_vtp_bytes(surface).context("encoding the pore surface as .vtp")?;
        write_atomic(&out.join("vtk").join("pore_surface.vtp"), &bytes)?;
    }
    if !field.convergence.is_empty() {
        let mut csv = String::from("iteration,elapsed_s,flow_rate_m3_s,relative_residual\n");
        for row in &field.convergence {
            let residual = row.relative_residual.map(|r| format!("{r:e}"));
            csv.push_str(&format!(
                "{},{:.6},{:e},{}\n",
                row.iteration,
                row.elapsed_s,
                row.flow_rate_m3_s,
                residual.unwrap_or_default()
            ));
        }
        write_atomic(
            &out.join("tables")
                .join(format!("flow_convergence_{axis}.csv")),
            csv.as_bytes(),
        )?;
    }
    Ok(())
}

/// Estimates the discretisation error of `field`'s k on probe sub-volumes, records it in the
/// permeability and the flow summary, and warns (on stderr, with the number) when it exceeds
/// flow.resolution_tolerance.
fn attach_resolution(
    field: &mut FlowOutcome,
    fluid: &crate::image::voxel::PoreMask,
    flow: &super::plan::FlowPlan,
    axis: crate::geom::Axis,
    dperc: Option<f64>,
) {
    use super::flow_stage::Resolution;
    let stage = Stage::start(&format!("resolution probes along {axis}"));
    let estimate = super::resolution::estimate(fluid, flow, axis, flow.resolution_probes, dperc);
    stage.finish();
    match estimate {
        Ok(e) => {
            field.permeability.discretisation_error = Some(e.relative_error);
            if e.relative_error.abs() > flow.resolution_tolerance {
                eprintln!(
                    "warning: flow along {axis}: k's estimated discretisation error is {:+.1} % (band {:+.1} to {:+.1} %, {} probes), above flow.resolution_tolerance = {} %; {}",
                    100.0 * e.relative_error,
                    100.0 * e.relative_error_band[0],
                    100.0 * e.relative_error_band[1],
                    e.probes.len(),
                    100.0 * flow.resolution_tolerance,
                    match e.throat_cells {
                        Some(c) => format!("the narrowest percolating throat is {c:.1} flow cells across; raise flow.refine or use a finer image"),
                        None => "raise flow.refine or use a finer image".into(),
                    }
                );
            }
            field.summary.resolution = Some(Resolution::Estimated(e));
        }
        Err(none) => field.summary.resolution = Some(Resolution::None(none)),
    }
}

/// report.md of a flow-only run.
fn flow_report(results: &RunResults) -> String {
    use super::flow_stage::Resolution;
    use crate::post::flow_report::{flow_report_markdown, AxisRow};
    let mut method = String::new();
    let rows: Vec<AxisRow> = results
        .permeability_by_axis
        .iter()
        .zip(&results.flow)
        .map(|(k, summary)| {
            let (error, cells) = match &summary.resolution {
                Some(Resolution::Estimated(e)) => {
                    method = e.method.clone();
                    (
                        Ok((e.relative_error, e.relative_error_band)),
                        e.throat_cells,
                    )
                }
                Some(Resolution::None(n)) => (Err(n.reason.clone()), None),
                None => (Err("not estimated".to_string()), None),
            };
            AxisRow {
                axis: k.axis.name().to_string(),
                k_m2: k.k_m2,
                k_md: k.k_md,
                error,
                throat_cells: cells,
                solver: summary.solver.to_string(),
                iterations: summary.iterations,
                time_s: summary.time_s,
            }
        })
        .collect();
    flow_report_markdown(&results.name, results.porosity, &rows, &method)
}
