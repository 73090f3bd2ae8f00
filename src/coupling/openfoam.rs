//! OpenFOAM behind the coupling loop's [`FlowSolver`]. Every solve writes a fresh case from the
//! current pore space (after deposition the painted voxels are no longer cells), so the folders
//! are `<first>` for the clean bed and `<first>_resolve<N>` for the N-th re-solve, all kept to
//! rerun by hand. On the voxel route simpleFoam starts from the previous solution copied voxel
//! by voxel (`foam::warm`); the gmsh route meshes anew and starts from rest. The flow handed to
//! the particles is scaled to the injection's Darcy velocity (Stokes flow is linear in the
//! drive), as the native solver's is, and read through [`CellCentredFlow`].

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::cell_flow::CellCentredFlow;
use super::{FlowSolveRecord, FlowSolver, SolvedFlow};
use crate::foam::case::{write_case, CaseSpec, FoamCase};
use crate::foam::run::{run_case, step_limits, FlowResult, Openfoam, Progress, RunOptions};
use crate::foam::tet_case::MeshRoute;
use crate::foam::warm::write_warm_start;
use crate::geom::Vec3;
use crate::image::voxel::PoreMask;
use crate::proc::supervise::Cancel;
use anyhow::{bail, Context, Result};

/// One finished OpenFOAM solve.
pub struct FoamSolve {
    pub case: FoamCase,
    pub result: FlowResult,
    /// Started from the previous solution (voxel route re-solves).
    pub warm_start: bool,
    /// Wall time from writing the case to reading the results back, s.
    pub time_s: f64,
}

/// The previous solution a voxel case can start from: velocity (m/s) and kinematic pressure
/// (m²/s²) at every voxel of the image grid.
pub struct WarmStart<'a> {
    pub velocity: &'a [Vec3],
    pub pressure: &'a [f64],
}

/// Write the case of `fluid` into `dir`, start it from `start` when given, run every step
/// (each under its wall-clock limit, `foam::run::step_limits`; the case is kept on any
/// failure) and check that the flow rate stagnated. `what` names the step in errors ("flow (OpenFOAM, axis x)").
pub fn solve_case(
    foam: &Openfoam,
    dir: &Path,
    fluid: &PoreMask,
    spec: &CaseSpec,
    start: Option<WarmStart<'_>>,
    progress: Option<&mut (dyn FnMut(&Progress) + Send)>,
    what: &str,
) -> Result<FoamSolve> {
    let clock = Instant::now();
    let case = write_case(dir, fluid, spec)
        .with_context(|| format!("{what}: writing the OpenFOAM case {}", dir.display()))?;
    let warm_start = start.is_some();
    if let Some(s) = start {
        write_warm_start(&case, s.velocity, s.pressure)
            .with_context(|| format!("{what}: warm start of {}", dir.display()))?;
    }
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("starting the process supervisor")?;
    // SIGINT and SIGTERM are poretrap's own (`cli::run`): the run records its end and forwards
    // the signal to every solver's process group (`proc::orphan::terminate_all`).
    let cancel = Cancel::new();
    let result = runtime
        .block_on(run_case(
            foam,
            &case,
            {
                let (mesh, solver) = step_limits(&case, foam.step_time_limit);
                RunOptions {
                    step_timeout: mesh,
                    solver_timeout: Some(solver),
                    progress,
                }
            },
            &cancel,
        ))
        .with_context(|| what.to_string())?;
    if !result.stagnated {
        bail!(
            "{what}: not converged after {} iterations (flow.max_iterations); the outlet flow rate still changes by more than {:e} over {} iterations; the case is kept in {}",
            result.iterations,
            case.spec.stagnation.rel_tol,
            case.spec.stagnation.window,
            dir.display()
        );
    }
    Ok(FoamSolve {
        case,
        result,
        warm_start,
        time_s: clock.elapsed().as_secs_f64(),
    })
}

