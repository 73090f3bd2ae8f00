//! Stage 2: the clean-bed flow along each requested axis, with the native Stokes solver or
//! OpenFOAM's simpleFoam on the voxel hex mesh; both give the same [`FlowOutcome`].

use super::plan::{FlowDrive, FlowMeshKind, FlowPlan, FlowSolverKind, FlowSurface, SideCondition};
use super::resolution::{NoEstimate, ResolutionEstimate};
use crate::coupling::openfoam::{solve_case, FoamSolve};
use crate::foam::case::CaseSpec;
use crate::foam::run::{CheckMeshSummary, Openfoam};
use crate::foam::tet_case::{MeshRoute, TetMesh};
use crate::geom::Axis;
use crate::image::resample::upsample_mask;
use crate::image::smooth::{
    smoothed_surface, smoothed_surface_staircase, SURFACE_SMOOTHING_VOXELS,
};
use crate::image::voxel::PoreMask;
use crate::mesh::surface::SurfaceCheck;
use crate::mesh::voxel_hex;
use crate::native::stokes::{self, Drive, FluidField, Sides, StokesParams};
use crate::progress::Stage;
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::borrow::Cow;
use std::path::{Path, PathBuf};

/// 1 mD in m².
pub const MILLIDARCY_M2: f64 = 9.869233e-16;

/// Darcy permeability along one axis.
#[derive(Clone, Debug, Serialize)]
pub struct Permeability {
    pub axis: Axis,
    pub k_m2: f64,
    #[serde(rename = "k_mD")]
    pub k_md: f64,
    /// Estimated relative discretisation error of k (k / k_converged − 1, from probe
    /// sub-volumes: `resolution.rs`; `flow[].resolution` has how), when estimated.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub discretisation_error: Option<f64>,
}

impl Permeability {
    pub fn new(axis: Axis, k_m2: f64) -> Self {
        Permeability {
            axis,
            k_m2,
            k_md: k_m2 / MILLIDARCY_M2,
            discretisation_error: None,
        }
    }
}

/// A flow's resolution estimate, or why it has none.
#[derive(Clone, Debug, Serialize)]
#[serde(untagged)]
pub enum Resolution {
    Estimated(ResolutionEstimate),
    None(NoEstimate),
}

/// What a flow solve reports besides k.
#[derive(Clone, Debug, Serialize)]
pub struct FlowSummary {
    pub axis: Axis,
    /// "native" or "openfoam".
    pub solver: &'static str,
    pub flow_rate_m3_s: f64,
    /// Superficial velocity Q/A over the bulk cross-section, m/s.
    pub darcy_velocity_m_s: f64,
    /// Flow cells per voxel edge (flow.refine): the flow grid splits each voxel refine³.
    pub refine: usize,
    /// Fluid cells of the flow grid that carry flow (the percolating pore voxels × refine³).
    pub fluid_voxels: usize,
    pub iterations: usize,
    pub converged: bool,
    /// Native only: true relative residual ‖b − Kx‖/‖b‖ of the returned field.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub final_residual: Option<f64>,
    /// Native only: solver memory per fluid voxel, bytes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bytes_per_fluid_voxel: Option<f64>,
    /// OpenFOAM only: the case folder, rerunnable by hand with its Allrun.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub case_dir: Option<String>,
    /// OpenFOAM only: the mesh and its quality as checkMesh reports it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mesh: Option<MeshReport>,
    /// Wall time of the solve including meshing, s.
    pub time_s: f64,
    /// Native only: of `time_s`, the setup (grid, wall closure, multigrid hierarchy) and the
    /// iterations, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub setup_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iterations_s: Option<f64>,
    /// The discretisation error of k estimated on probe sub-volumes (`resolution.rs`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub resolution: Option<Resolution>,
}

/// OpenFOAM's mesh of the pore space.
#[derive(Clone, Debug, Serialize)]
pub struct MeshReport {
    /// "voxel" or "gmsh".
    pub route: &'static str,
    /// checkMesh's numbers and verdict.
    pub check_mesh: CheckMeshSummary,
    /// gmsh route: the marching-cubes surface gmsh meshed (voxel units).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub surface: Option<SurfaceCheck>,
    /// gmsh route: the script that meshed (pore.geo, or the fallback pore_keep_surface.geo).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gmsh_script: Option<String>,
}

