//! Native voxel Stokes solver: steady incompressible Stokes flow in the pore space of a voxel
//! image, no-slip on the pore/solid faces, driven along an axis by a pressure drop or by a
//! periodic body force.
//!
//! # Method, and why
//!
//! **Discretisation: staggered finite volumes (MAC) on the voxels.** Pressures at voxel centres,
//! each velocity component on the voxel faces normal to it. This is the natural finite-volume
//! scheme of a voxel image (the same control volumes as OpenFOAM's voxel hex mesh, with the
//! same 7-point viscous stencil), it is exactly mass conservative (the discrete divergence of the
//! converged field is zero to round-off), and has no spurious pressure modes. A two-relaxation-
//! time lattice Boltzmann scheme is a pseudo-time iteration whose number of steps to a 10⁻⁶
//! flow-rate plateau grows like (size)², with 19 f64 populations (×2) per voxel of traffic.
//!
//! **The geometry is the mask's surface.** With `flow.surface: smoothed` (the default) the
//! mask carries level fields whose trilinear ½-level set is the pore wall
//! (`image::smooth::smoothed_surface`), and the solution converges, as the flow grid is refined
//! (`flow.refine`), to the k of that surface; with `flow.surface: staircase` to the k of the
//! voxel staircase, the limit OpenFOAM's voxel route reaches on the same voxels. The two differ
//! in k far more than in pore volume: on a sphere array the staircase sphere is more resistive
//! than the sphere (about −274/N % for N voxels per cell), on Berea 40³ by 24 %
//! (BENCHMARKS.md).
//!
//! **No-slip** enters the viscous rows of the face velocities next to a wall, with one of two
//! closures (`WallClosure`). `Linear`: the standard ghost value, the mirrored −u for a wall half
//! a voxel away (twice the diagonal weight) and u = 0 one voxel away at a neighbour that is a
//! fluid|solid face; second order for resolved boundary layers but far too conductive in throats
//! 1–4 voxels across (a 2-voxel duct +78 %, Berea at 5.345 µm +31 % at one cell per voxel).
//! `LocalDuct` (the default, `wall_closure.rs`): on the staircase, the wall coefficients that
//! make each face's momentum balance exact for the Poiseuille flow of its local rectangular
//! gap (plane channels and ducts exact at any width); on a surface, the exact plane-gap
//! coefficient of each wall link at the surface's sub-voxel position, and in throats closed in
//! both transverse directions one factor per cross-section from a fine 2D solve of it
//! (`section.rs`). Both closures change only the operator's diagonal.
//!
//! **Memory** (per fluid voxel, Berea crop): index 32 B (6 neighbour u32, one u32 of face flags
//! and packed viscous diagonals, the image index), solution 32 B (f64 u, v, w, p), MINRES 80 B
//! (5 x 4 f32), multigrid fine scratch 12 B plus coarse levels, Darcy weights 6 B (bf16) plus the
//! pressure hierarchy: ~190–200 B, reported in `FluidField::bytes_per_fluid_voxel`.
//!
//! **Solver: MINRES on the symmetric saddle-point system, preconditioned by
//! diag(multigrid V-cycle for the viscous block, Darcy-scale Schur complement).** The system
//! [A Bᵀ; B 0] is symmetric indefinite (with half control volumes at the inlet/outlet faces, see
//! below, it stays symmetric), so MINRES is the short-recurrence Krylov method for it: 5
//! vectors, no restart memory like GMRES. The viscous block A (a Dirichlet-dominated Laplacian
//! per component) gets one V-cycle of a geometric-aggregation multigrid with Galerkin coarse
//! operators (`multigrid.rs`): coarse cells are 2x2x2 blocks that hold fluid, contiguous in the
//! Morton order of the index, and the Galerkin product keeps every fine coupling, so thin throats
//! are not lost on coarse levels as they would be by re-voxelising the image. The Schur
//! complement B A⁻¹ Bᵀ is like the pressure mass matrix / μ at the pore scale but like a Darcy
//! operator −div(k(x) grad) at the sample scale; `schur.rs` approximates its inverse by
//! s·I + α·L_w⁻¹, L_w = B diag(A⁻¹1) Bᵀ, with one V-cycle of the same multigrid for L_w. With
//! the mass matrix alone the iteration count grows like sample length / pore size (Berea 100³:
//! 825 iterations and a false plateau); with the Darcy term it is 126, and 36–45 on SC cells from
//! 20 to 80 voxels per cell (see `examples/stokes_bench.rs`).
//!
//! **Mixed precision.** Krylov vectors and multigrid in f32 (memory traffic is what limits a
//! sparse stencil code), solution and every true residual in f64 with MINRES restarted from the
//! f64 residual (iterative refinement): the result is f64-accurate.
//!
//! **Stopping** on the flow rate: relative change of Q over the last 10 iterations below
//! `tolerance` (see `krylov.rs`), not on a fixed iteration count.
//!
//! # Boundary conditions
//!
//! - Pressure drop: pressure p_in on the inlet plane, 0 on the outlet plane (a Dirichlet value on
//!   the face, the face velocity owning a half control volume, which keeps K symmetric and makes
//!   uniform flows exact), zero tangential velocity on both planes. That is the mirror-symmetric
//!   continuation of the sample: on a cell that is mirror-symmetric along the axis (a sphere
//!   array cell) the pressure drop reproduces the periodic solution exactly.
//! - Body force: periodic along the axis, force per volume on the fluid; k = μ U / f with U the
//!   superficial velocity (the body force plays the role of the mean pressure gradient; the force
//!   on the solid then is f·V_total, including the "buoyancy" part, which matters only if one
//!   normalises by the solid's drag — PHYSICS.md pitfall).
//! - Sides (faces parallel to the flow): wall (no-slip), symmetry (mirror), periodic.
//! - Optional fully fluid buffer slices at inlet and outlet; k is then reported for the sample
//!   from the pressures of the slices that border it, and for the whole grid.
//!
//! Internally everything is in voxel units (h = 1, μ = 1, mean pressure gradient 1), and scaled
//! to SI at the end: k does not depend on the drive, the field is linear in it.

