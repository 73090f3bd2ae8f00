//! The discretisation error of a run's permeability, estimated on probe sub-volumes.
//!
//! A full refine-2 solve of a large image does not fit in memory (400³ Berea: ~100 M fluid
//! cells), but the resolution error of k is a local property: it comes from how many cells the
//! throats get. So up to `flow.resolution_probes` cubes of the sample (side 24 voxels at
//! refine 1, fewer voxels at higher refine, so each stays cheap) are solved three times:
//!
//! 1. with the run's own discretisation (its wall closure and refine r),
//! 2. with the linear (ghost-value) closure at refine r, 2r and 3r, and
//! 3. the refined levels extrapolated to the converged k of the same geometry (the run's
//!    `flow.surface`, resampled at each level: the smoothed surface with its walls inside the
//!    cells, or the staircase upsampled): the
//!    order p from the three levels ((k_r − k_2r)/(k_2r − k_3r) = (1 − 2^−p)/(2^−p − 3^−p)),
//!    then k∞ = k_3r − (k_2r − k_3r) / ((3/2)^p − 1). Where the three levels do not converge
//!    monotonically, p = `ORDER`.
//!
//! The probe's error is k_run / k∞ − 1; the run reports the median over the probes, and as its
//! band the smallest and largest probe error with the order moved by ±`ORDER_SPREAD`. The
//! linear closure is used for the extrapolation because its convergence is regular: second
//! order on straight walls, about first order where corners dominate (measured orders below);
//! the local-duct closure is much closer at refine 1 but not yet in its asymptotic range, so its
//! own refine-2 change under-states its error.
//!
//! Measured orders of the linear closure on the voxel staircase (BENCHMARKS.md): Berea 40³
//! 1.22 (refine 2, 3, 4), SC c = 0.125 at 40³ 1.16 (refine 1, 2, 4), a stepped 2 × 2 duct 1.36
//! (refine 2, 4, 8).

use super::flow_stage::{stokes_params, surface_grid};
use super::plan::{FlowMeshKind, FlowPlan, FlowSolverKind, FlowSurface, SideCondition};
use crate::geom::Axis;
use crate::image::resample::crop_mask;
use crate::image::smooth::{smoothed_surface_staircase, SURFACE_SMOOTHING_VOXELS};
use crate::image::voxel::PoreMask;
use crate::native::stokes::{self, Sides, StokesError, WallClosure};
use serde::Serialize;
use std::borrow::Cow;

/// Convergence order of the linear closure assumed where the probe's own levels do not give one.
pub const ORDER: f64 = 1.2;
/// The order is moved by this much either way for the band.
pub const ORDER_SPREAD: f64 = 0.2;
/// Probe side at refine 1, voxels.
const PROBE_SIDE: usize = 24;

/// One probe cube.
#[derive(Clone, Debug, Serialize)]
pub struct Probe {
    pub origin: [usize; 3],
    pub size: [usize; 3],
    /// k with the run's discretisation, m².
    pub k_run_m2: f64,
    /// k with the linear closure at the run's refine r, 2r and 3r, m².
    pub k_linear_m2: [f64; 3],
    /// The convergence order fitted to the three levels (or `ORDER`).
    pub order: f64,
    /// The converged k of the probe's geometry, extrapolated, m².
    pub k_converged_m2: f64,
    /// k_run / k_converged − 1.
    pub relative_error: f64,
}

/// The estimate for one axis.
#[derive(Clone, Debug, Serialize)]
pub struct ResolutionEstimate {
    /// Median over the probes of k_run / k∞ − 1: the estimated relative discretisation error
    /// of the run's k (positive: k too high).
    pub relative_error: f64,
    /// The smallest and largest probe error, each with the order moved by ±`ORDER_SPREAD`.
    pub relative_error_band: [f64; 2],
    /// Cells of the flow grid across the narrowest percolating throat along the axis (the
    /// percolation diameter over the flow cell edge), when known.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub throat_cells: Option<f64>,
    pub method: String,
    pub probes: Vec<Probe>,
}

/// Why a run has no estimate (reported instead of a number).
#[derive(Clone, Debug, Serialize)]
pub struct NoEstimate {
    pub value: Option<f64>,
    pub reason: String,
}