/// A solved flow, whichever solver produced it.
pub struct FlowOutcome {
    pub permeability: Permeability,
    pub summary: FlowSummary,
    pub dims: [usize; 3],
    pub voxel_size: f64,
    /// The solved field, as the solver keeps it.
    pub field: SolvedField,
    /// One row per solver iteration: how the flow rate (hence k) approached its final value.
    pub convergence: Vec<ConvergenceRow>,
}

/// A solved field for the outputs (vtk/flow_<axis>.vti), kept as compact as its solver gives it.
pub enum SolvedField {
    /// The native solver's field: sparse (fluid cells only; about 36 bytes each), its MAC face
    /// velocities averaged to voxel centres when written.
    Native(Box<FluidField>),
    /// Velocity at voxel centres, m/s, x fastest, zero in solid (OpenFOAM; no pressure).
    Centres(Vec<[f32; 3]>),
}

/// One iteration of a flow solve, as written to tables/flow_convergence_<axis>.csv.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConvergenceRow {
    pub iteration: usize,
    /// Wall time since the flow stage started (native: setup included; OpenFOAM: meshing
    /// included), s.
    pub elapsed_s: f64,
    /// Flow rate through the sample at this iteration, m³/s.
    pub flow_rate_m3_s: f64,
    /// Relative preconditioned residual estimate (native only).
    pub relative_residual: Option<f64>,
}

/// The native solver's parameters for one axis of a flow plan.
pub fn stokes_params(flow: &FlowPlan, axis: Axis) -> StokesParams {
    StokesParams {
        axis,
        drive: match flow.drive {
            FlowDrive::PressureDrop(pa) => Drive::PressureDrop { pa },
            FlowDrive::BodyForce(pa_per_m) => Drive::BodyForce { pa_per_m },
        },
        sides: match flow.sides {
            SideCondition::Wall => Sides::Wall,
            SideCondition::Symmetry => Sides::Symmetry,
            SideCondition::Periodic => Sides::Periodic,
        },
        viscosity: flow.viscosity,
        tolerance: flow.tolerance,
        max_iterations: flow.max_iterations,
        wall_closure: flow.wall_closure,
        ..StokesParams::default()
    }
}

/// The grid the flow is solved on, at flow.refine r (cells of edge voxel/r), in the pore
/// surface of flow.surface: the smoothed surface ([`smoothed_surface`], the mask of the fine
/// cell centres inside it with the level kept for the native solver's sub-voxel walls), or the
/// staircase (`fluid` itself, every voxel split into r³ cells: upsampling keeps face
/// connectivity, so the percolating cluster of the fine grid is the fine grid of the
/// percolating cluster).
pub fn flow_grid<'a>(fluid: &'a PoreMask, flow: &FlowPlan) -> Cow<'a, PoreMask> {
    surface_grid(fluid, flow.surface, flow.refine)
}

/// `fluid` on a grid `refine` times finer in `surface` (see [`flow_grid`]).
pub fn surface_grid(fluid: &PoreMask, surface: FlowSurface, refine: usize) -> Cow<'_, PoreMask> {
    match surface {
        FlowSurface::Smoothed => {
            Cow::Owned(smoothed_surface(fluid, refine, SURFACE_SMOOTHING_VOXELS))
        }
        FlowSurface::Staircase if refine > 1 => Cow::Owned(upsample_mask(fluid, refine)),
        FlowSurface::Staircase => Cow::Borrowed(fluid),
    }
}

/// Solve the flow through `fluid` (the percolating cluster along `axis`, on the image grid);
/// external cases go under `cases_dir`. The outcome is on the flow grid ([`flow_grid`]).
pub fn solve_flow(
    fluid: &PoreMask,
    flow: &FlowPlan,
    axis: Axis,
    cases_dir: &Path,
) -> Result<FlowOutcome> {
    match flow.solver {
        FlowSolverKind::Native => solve_native(&flow_grid(fluid, flow), flow, axis)
            .map(|f| outcome_of_native(f, flow.refine)),
        // the case writer splits the voxels itself (flow.refine is in the case spec), so that
        // the case says so in its comments
        FlowSolverKind::OpenFoam => solve_openfoam(fluid, flow, axis, cases_dir),
    }
}