mod error;
mod field;
mod grid;
mod krylov;
mod multigrid;
#[cfg(test)]
mod narrow_tests;
mod operator;
mod par;
mod sampler;
mod schur;
mod section;
mod surface;
#[cfg(test)]
mod tests;
mod wall_closure;

use std::time::Instant;

use serde::{Deserialize, Serialize};

pub use error::StokesError;
pub use field::FluidField;
pub use sampler::VelocitySampler;

use crate::geom::{linear, unlinear, Axis};
use crate::image::voxel::PoreMask;
use grid::{active_bit, Grid, GHOST, NONE};
use operator::Rhs;

/// What drives the flow along the axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Drive {
    /// Inlet minus outlet pressure, Pa.
    PressureDrop { pa: f64 },
    /// Body force per volume on the fluid, Pa/m; the axis is periodic.
    BodyForce { pa_per_m: f64 },
}

/// Boundary condition of the faces parallel to the flow.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sides {
    Wall,
    Symmetry,
    Periodic,
}

/// No-slip term of the face velocities next to a wall (`wall_closure.rs`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WallClosure {
    /// Coefficients from the exact Poiseuille flow of the local rectangular gap: exact for plane
    /// channels and ducts at any width, the default.
    #[default]
    LocalDuct,
    /// The standard ghost value (linear profile to the wall): converges to the same k as the
    /// grid is refined, but 1–4-voxel throats are far too conductive at one cell per voxel.
    Linear,
}

impl WallClosure {
    pub fn name(self) -> &'static str {
        match self {
            WallClosure::LocalDuct => "local_duct",
            WallClosure::Linear => "linear",
        }
    }
}

/// Parameters of one solve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StokesParams {
    pub axis: Axis,
    pub drive: Drive,
    pub sides: Sides,
    /// Dynamic viscosity, Pa s.
    pub viscosity: f64,
    /// Relative change of the flow rate (over 10 iterations) at which the solve stops.
    pub tolerance: f64,
    pub max_iterations: usize,
    /// Fully fluid slices added before the inlet and after the outlet (pressure drop only).
    pub buffer_slices: usize,
    /// No-slip closure at the walls.
    pub wall_closure: WallClosure,
}