/// Origins of the candidate probes, as fractions of the free range: the centre, then the
/// centres of the eight octants.
fn candidates(dims: [usize; 3], side: [usize; 3]) -> Vec<[usize; 3]> {
    let mut fr: Vec<[f64; 3]> = vec![[0.5; 3]];
    for o in 0..8 {
        fr.push([0, 1, 2].map(|t| if o >> t & 1 == 0 { 0.25 } else { 0.75 }));
    }
    let mut out: Vec<[usize; 3]> = Vec::new();
    for f in fr {
        let o = [0, 1, 2].map(|t| ((dims[t] - side[t]) as f64 * f[t]).round() as usize);
        if !out.contains(&o) {
            out.push(o);
        }
    }
    out
}

/// k of `mask` along `axis` with `closure` on the grid refined `refine` times, m².
fn probe_k(
    mask: &PoreMask,
    flow: &FlowPlan,
    axis: Axis,
    closure: WallClosure,
    refine: usize,
    walls_inside_voxels: bool,
) -> Result<f64, StokesError> {
    let mut p = stokes_params(flow, axis);
    p.wall_closure = closure;
    p.tolerance = p.tolerance.min(1e-6);
    p.sides = match flow.sides {
        SideCondition::Symmetry => Sides::Symmetry,
        _ => Sides::Wall,
    };
    let m = if walls_inside_voxels {
        surface_grid(mask, flow.surface, refine)
    } else {
        // the surface's staircase on this grid, as OpenFOAM's voxel mesh has it
        Cow::Owned(smoothed_surface_staircase(
            mask,
            refine,
            SURFACE_SMOOTHING_VOXELS,
        ))
    };
    let f = stokes::solve(&m, &p, None, &mut |_| {})?;
    if !f.converged {
        return Err(StokesError::InvalidInput(format!(
            "probe not converged after {} iterations",
            f.iterations
        )));
    }
    Ok(f.permeability_m2)
}