/// The native solve itself (also the coupling loop's flow solver).
pub fn solve_native(fluid: &PoreMask, flow: &FlowPlan, axis: Axis) -> Result<FluidField> {
    let params = stokes_params(flow, axis);
    let stage = Stage::start(&format!("Stokes flow along {axis}"));
    let field = stokes::solve(fluid, &params, None, &mut |p| {
        if p.iteration % 5 == 0 {
            stage.note(&format!(
                "iteration {}, Q = {:.6e} m3/s, change {:.1e}",
                p.iteration, p.flow_rate_m3_s, p.relative_change
            ));
        }
    })
    .with_context(|| format!("flow (native Stokes, axis {axis})"))?;
    stage.finish();
    if !field.converged {
        bail!(
            "flow (native Stokes, axis {axis}): not converged after {} iterations (flow.max_iterations); the flow rate still changes by more than flow.tolerance = {:e}",
            field.iterations,
            flow.tolerance
        );
    }
    Ok(field)
}

/// The run's flow outputs of a native solve on a grid refined `refine` times (the field is
/// kept as it is: sparse).
pub fn outcome_of_native(field: FluidField, refine: usize) -> FlowOutcome {
    let convergence = field
        .residual_history
        .iter()
        .zip(&field.flow_rate_history_m3_s)
        .zip(&field.elapsed_history_s)
        .enumerate()
        .map(|(i, ((&r, &q), &t))| ConvergenceRow {
            iteration: i + 1,
            elapsed_s: t,
            flow_rate_m3_s: q,
            relative_residual: Some(r),
        })
        .collect();
    FlowOutcome {
        permeability: Permeability::new(field.axis, field.permeability_m2),
        summary: FlowSummary {
            axis: field.axis,
            solver: "native",
            flow_rate_m3_s: field.flow_rate_m3_s,
            darcy_velocity_m_s: field.darcy_velocity,
            refine,
            fluid_voxels: field.fluid_voxels,
            iterations: field.iterations,
            converged: field.converged,
            final_residual: Some(field.final_residual),
            bytes_per_fluid_voxel: Some(field.bytes_per_fluid_voxel),
            case_dir: None,
            mesh: None,
            time_s: field.time_s,
            setup_s: Some(field.setup_s),
            iterations_s: Some(field.solve_s),
            resolution: None,
        },
        dims: field.dims,
        voxel_size: field.voxel_size,
        convergence,
        field: SolvedField::Native(Box::new(field)),
    }
}

/// The OpenFOAM case of `flow` along `axis` (also written by `poretrap export`).
pub fn case_spec(
    flow: &FlowPlan,
    axis: Axis,
    pressure_drop: f64,
    wm_project_dir: std::path::PathBuf,
) -> Result<CaseSpec> {
    Ok(CaseSpec {
        axis,
        pressure_drop,
        viscosity: flow.viscosity,
        density: flow.density,
        sides: match flow.sides {
            SideCondition::Wall => voxel_hex::SideCondition::Wall,
            SideCondition::Symmetry => voxel_hex::SideCondition::Symmetry,
            SideCondition::Periodic => {
                bail!("flow.sides: periodic is not available with solver openfoam")
            }
        },
        processes: flow.processes,
        max_iterations: flow.max_iterations,
        wm_project_dir,
        mesh: match flow.mesh {
            FlowMeshKind::Voxel => MeshRoute::Voxel,
            FlowMeshKind::Gmsh => MeshRoute::Gmsh(TetMesh::default()),
        },
        refine: flow.refine,
        ..CaseSpec::default()
    })
}

/// The folder of the OpenFOAM case of `mesh` along `axis`, under a run's (or an exported
/// folder's) `cases_dir`: `openfoam_<axis>` (voxel route) or `openfoam_gmsh_<axis>`. `run` and
/// `export` both name their cases by this.
pub fn openfoam_case_dir(cases_dir: &Path, mesh: FlowMeshKind, axis: Axis) -> PathBuf {
    cases_dir.join(match mesh {
        FlowMeshKind::Voxel => format!("openfoam_{axis}"),
        FlowMeshKind::Gmsh => format!("openfoam_gmsh_{axis}"),
    })
}