impl Default for StokesParams {
    fn default() -> Self {
        StokesParams {
            axis: Axis::X,
            drive: Drive::PressureDrop { pa: 1.0 },
            sides: Sides::Wall,
            viscosity: 1e-3,
            tolerance: 1e-6,
            max_iterations: 20_000,
            buffer_slices: 0,
            wall_closure: WallClosure::LocalDuct,
        }
    }
}

/// Passed to the progress callback after every iteration.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Progress {
    pub iteration: usize,
    pub flow_rate_m3_s: f64,
    /// Relative change of the flow rate over the last 10 iterations.
    pub relative_change: f64,
    /// Relative preconditioned residual estimate.
    pub residual: f64,
    /// Wall time since the solve started (setup included), s.
    pub elapsed_s: f64,
}

/// Solves for the flow in the pore voxels of `mask` (pore = fluid). Pore voxels off every
/// percolating path are dropped (reported in `dropped_voxels`); an image without one is an error.
/// `warm_start`: a field solved before on the same image and parameters kind (typically before
/// some pore voxels became solid); it is the initial guess.
pub fn solve(
    mask: &PoreMask,
    params: &StokesParams,
    warm_start: Option<&FluidField>,
    progress: &mut dyn FnMut(&Progress),
) -> Result<FluidField, StokesError> {
    let t0 = Instant::now();
    validate(mask, params)?;
    let pressure_drive = matches!(params.drive, Drive::PressureDrop { .. });
    let buffers = if pressure_drive {
        params.buffer_slices
    } else {
        0
    };
    let padded;
    let m = if buffers > 0 {
        padded = pad(mask, params.axis.index(), buffers);
        &padded
    } else {
        mask
    };
    let g = Grid::build(m, params)?;
    let axis = g.axis;
    let h = m.voxel_size;
    let mu = params.viscosity;
    let na = m.dims[axis] as f64;
    let area = (m.dims[0] * m.dims[1] * m.dims[2]) as f64 / na;
    // physical scales: mean gradient G, velocity G h²/μ, pressure G h
    let grad = match params.drive {
        Drive::PressureDrop { pa } => pa / (na * h),
        Drive::BodyForce { pa_per_m } => pa_per_m,
    };
    let vel = grad * h * h / mu;
    let pres = grad * h;
    let rhs = if pressure_drive {
        Rhs {
            p_in: na,
            force: 0.0,
        }
    } else {
        Rhs {
            p_in: 0.0,
            force: 1.0,
        }
    };
    let mut x = vec![0.0f64; 4 * g.n];
    let mut warm = false;
    if let Some(old) = warm_start {
        warm = load_warm(&g, m, params, buffers, old, vel, pres, &mut x)?;
    }
    let keys = multigrid::keys(&g);
    let mgcfg = multigrid::MgConfig::default();
    let mut mg = multigrid::Multigrid::<3>::build(&multigrid::Fine(&g), &keys, mgcfg, true);
    let mut schur = schur::Schur::build(
        &g,
        &mut mg,
        &keys,
        mgcfg,
        schur::MASS_SCALE,
        schur::DARCY_SCALE,
    );
    drop(keys);
    let setup_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let cfg = krylov::KrylovConfig {
        tol: params.tolerance,
        max_iter: params.max_iterations,
    };
    let q_scale = vel * h * h;
    let mut elapsed_history = Vec::new();
    let mut report = |it: usize, q: f64, change: f64, res: f64| {
        let elapsed_s = t0.elapsed().as_secs_f64();
        elapsed_history.push(elapsed_s);
        progress(&Progress {
            iteration: it,
            flow_rate_m3_s: q * q_scale,
            relative_change: change,
            residual: res,
            elapsed_s,
        })
    };
    let outcome = krylov::minres(&g, &rhs, &mut mg, &mut schur, &mut x, &cfg, &mut report)?;
    let solve_s = t1.elapsed().as_secs_f64();
    let bytes = g.bytes() + mg.bytes() + schur.bytes() + 8 * x.len() + 5 * 4 * 4 * g.n;
    let n_levels = mg.n_levels();
    drop(mg);
    drop(schur);

    // derived quantities (voxel units)
    let q = operator::flow_rate(&g, &x[..]);
    let k_all = q / area;
    let [qin, qout] = if pressure_drive {
        operator::inlet_outlet(&g, &x)
    } else {
        [q, q]
    };
    let mut sum_u = 0.0;
    for i in 0..g.n {
        sum_u += g.axis_weight(i) * x[axis * g.n + i];
    }
    // pressure: body force → subtract the mean
    let n = g.n;
    let mut p_mean = 0.0;
    if !pressure_drive {
        p_mean = (0..n)
            .filter(|&i| !g.is_ghost(i))
            .map(|i| x[3 * n + i])
            .sum::<f64>()
            / g.n_fluid as f64;
    }
    let k_sample = if buffers > 0 {
        // mean pressure of the buffer slices bordering the sample
        let (mut a, mut na_, mut b, mut nb_) = (0.0, 0usize, 0.0, 0usize);
        for i in 0..n {
            if g.is_ghost(i) {
                continue;
            }
            let c = g.coord(i)[axis];
            if c + 1 == buffers {
                a += x[3 * n + i];
                na_ += 1;
            } else if c == m.dims[axis] - buffers {
                b += x[3 * n + i];
                nb_ += 1;
            }
        }
        let dp = a / na_.max(1) as f64 - b / nb_.max(1) as f64;
        let len = (m.dims[axis] - 2 * buffers + 1) as f64;
        if dp > 0.0 {
            q * len / (area * dp)
        } else {
            k_all
        }
    } else {
        k_all
    };

    // field in SI, fluid cells in index order
    let nf = g.n_fluid;
    let mut cells = Vec::with_capacity(nf);
    let mut face: [Vec<f64>; 3] = [
        Vec::with_capacity(nf),
        Vec::with_capacity(nf),
        Vec::with_capacity(nf),
    ];
    let mut pressure = Vec::with_capacity(nf);
    let mut outlet_cells = Vec::new();
    let mut outlet_velocity = Vec::new();
    for i in 0..g.dummy() {
        if g.is_ghost(i) {
            outlet_cells.push(g.lin[i]);
            outlet_velocity.push(x[axis * n + i] * vel);
            continue;
        }
        cells.push(g.lin[i]);
        for (c, f) in face.iter_mut().enumerate() {
            f.push(x[c * n + i] * vel);
        }
        pressure.push((x[3 * n + i] - p_mean) * pres);
    }
    let nv = (m.dims[0] * m.dims[1] * m.dims[2]) as f64;
    Ok(FluidField {
        dims: m.dims,
        voxel_size: h,
        axis: params.axis,
        sides: params.sides,
        drive: params.drive,
        viscosity: mu,
        buffer_slices: buffers,
        permeability_m2: k_sample * h * h,
        permeability_with_buffers_m2: k_all * h * h,
        flow_rate_m3_s: q * q_scale,
        inlet_flow_m3_s: qin * q_scale,
        outlet_flow_m3_s: qout * q_scale,
        mean_pore_velocity: sum_u / nf as f64 * vel,
        darcy_velocity: q / area * vel,
        porosity_solved: nf as f64 / nv,
        dropped_voxels: g.dropped,
        fluid_voxels: nf,
        iterations: outcome.iterations,
        residual_history: outcome.history,
        flow_rate_history_m3_s: outcome.q_history.iter().map(|q| q * q_scale).collect(),
        elapsed_history_s: elapsed_history,
        final_residual: outcome.final_residual,
        converged: outcome.converged,
        restarts: outcome.restarts,
        warm_started: warm,
        multigrid_levels: n_levels,
        bytes_per_fluid_voxel: bytes as f64 / nf as f64,
        setup_s,
        solve_s,
        time_s: t0.elapsed().as_secs_f64(),
        cells,
        face_velocity: face,
        outlet_cells,
        outlet_velocity,
        pressure,
    })
}