/// The order p of k_r = k∞ + C r^−p through levels 1, 2, 3 (None: not monotone, or outside
/// 0.5–4).
fn fitted_order(k: [f64; 3]) -> Option<f64> {
    let (d12, d23) = (k[0] - k[1], k[1] - k[2]);
    if d12 == 0.0 || d23 == 0.0 || d12.signum() != d23.signum() {
        return None;
    }
    let ratio = d12 / d23;
    let f = |p: f64| (1.0 - 2f64.powf(-p)) / (2f64.powf(-p) - 3f64.powf(-p));
    // f rises monotonically with p: ln 2 / ln 1.5 = 1.71 at p → 0, 3 at p = 1, 5.4 at p = 2
    let (mut lo, mut hi) = (0.5, 4.0);
    if ratio < f(lo) || ratio > f(hi) {
        return None;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < ratio {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// k∞ from the levels 2 and 3 with order p.
fn extrapolate(k: [f64; 3], order: f64) -> f64 {
    k[2] - (k[1] - k[2]) / (1.5f64.powf(order) - 1.0)
}

/// The estimate for the flow along `axis` through `fluid` (the percolating pore space on the
/// image grid), or why there is none. `probes` = 0 turns it off.
pub fn estimate(
    fluid: &PoreMask,
    flow: &FlowPlan,
    axis: Axis,
    probes: usize,
    percolation_diameter_m: Option<f64>,
) -> Result<ResolutionEstimate, NoEstimate> {
    let none = |reason: String| NoEstimate {
        value: None,
        reason,
    };
    if probes == 0 {
        return Err(none("flow.resolution_probes is 0".into()));
    }
    if flow.solver == FlowSolverKind::OpenFoam && flow.mesh == FlowMeshKind::Gmsh {
        return Err(none(
            "the gmsh route meshes the smoothed surface, not the voxels: no probe estimate".into(),
        ));
    }
    let r = flow.refine;
    let s = (PROBE_SIDE / r).max(8);
    let size = fluid.dims.map(|d| d.min(s));
    let mut out = Vec::new();
    for origin in candidates(fluid.dims, size) {
        if out.len() == probes {
            break;
        }
        let Ok(cube) = crop_mask(fluid, origin, size) else {
            continue;
        };
        let run_closure = match flow.solver {
            FlowSolverKind::Native => flow.wall_closure,
            // OpenFOAM's voxel route discretises the walls as the linear closure does
            FlowSolverKind::OpenFoam => WallClosure::Linear,
        };
        let solved = (|| -> Result<Probe, StokesError> {
            let lin = [
                probe_k(&cube, flow, axis, WallClosure::Linear, r, true)?,
                probe_k(&cube, flow, axis, WallClosure::Linear, 2 * r, true)?,
                probe_k(&cube, flow, axis, WallClosure::Linear, 3 * r, true)?,
            ];
            let order = fitted_order(lin).unwrap_or(ORDER);
            // OpenFOAM's voxel mesh has no walls inside the cells: on the smoothed surface its
            // discretisation is the surface's staircase at the flow grid
            let foam_staircase =
                flow.solver == FlowSolverKind::OpenFoam && flow.surface == FlowSurface::Smoothed;
            let k_run = if foam_staircase {
                probe_k(&cube, flow, axis, run_closure, r, false)?
            } else if run_closure == WallClosure::Linear {
                lin[0]
            } else {
                probe_k(&cube, flow, axis, run_closure, r, true)?
            };
            let k_inf = extrapolate(lin, order);
            Ok(Probe {
                origin,
                size,
                k_run_m2: k_run,
                k_linear_m2: lin,
                order,
                k_converged_m2: k_inf,
                relative_error: k_run / k_inf - 1.0,
            })
        })();
        // a cube that does not percolate along the axis says nothing about k: the next one
        if let Ok(p) = solved {
            if p.k_converged_m2 > 0.0 && p.k_run_m2.is_finite() {
                out.push(p);
            }
        }
    }
    if out.is_empty() {
        return Err(none(format!(
            "no probe cube of {size:?} voxels percolates along {axis}"
        )));
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(|a, b| a.total_cmp(b));
        let n = v.len();
        if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    };
    let mut band = [f64::INFINITY, f64::NEG_INFINITY];
    for p in &out {
        for o in [p.order - ORDER_SPREAD, p.order + ORDER_SPREAD] {
            let e = p.k_run_m2 / extrapolate(p.k_linear_m2, o.max(0.3)) - 1.0;
            band = [band[0].min(e), band[1].max(e)];
        }
    }
    let mut e: Vec<f64> = out.iter().map(|p| p.relative_error).collect();
    let cell = fluid.voxel_size / r as f64;
    Ok(ResolutionEstimate {
        relative_error: median(&mut e),
        relative_error_band: band,
        throat_cells: percolation_diameter_m.map(|d| d / cell),
        method: format!(
            "median over {} probe cubes of {size:?} voxels: k with the run's discretisation against the linear closure at refine {r}, {} and {} extrapolated with the order the three levels give (band: every probe, order ± {ORDER_SPREAD})",
            out.len(),
            2 * r,
            3 * r,
        ),
        probes: out,
    })
}

#[cfg(test)]
mod unit {
    use super::*;

    #[test]
    fn the_order_and_the_limit_are_recovered_from_three_levels() {
        for p in [0.8, 1.2, 2.0, 3.0] {
            let k_inf = 3.0;
            let k = |r: f64| k_inf + 0.7 * r.powf(-p);
            let lv = [k(1.0), k(2.0), k(3.0)];
            let got = fitted_order(lv).unwrap();
            assert!((got - p).abs() < 1e-9, "{got} vs {p}");
            assert!((extrapolate(lv, got) - k_inf).abs() < 1e-9);
        }
        // not monotone: no order
        assert_eq!(fitted_order([3.0, 2.0, 2.5]), None);
    }

    #[test]
    fn candidates_are_distinct_and_inside() {
        let c = candidates([40, 40, 10], [32, 32, 10]);
        assert_eq!(c[0], [4, 4, 0]);
        for o in &c {
            assert!(o[0] + 32 <= 40 && o[2] == 0);
        }
        let mut d = c.clone();
        d.dedup();
        assert_eq!(d.len(), c.len());
    }
}