/// The OpenFOAM installation and the case settings of `flow` along `axis`.
pub fn openfoam_setup(flow: &FlowPlan, axis: Axis) -> Result<(Openfoam, CaseSpec)> {
    let FlowDrive::PressureDrop(pressure_drop) = flow.drive else {
        bail!("flow.body_force: the OpenFOAM route is driven by a pressure drop");
    };
    let mut foam = Openfoam::locate(flow.openfoam_dir.as_deref(), None, flow.processes > 1)?;
    foam.step_time_limit = flow.step_time_limit;
    let spec = case_spec(flow, axis, pressure_drop, foam.wm_project_dir.clone())?;
    Ok((foam, spec))
}

fn solve_openfoam(
    fluid: &PoreMask,
    flow: &FlowPlan,
    axis: Axis,
    cases_dir: &Path,
) -> Result<FlowOutcome> {
    let (foam, spec) = openfoam_setup(flow, axis)?;
    let dir = openfoam_case_dir(cases_dir, flow.mesh, axis);
    let stage = Stage::start(&format!("OpenFOAM simpleFoam along {axis}"));
    let mut progress = |p: &crate::foam::run::Progress| {
        if p.iteration % 10 == 0 {
            stage.note(&format!(
                "iteration {}, Q = {:.6e} m3/s",
                p.iteration, p.flow_rate
            ));
        }
    };
    // the voxel mesh of the smoothed surface is its staircase at the flow grid: the fine mask,
    // meshed one hex per fine voxel
    let (mesh_of, spec) = match (flow.mesh, flow.surface) {
        (FlowMeshKind::Voxel, FlowSurface::Smoothed) => (
            smoothed_surface_staircase(fluid, flow.refine, SURFACE_SMOOTHING_VOXELS),
            CaseSpec { refine: 1, ..spec },
        ),
        _ => (fluid.clone(), spec),
    };
    let solve = solve_case(
        &foam,
        &dir,
        &mesh_of,
        &spec,
        None,
        Some(&mut progress),
        &format!("flow (OpenFOAM, axis {axis})"),
    )?;
    stage.finish();
    let mut outcome = outcome_of_openfoam(&solve);
    outcome.summary.refine = flow.refine;
    Ok(outcome)
}

/// The run's flow outputs of one OpenFOAM solve.
pub fn outcome_of_openfoam(solve: &FoamSolve) -> FlowOutcome {
    let (case, result) = (&solve.case, &solve.result);
    let axis = case.spec.axis;
    let voxel = matches!(case.spec.mesh, MeshRoute::Voxel);
    FlowOutcome {
        permeability: Permeability::new(axis, result.permeability),
        summary: FlowSummary {
            axis,
            solver: "openfoam",
            flow_rate_m3_s: result.flow_rate,
            darcy_velocity_m_s: result.flow_rate / case.bulk_area(),
            refine: case.spec.refine,
            fluid_voxels: case.fluid_voxels,
            iterations: result.iterations as usize,
            converged: result.stagnated,
            final_residual: None,
            bytes_per_fluid_voxel: None,
            case_dir: Some(case.dir.display().to_string()),
            mesh: Some(MeshReport {
                route: if voxel { "voxel" } else { "gmsh" },
                check_mesh: result.mesh.clone(),
                surface: case.surface.clone(),
                gmsh_script: result.gmsh_script.clone(),
            }),
            time_s: solve.time_s,
            setup_s: None,
            iterations_s: None,
            resolution: None,
        },
        dims: case.dims,
        voxel_size: case.voxel_size,
        field: SolvedField::Centres(
            result
                .velocity
                .iter()
                .map(|v| [v[0] as f32, v[1] as f32, v[2] as f32])
                .collect(),
        ),
        convergence: result
            .flow_rate_history
            .iter()
            .map(|&(iteration, elapsed_s, q)| ConvergenceRow {
                iteration: iteration as usize,
                elapsed_s,
                flow_rate_m3_s: q,
                relative_residual: None,
            })
            .collect(),
    }
}
