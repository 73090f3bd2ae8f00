//! OpenFOAM as the coupling loop's flow solver: each (re-)solve writes and runs a voxel-route
//! case (`cases/openfoam_<axis>` for the clean bed, `cases/openfoam_<axis>_resolve<N>` after
//! retained particles were painted in, every folder kept), and hands the particles its cell
//! velocities scaled to the injection's Darcy velocity (Stokes flow is linear in the drive).

use super::flow_stage::{solve_flow, FlowOutcome};
use super::plan::FlowPlan;
use crate::coupling::cell_flow::CellCentredFlow;
use crate::coupling::{FlowSolver, SolvedFlow};
use crate::geom::{volume, Axis};
use crate::image::voxel::PoreMask;
use anyhow::Result;
use std::path::PathBuf;

pub struct FoamFlow {
    pub plan: FlowPlan,
    pub axis: Axis,
    pub darcy_velocity: f64,
    pub cases_dir: PathBuf,
    /// The clean-bed solve, kept for the run's flow outputs.
    pub first: Option<FlowOutcome>,
    solves: usize,
}

impl FoamFlow {
    pub fn new(plan: FlowPlan, axis: Axis, darcy_velocity: f64, cases_dir: PathBuf) -> Self {
        FoamFlow {
            plan,
            axis,
            darcy_velocity,
            cases_dir,
            first: None,
            solves: 0,
        }
    }
}

impl FlowSolver for FoamFlow {
    fn solve(&mut self, fluid: &PoreMask) -> Result<Box<dyn SolvedFlow>> {
        let dir = if self.solves == 0 {
            self.cases_dir.clone()
        } else {
            self.cases_dir.join(format!("resolve{}", self.solves))
        };
        self.solves += 1;
        let out = solve_flow(fluid, &self.plan, self.axis, &dir)?;
        let area = volume(fluid.dims) as f64 / fluid.dims[self.axis.index()] as f64
            * fluid.voxel_size
            * fluid.voxel_size;
        let solved_darcy = out.summary.flow_rate_m3_s / area;
        let scale = self.darcy_velocity / solved_darcy;
        let drop = match self.plan.drive {
            super::plan::FlowDrive::PressureDrop(pa) => pa * scale,
            super::plan::FlowDrive::BodyForce(g) => {
                g * scale * fluid.dims[self.axis.index()] as f64 * fluid.voxel_size
            }
        };
        let flow = CellCentredFlow::new(
            fluid,
            &out.cell_velocity,
            scale,
            out.permeability.k_m2,
            drop,
        );
        if self.first.is_none() {
            self.first = Some(out);
        }
        Ok(Box::new(flow))
    }
}