fn validate(mask: &PoreMask, p: &StokesParams) -> Result<(), StokesError> {
    let bad = |s: String| Err(StokesError::InvalidInput(s));
    let nv = mask.dims[0] * mask.dims[1] * mask.dims[2];
    if mask.dims.contains(&0) {
        return bad(format!("empty image (dims {:?})", mask.dims));
    }
    if mask.pore.len() != nv {
        return bad(format!(
            "mask has {} voxels, dims {:?} need {}",
            mask.pore.len(),
            mask.dims,
            nv
        ));
    }
    if !(mask.voxel_size.is_finite() && mask.voxel_size > 0.0) {
        return bad(format!(
            "voxel size must be positive, got {}",
            mask.voxel_size
        ));
    }
    if !(p.viscosity.is_finite() && p.viscosity > 0.0) {
        return bad(format!("viscosity must be positive, got {}", p.viscosity));
    }
    if !(p.tolerance.is_finite() && p.tolerance > 0.0) {
        return bad(format!("tolerance must be positive, got {}", p.tolerance));
    }
    let d = match p.drive {
        Drive::PressureDrop { pa } => pa,
        Drive::BodyForce { pa_per_m } => pa_per_m,
    };
    if !d.is_finite() {
        return bad("drive must be finite".into());
    }
    Ok(())
}

