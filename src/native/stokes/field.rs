//! The converged flow field and what is derived from it.

use serde::Serialize;

use super::sampler::VelocitySampler;
use super::{Drive, Sides};
use crate::geom::{unlinear, Axis, Dims};

/// Result of a Stokes solve, in SI units.
///
/// Velocities are stored where the MAC scheme has them: `face_velocity[c][n]` is the velocity
/// component `c` on the *low* `c`-face of fluid cell `cells[n]` (between the voxel at `-e_c` and
/// it; zero on solid faces). The outlet faces (high face of the last slice, pressure drop only)
/// are in `outlet_cells` / `outlet_velocity`. With a periodic axis the high face of the last slice
/// is the low face of the first. `pressure[n]` is the cell pressure, outlet at 0 Pa (pressure
/// drop) or mean 0 (body force, the periodic part of the pressure).
#[derive(Clone, Debug, Serialize)]
pub struct FluidField {
    /// Dims of the solved grid (the image plus `buffer_slices` at each end of the axis).
    pub dims: Dims,
    pub voxel_size: f64,
    pub axis: Axis,
    pub sides: Sides,
    pub drive: Drive,
    pub viscosity: f64,
    pub buffer_slices: usize,
    /// Darcy permeability along the axis, m² (of the sample between the buffers, if any).
    pub permeability_m2: f64,
    /// Permeability of the whole solved grid including buffers (equal without buffers), m².
    pub permeability_with_buffers_m2: f64,
    /// Volumetric flow rate through a cross-section, m³/s.
    pub flow_rate_m3_s: f64,
    /// Flow through the inlet and the outlet faces (pressure drop only; else both = flow rate).
    pub inlet_flow_m3_s: f64,
    pub outlet_flow_m3_s: f64,
    /// Mean axial velocity over the pore space, m/s.
    pub mean_pore_velocity: f64,
    /// Superficial (Darcy) velocity Q/A, m/s.
    pub darcy_velocity: f64,
    /// Fluid voxels solved for / all voxels.
    pub porosity_solved: f64,
    /// Pore voxels dropped because they are not on a percolating path.
    pub dropped_voxels: usize,
    pub fluid_voxels: usize,
    pub iterations: usize,
    /// Relative (preconditioned) residual estimate per iteration.
    pub residual_history: Vec<f64>,
    /// Flow rate per iteration, m³/s (the quantity the stop rule watches).
    pub flow_rate_history_m3_s: Vec<f64>,
    /// Wall time since the solve started at each iteration, s.
    pub elapsed_history_s: Vec<f64>,
    /// True relative residual ‖b − Kx‖/‖b‖ of the returned field.
    pub final_residual: f64,
    pub converged: bool,
    pub restarts: usize,
    pub warm_started: bool,
    pub multigrid_levels: usize,
    /// Solver memory (index, operator, multigrid, Krylov vectors, solution) per fluid voxel.
    pub bytes_per_fluid_voxel: f64,
    pub setup_s: f64,
    pub solve_s: f64,
    pub time_s: f64,
    #[serde(skip)]
    pub cells: Vec<u32>,
    #[serde(skip)]
    pub face_velocity: [Vec<f64>; 3],
    #[serde(skip)]
    pub outlet_cells: Vec<u32>,
    #[serde(skip)]
    pub outlet_velocity: Vec<f64>,
    #[serde(skip)]
    pub pressure: Vec<f64>,
}

impl FluidField {
    pub(crate) fn periodic(&self) -> [bool; 3] {
        let a = self.axis.index();
        let body = matches!(self.drive, Drive::BodyForce { .. });
        [0, 1, 2].map(|t| {
            if t == a {
                body
            } else {
                matches!(self.sides, Sides::Periodic)
            }
        })
    }

    /// Velocity at voxel centres (mean of the two faces per component), dense, x fastest;
    /// zero in solid voxels.
    pub fn cell_velocity(&self) -> Vec<[f32; 3]> {
        let s = self.sampler();
        let nv = self.dims[0] * self.dims[1] * self.dims[2];
        let mut out = vec![[0.0f32; 3]; nv];
        for &l in &self.cells {
            let [i, j, k] = unlinear(self.dims, l as usize);
            let mut u = [0.0f32; 3];
            for (c, uc) in u.iter_mut().enumerate() {
                let mut hi = [i, j, k];
                hi[c] += 1;
                *uc = (0.5 * (s.face(c, [i, j, k]) + s.face(c, hi))) as f32;
            }
            out[l as usize] = u;
        }
        out
    }

    /// Cell pressures, dense, x fastest; zero in solid voxels.
    pub fn pressure_dense(&self) -> Vec<f32> {
        let nv = self.dims[0] * self.dims[1] * self.dims[2];
        let mut out = vec![0.0f32; nv];
        for (n, &l) in self.cells.iter().enumerate() {
            out[l as usize] = self.pressure[n] as f32;
        }
        out
    }

    /// Net outflow of every fluid cell (m³/s), in the order of `cells`: ≈ 0 when converged.
    pub fn cell_divergence(&self) -> Vec<f64> {
        let s = self.sampler();
        let h2 = self.voxel_size * self.voxel_size;
        self.cells
            .iter()
            .map(|&l| {
                let p = unlinear(self.dims, l as usize);
                let mut d = 0.0;
                for c in 0..3 {
                    let mut hi = p;
                    hi[c] += 1;
                    d += s.face(c, hi) - s.face(c, p);
                }
                d * h2
            })
            .collect()
    }

    /// Velocity sampler for particles (see [`VelocitySampler`]).
    pub fn sampler(&self) -> VelocitySampler {
        VelocitySampler::new(self)
    }
}