/// OpenFOAM as the coupling loop's flow solver, with warm starts between re-solves.
pub struct OpenfoamFlow {
    foam: Openfoam,
    spec: CaseSpec,
    /// Folder of the clean-bed case; re-solve N goes to `<first_dir>_resolve<N>`.
    first_dir: PathBuf,
    /// Darcy velocity of the injection, m/s.
    darcy_velocity: f64,
    /// Start every re-solve from rest (to measure what the warm start saves).
    pub cold: bool,
    /// Every solve so far, in order.
    pub solves: Vec<FlowSolveRecord>,
    /// The clean-bed solve, whole (the run's flow outputs are written from it).
    first: Option<FoamSolve>,
    /// Velocity and kinematic pressure per voxel of the latest solve (voxel route only).
    last: Option<(Vec<Vec3>, Vec<f64>)>,
}

impl OpenfoamFlow {
    pub fn new(foam: Openfoam, spec: CaseSpec, first_dir: PathBuf, darcy_velocity: f64) -> Self {
        OpenfoamFlow {
            foam,
            spec,
            first_dir,
            darcy_velocity,
            cold: false,
            solves: Vec::new(),
            first: None,
            last: None,
        }
    }

    /// The clean-bed solve (after the first `solve`).
    pub fn first_solve(&self) -> Option<&FoamSolve> {
        self.first.as_ref()
    }

    /// Folder of the n-th solve (0: the clean bed).
    pub fn case_dir(&self, n: usize) -> PathBuf {
        if n == 0 {
            return self.first_dir.clone();
        }
        let mut name = self.first_dir.file_name().unwrap_or_default().to_owned();
        name.push(format!("_resolve{n}"));
        self.first_dir.with_file_name(name)
    }
}

impl FlowSolver for OpenfoamFlow {
    fn solve(&mut self, fluid: &PoreMask) -> Result<Box<dyn SolvedFlow>> {
        let n = self.solves.len();
        let dir = self.case_dir(n);
        let what = if n == 0 {
            format!("flow (OpenFOAM, axis {})", self.spec.axis)
        } else {
            format!("flow re-solve {n} (OpenFOAM, axis {})", self.spec.axis)
        };
        let voxel = matches!(self.spec.mesh, MeshRoute::Voxel);
        let start = match (&self.last, self.cold) {
            (Some((u, p)), false) if voxel => Some(WarmStart {
                velocity: u,
                pressure: p,
            }),
            _ => None,
        };
        let solve = solve_case(&self.foam, &dir, fluid, &self.spec, start, None, &what)?;
        let r = &solve.result;
        let record = FlowSolveRecord {
            case_dir: Some(dir),
            iterations: r.iterations,
            warm_start: solve.warm_start,
            permeability: r.permeability,
            cells: r.mesh.cells,
            time_s: solve.time_s,
        };
        self.solves.push(record);
        let scale = self.darcy_velocity / (r.flow_rate / solve.case.bulk_area());
        let flow = CellCentredFlow::new(
            fluid,
            &r.velocity,
            scale,
            r.permeability,
            self.spec.pressure_drop * scale,
        );
        self.last = voxel.then(|| (r.velocity.clone(), r.pressure.clone()));
        if self.first.is_none() {
            self.first = Some(solve);
        }
        Ok(Box::new(flow))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolve_folders_sit_beside_the_clean_bed_case() {
        let foam = Openfoam {
            bin_dir: PathBuf::new(),
            wm_project_dir: PathBuf::new(),
            gmsh: None,
            step_time_limit: None,
        };
        let f = OpenfoamFlow::new(
            foam,
            CaseSpec::default(),
            PathBuf::from("out/cases/openfoam_x"),
            1e-4,
        );
        assert_eq!(f.case_dir(0), PathBuf::from("out/cases/openfoam_x"));
        assert_eq!(
            f.case_dir(2),
            PathBuf::from("out/cases/openfoam_x_resolve2")
        );
    }
}
