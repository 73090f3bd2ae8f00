//! The validated run plan: every value in SI, every path resolved, every default filled.
//!
//! Built by `manifest` from a manifest file; the pipeline never sees YAML.

use crate::geom::Axis;
use crate::image::read::ReadOptions;
use crate::image::segment::Segmentation;
use serde::Serialize;
use std::path::PathBuf;

/// Everything a run needs, checked.
#[derive(Clone, Debug)]
pub struct Plan {
    pub name: String,
    pub seed: u64,
    /// The manifest file this plan came from.
    pub source: PathBuf,
    pub image: ImagePlan,
    pub flow: FlowPlan,
    /// Particle injection and coupling; `None` for a flow-only run.
    pub particles: Option<ParticlePlan>,
    /// Post-processing of the records and the core-scale prediction.
    pub post: crate::post::analysis::PostSettings,
    /// Batch-job resources (`poretrap export`).
    pub hpc: crate::hpc::JobResources,
    /// Which optional outputs are written, and how.
    pub output: OutputPlan,
}

/// The run's optional outputs.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutputPlan {
    /// Cell arrays of vtk/flow_<axis>.vti, in this order; empty: no .vti.
    pub flow_fields: Vec<FlowFieldKind>,
    pub vtk_compression: VtkCompression,
}

/// A cell array of the flow .vti.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlowFieldKind {
    /// `U`, m/s, at voxel centres.
    Velocity,
    /// `p`, Pa (native solver only).
    Pressure,
    /// `fluid`: 1 in the percolating pore voxels, 0 elsewhere.
    Fluid,
}

/// How the .vti's appended binary data is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VtkCompression {
    Zlib,
    None,
}

/// Which particle solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParticleSolverKind {
    Native,
    Liggghts,
}

/// Particles and their coupling to the flow.
#[derive(Clone, Debug)]
pub struct ParticlePlan {
    pub solver: ParticleSolverKind,
    /// LIGGGHTS' wall mesh (ignored by the native DEM).
    pub liggghts_walls: WallMesh,
    /// DEM parameters (fluid properties copied from the flow plan).
    pub dem: crate::native::dem::DemParams,
    /// Injected volume concentration.
    pub concentration: f64,
    /// Darcy velocity of the constant-rate injection, m/s.
    pub darcy_velocity: f64,
    /// Pore volumes to inject.
    pub pore_volumes: f64,
    /// Coupling interval, s (None: 1/50 of a pore volume's injection time).
    pub interval: Option<f64>,
    /// Retained volume / pore volume between flow re-solves.
    pub flow_update: f64,
    /// Refinement of the particles' wall grid (None: `native::dem::wall_refinement`'s rule).
    pub wall_refine: Option<usize>,
    /// Wall correction of the drag (`auto` decided at the run from the pore space; LIGGGHTS
    /// runs are always `None`).
    pub near_wall: crate::native::dem::NearWall,
    /// Wall-clock limit of each request to LIGGGHTS (the manifest's step_time_limit, as the
    /// flow's); `None`: each request's default from its estimate (`liggghts::client`).
    pub step_time_limit: Option<std::time::Duration>,
}

pub use crate::liggghts::deck::WallMesh;

/// Which image, how to read it, how to turn it into a pore mask.
#[derive(Clone, Debug)]
pub struct ImagePlan {
    /// Resolved path of the image file.
    pub path: PathBuf,
    pub read: ReadOptions,
    pub segmentation: Segmentation,
    /// (origin, size) in stored voxels.
    pub crop: Option<([usize; 3], [usize; 3])>,
    /// Integer coarsening factor, >= 1.
    pub downsample: usize,
}

/// The pore surface a flow is solved in (`flow.surface`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FlowSurface {
    /// The ½-level set of the Gaussian-smoothed pore indicator
    /// (`image::smooth::SURFACE_SMOOTHING_VOXELS`).
    Smoothed,
    /// The binary image's voxel faces.
    Staircase,
}

impl FlowSurface {
    /// The surface as the image module names it (its straining threshold and the particles'
    /// walls are taken on the same one).
    pub fn pore_surface(self) -> crate::image::surface_percolation::PoreSurface {
        use crate::image::surface_percolation::PoreSurface;
        match self {
            FlowSurface::Smoothed => PoreSurface::Smoothed {
                sigma_voxels: crate::image::smooth::SURFACE_SMOOTHING_VOXELS,
            },
            FlowSurface::Staircase => PoreSurface::Voxels,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            FlowSurface::Smoothed => "smoothed",
            FlowSurface::Staircase => "staircase",
        }
    }
}

/// Which flow solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlowSolverKind {
    Native,
    OpenFoam,
}

/// How the flow is driven.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FlowDrive {
    /// Pressure drop between inlet and outlet faces, Pa.
    PressureDrop(f64),
    /// Uniform body force density along the axis on a periodic sample, Pa/m.
    BodyForce(f64),
}

/// Boundary condition on the faces parallel to the flow.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SideCondition {
    Wall,
    Symmetry,
    Periodic,
}

/// The flow problem.
#[derive(Clone, Debug)]
pub struct FlowPlan {
    pub solver: FlowSolverKind,
    /// One axis, or all three for the diagonal permeabilities.
    pub axes: Vec<Axis>,
    pub drive: FlowDrive,
    pub sides: SideCondition,
    /// Dynamic viscosity, Pa s.
    pub viscosity: f64,
    /// Fluid density, kg/m³.
    pub density: f64,
    /// Relative change of flow rate at which the solve is converged.
    pub tolerance: f64,
    pub max_iterations: usize,
    /// MPI ranks of an OpenFOAM run.
    pub processes: usize,
    /// Where OpenFOAM's programs are (None: PATH).
    pub openfoam_dir: Option<PathBuf>,
    /// OpenFOAM's mesh of the pore space.
    pub mesh: FlowMeshKind,
    /// Flow cells per voxel edge (>= 1): each voxel is split into refine³ cells of the flow
    /// grid (flow-only runs; the native solver and OpenFOAM's voxel mesh).
    pub refine: usize,
    /// The native solver's no-slip closure at the walls.
    pub wall_closure: crate::native::stokes::WallClosure,
    /// The pore surface of the flow.
    pub surface: FlowSurface,
    /// Probe sub-volumes for the discretisation-error estimate (0: none).
    pub resolution_probes: usize,
    /// `run` warns when the estimated relative discretisation error of k exceeds this.
    pub resolution_tolerance: f64,
    /// Wall-clock limit of each OpenFOAM step (the manifest's top-level step_time_limit);
    /// `None`: each step's default from its estimate (`foam::run::step_limits`).
    pub step_time_limit: Option<std::time::Duration>,
}

/// How OpenFOAM's mesh is made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlowMeshKind {
    /// One hex cell per pore voxel.
    Voxel,
    /// gmsh tetrahedra inside the smoothed pore surface.
    Gmsh,
}
