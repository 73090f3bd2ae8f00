//! OpenFOAM behind the coupling loop's [`FlowSolver`]: every re-solve renders a fresh voxel case
//! from the updated pore space (the deposited voxels are no longer cells) and starts simpleFoam
//! from the previous solution copied voxel by voxel (see `foam::warm`); the flow is then
//! scaled to the injection's Darcy velocity, as the native solver's is.

use std::path::PathBuf;

use super::{FlowSolver, SolvedFlow};
use crate::foam::case::{write_case, CaseSpec};
use crate::foam::run::{run_case, Openfoam, RunOptions};
use crate::foam::tet_case::MeshRoute;
use crate::foam::warm::write_warm_start;
use crate::geom::{linear, Dims, Vec3};
use crate::image::voxel::PoreMask;
use crate::native::dem::FluidVelocity;
use crate::proc::supervise::Cancel;
use anyhow::{bail, Context, Result};

/// Velocity from values at voxel centres (zero in solid voxels), trilinear between the eight
/// nearest centres; clamped to the outermost centres at the box faces. First order near walls
/// (the wall value lies on the face, the zero here half a voxel beyond it).
pub struct VoxelCentreVelocity {
    dims: Dims,
    /// Voxel edge, m.
    h: f64,
    u: Vec<Vec3>,
    scale: f64,
}

impl FluidVelocity for VoxelCentreVelocity {
    fn velocity(&self, x: [f64; 3]) -> [f64; 3] {
        let mut lo = [0usize; 3];
        let mut w = [0.0f64; 3];
        for d in 0..3 {
            let s = (x[d] / self.h - 0.5).clamp(0.0, (self.dims[d] - 1) as f64);
            let f = s.floor().min((self.dims[d].max(2) - 2) as f64);
            lo[d] = f as usize;
            w[d] = if self.dims[d] > 1 { s - f } else { 0.0 };
        }
        let mut v = [0.0; 3];
        for c in 0..8 {
            let o = [c & 1, (c >> 1) & 1, (c >> 2) & 1];
            let p: [usize; 3] = std::array::from_fn(|d| (lo[d] + o[d]).min(self.dims[d] - 1));
            let wt: f64 = (0..3)
                .map(|d| if o[d] == 1 { w[d] } else { 1.0 - w[d] })
                .product();
            let u = self.u[linear(self.dims, p[0], p[1], p[2])];
            for d in 0..3 {
                v[d] += wt * u[d];
            }
        }
        v.map(|c| c * self.scale)
    }
}

/// A solved OpenFOAM flow scaled to the injection rate.
pub struct ScaledFoamFlow {
    velocity: VoxelCentreVelocity,
    permeability: f64,
    pressure_drop: f64,
}

impl FluidVelocity for ScaledFoamFlow {
    fn velocity(&self, x: [f64; 3]) -> [f64; 3] {
        self.velocity.velocity(x)
    }
}

impl SolvedFlow for ScaledFoamFlow {
    fn permeability(&self) -> f64 {
        self.permeability
    }
    fn pressure_drop(&self) -> f64 {
        self.pressure_drop
    }
    fn max_speed(&self) -> Option<f64> {
        let v = &self.velocity;
        Some(super::speed_bound_of(v.u.iter().copied()) * v.scale.abs())
    }
}

/// One re-solve: the case folder, simpleFoam's iterations and the permeability.
#[derive(Clone, Debug, PartialEq)]
pub struct FoamSolveRecord {
    pub case_dir: PathBuf,
    pub iterations: u64,
    pub warm_start: bool,
    /// m²
    pub permeability: f64,
    pub cells: usize,
}

/// OpenFOAM (voxel route) with warm starts between re-solves.
pub struct OpenfoamFlow {
    pub foam: Openfoam,
    /// The case settings (the mesh route must be voxel).
    pub spec: CaseSpec,
    /// Cases go to `<cases_dir>/resolve_<n>`.
    pub cases_dir: PathBuf,
    /// Darcy velocity of the injection, m/s.
    pub darcy_velocity: f64,
    /// Previous velocity (m/s) and kinematic pressure (m²/s²) per voxel.
    last: Option<(Vec<Vec3>, Vec<f64>)>,
    pub solves: Vec<FoamSolveRecord>,
    /// Start each solve from rest instead (to measure what the warm start saves).
    pub cold: bool,
}

impl OpenfoamFlow {
    pub fn new(foam: Openfoam, spec: CaseSpec, cases_dir: PathBuf, darcy_velocity: f64) -> Self {
        OpenfoamFlow {
            foam,
            spec,
            cases_dir,
            darcy_velocity,
            last: None,
            solves: Vec::new(),
            cold: false,
        }
    }
}

impl FlowSolver for OpenfoamFlow {
    fn solve(&mut self, fluid: &PoreMask) -> Result<Box<dyn SolvedFlow>> {
        if !matches!(self.spec.mesh, MeshRoute::Voxel) {
            bail!(
                "flow re-solve (OpenFOAM): coupled runs re-mesh the voxels; set flow.mesh: voxel"
            );
        }
        let dir = self
            .cases_dir
            .join(format!("resolve_{}", self.solves.len()));
        let case = write_case(&dir, fluid, &self.spec)
            .with_context(|| format!("flow re-solve (OpenFOAM): writing {}", dir.display()))?;
        let warm = match (&self.last, self.cold) {
            (Some((u, p)), false) => {
                write_warm_start(&case, u, p).context("flow re-solve (OpenFOAM): warm start")?;
                true
            }
            _ => false,
        };
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .context("starting the process supervisor")?;
        let r = runtime
            .block_on(run_case(
                &self.foam,
                &case,
                RunOptions::default(),
                &Cancel::new(),
            ))
            .context("flow re-solve (OpenFOAM)")?;
        if !r.stagnated {
            bail!(
                "flow re-solve (OpenFOAM): the flow rate did not stagnate within {} iterations; the case is kept in {}",
                r.iterations,
                dir.display()
            );
        }
        self.solves.push(FoamSolveRecord {
            case_dir: dir,
            iterations: r.iterations,
            warm_start: warm,
            permeability: r.permeability,
            cells: r.mesh.cells,
        });
        let darcy = r.flow_rate / case.bulk_area();
        let scale = self.darcy_velocity / darcy;
        let flow = ScaledFoamFlow {
            velocity: VoxelCentreVelocity {
                dims: fluid.dims,
                h: fluid.voxel_size,
                u: r.velocity.clone(),
                scale,
            },
            permeability: r.permeability,
            pressure_drop: self.spec.pressure_drop * scale,
        };
        self.last = Some((r.velocity, r.pressure));
        Ok(Box::new(flow))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trilinear_between_voxel_centres() {
        // u_x = i (voxel index) on a 3 x 2 x 1 grid of 2 m voxels.
        let dims = [3, 2, 1];
        let u: Vec<Vec3> = (0..6).map(|n| [(n % 3) as f64, 0.0, 0.0]).collect();
        let f = VoxelCentreVelocity {
            dims,
            h: 2.0,
            u,
            scale: 0.5,
        };
        // Centre of voxel 1 (x = 3 m): 1; halfway to voxel 2 (x = 4 m): 1.5; beyond the last
        // centre: clamped to 2. Times the scale 0.5.
        assert_eq!(f.velocity([3.0, 1.0, 1.0])[0], 0.5);
        assert_eq!(f.velocity([4.0, 2.0, 1.0])[0], 0.75);
        assert_eq!(f.velocity([5.9, 3.9, 1.9])[0], 1.0);
        assert_eq!(f.velocity([0.0, 0.0, 0.0])[0], 0.0);
    }
}
