//! Stage 2: the clean-bed flow along each requested axis with the native Stokes solver.

use super::plan::{FlowDrive, FlowPlan, FlowSolverKind, SideCondition};
use crate::geom::Axis;
use crate::image::voxel::PoreMask;
use crate::native::stokes::{self, Drive, FluidField, Sides, StokesParams};
use crate::progress::Stage;
use anyhow::{bail, Context, Result};
use serde::Serialize;

/// 1 mD in m².
pub const MILLIDARCY_M2: f64 = 9.869233e-16;

/// Darcy permeability along one axis.
#[derive(Clone, Debug, Serialize)]
pub struct Permeability {
    pub axis: Axis,
    pub k_m2: f64,
    #[serde(rename = "k_mD")]
    pub k_md: f64,
}

/// What a flow solve reports besides k.
#[derive(Clone, Debug, Serialize)]
pub struct FlowSummary {
    pub axis: Axis,
    pub solver: &'static str,
    pub flow_rate_m3_s: f64,
    pub mean_pore_velocity_m_s: f64,
    pub darcy_velocity_m_s: f64,
    pub fluid_voxels: usize,
    /// Pore voxels of the cluster not on any through-flow path, dropped by the solver.
    pub dropped_voxels: usize,
    pub iterations: usize,
    pub converged: bool,
    /// True relative residual ‖b − Kx‖/‖b‖ of the returned field.
    pub final_residual: f64,
    pub bytes_per_fluid_voxel: f64,
    pub setup_s: f64,
    pub solve_s: f64,
}

/// The solver parameters for one axis of a flow plan.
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
        ..StokesParams::default()
    }
}

/// Solve the flow through `fluid` (the percolating cluster along `axis`).
pub fn solve_flow(fluid: &PoreMask, flow: &FlowPlan, axis: Axis) -> Result<FluidField> {
    if flow.solver == FlowSolverKind::OpenFoam {
        bail!("flow.solver: openfoam is not available in this build yet; use `solver: native`");
    }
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

pub fn permeability(field: &FluidField) -> Permeability {
    Permeability {
        axis: field.axis,
        k_m2: field.permeability_m2,
        k_md: field.permeability_m2 / MILLIDARCY_M2,
    }
}

pub fn summary(field: &FluidField) -> FlowSummary {
    FlowSummary {
        axis: field.axis,
        solver: "native",
        flow_rate_m3_s: field.flow_rate_m3_s,
        mean_pore_velocity_m_s: field.mean_pore_velocity,
        darcy_velocity_m_s: field.darcy_velocity,
        fluid_voxels: field.fluid_voxels,
        dropped_voxels: field.dropped_voxels,
        iterations: field.iterations,
        converged: field.converged,
        final_residual: field.final_residual,
        bytes_per_fluid_voxel: field.bytes_per_fluid_voxel,
        setup_s: field.setup_s,
        solve_s: field.solve_s,
    }
}