fn pad(mask: &PoreMask, axis: usize, b: usize) -> PoreMask {
    let mut dims = mask.dims;
    dims[axis] += 2 * b;
    let nv = dims[0] * dims[1] * dims[2];
    let mut pore = vec![true; nv];
    // the buffer slices are fully fluid: indicator 1
    let mut level = mask
        .surface
        .as_ref()
        .map(|fields| vec![vec![1.0f32; nv]; fields.len()]);
    for l in 0..mask.pore.len() {
        let mut p = unlinear(mask.dims, l);
        p[axis] += b;
        let at = linear(dims, p[0], p[1], p[2]);
        pore[at] = mask.pore[l];
        if let (Some(out), Some(src)) = (level.as_mut(), mask.surface.as_ref()) {
            for (o, s) in out.iter_mut().zip(src.iter()) {
                o[at] = s[l];
            }
        }
    }
    let padded = PoreMask::new(dims, mask.voxel_size, pore);
    match level {
        Some(level) => padded.with_surface(level),
        None => padded,
    }
}

/// Initial guess from a previous field (same grid shape and kind of drive), rescaled to this
/// drive; faces and cells that are no longer fluid are dropped.
#[allow(clippy::too_many_arguments)]
fn load_warm(
    g: &Grid,
    m: &PoreMask,
    params: &StokesParams,
    buffers: usize,
    old: &FluidField,
    vel: f64,
    pres: f64,
    x: &mut [f64],
) -> Result<bool, StokesError> {
    let same_kind = std::mem::discriminant(&old.drive) == std::mem::discriminant(&params.drive);
    if old.dims != m.dims
        || old.axis != params.axis
        || old.sides != params.sides
        || !same_kind
        || old.buffer_slices != buffers
    {
        return Err(StokesError::InvalidInput(format!(
            "warm start field does not match (dims {:?} vs {:?}, axis {} vs {}, sides/drive/buffers must be equal)",
            old.dims, m.dims, old.axis, params.axis
        )));
    }
    if vel == 0.0 || !vel.is_finite() {
        return Ok(false);
    }
    let nv = m.dims[0] * m.dims[1] * m.dims[2];
    let mut map = vec![NONE; nv];
    for (k, &l) in old.cells.iter().enumerate() {
        map[l as usize] = k as u32;
    }
    let mut omap = std::collections::HashMap::new();
    for (k, &l) in old.outlet_cells.iter().enumerate() {
        omap.insert(l, k);
    }
    let n = g.n;
    for i in 0..g.dummy() {
        let l = g.lin[i];
        if g.mask[i] & GHOST != 0 {
            if let Some(&k) = omap.get(&l) {
                x[g.axis * n + i] = old.outlet_velocity[k] / vel;
            }
            continue;
        }
        let k = map[l as usize];
        if k == NONE {
            continue;
        }
        let k = k as usize;
        for c in 0..3 {
            if g.mask[i] & active_bit(c) != 0 {
                x[c * n + i] = old.face_velocity[c][k] / vel;
            }
        }
        x[3 * n + i] = old.pressure[k] / pres;
    }
    Ok(true)
}
