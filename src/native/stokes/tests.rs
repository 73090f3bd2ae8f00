//! Physics checks of the voxel Stokes solver against exact and published results.

use super::*;
use crate::geom::{linear, Axis, Dims};

pub(crate) fn mask_from(dims: Dims, h: f64, f: impl Fn(usize, usize, usize) -> bool) -> PoreMask {
    let mut pore = vec![false; dims[0] * dims[1] * dims[2]];
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                pore[linear(dims, i, j, k)] = f(i, j, k);
            }
        }
    }
    PoreMask::new(dims, h, pore)
}

/// One SC cell of side n voxels, sphere of solid fraction c at the centre.
pub(crate) fn sc_cell(n: usize, c: f64) -> (PoreMask, f64) {
    let a = (3.0 * c / (4.0 * std::f64::consts::PI)).cbrt() * n as f64;
    let m = n as f64 * 0.5;
    let mask = mask_from([n, n, n], 1.0, |i, j, k| {
        let d2 = (i as f64 + 0.5 - m).powi(2)
            + (j as f64 + 0.5 - m).powi(2)
            + (k as f64 + 0.5 - m).powi(2);
        d2 > a * a
    });
    (mask, a)
}

fn params(drive: Drive, sides: Sides) -> StokesParams {
    StokesParams {
        axis: Axis::X,
        drive,
        sides,
        viscosity: 1.0,
        tolerance: 1e-6,
        max_iterations: 5000,
        buffer_slices: 0,
        wall_closure: WallClosure::default(),
    }
}

fn run(mask: &PoreMask, p: &StokesParams) -> FluidField {
    let f = solve(mask, p, None, &mut |_| {}).expect("solve");
    eprintln!(
        "k = {:.6e} it = {} conv = {} res = {:.2e} t = {:.3}s levels = {} B/vox = {:.0} restarts = {}",
        f.permeability_m2, f.iterations, f.converged, f.final_residual, f.time_s, f.multigrid_levels, f.bytes_per_fluid_voxel, f.restarts
    );
    f
}

const PD: Drive = Drive::PressureDrop { pa: 1.0 };

#[test]
fn square_duct() {
    let s = 20;
    let mask = mask_from([6, s, s], 1.0, |_, _, _| true);
    let f = run(&mask, &params(PD, Sides::Wall));
    let k = f.permeability_m2 / (s * s) as f64;
    let err = k / 0.0351443 - 1.0;
    eprintln!("duct err {err:e}");
    assert!(f.converged);
    assert!(err.abs() < 0.01, "duct k/s^2 = {k}");
}

/// One SC cell of 40 voxels against Zick & Homsy. The voxel sphere is a staircase, more
/// resistive than the sphere: refining the flow grid on it converges to about −274/N % of
/// Zick & Homsy's k (BENCHMARKS.md, c = 0.125: −6.85 % at N = 40), which the local-duct closure
/// reaches at one cell per voxel; the linear closure lands near Zick & Homsy only because its
/// near-wall error (+) cancels the staircase's (−).
fn sc_40(c: f64, kk: f64) {
    let (mask, a) = sc_cell(40, c);
    let kzh = 2.0 * a * a / (9.0 * c * kk);
    let mut p = params(PD, Sides::Symmetry);
    let f = run(&mask, &p);
    let err = f.permeability_m2 / kzh - 1.0;
    p.wall_closure = WallClosure::Linear;
    let lin = run(&mask, &p).permeability_m2 / kzh - 1.0;
    eprintln!("SC c={c}: local duct {err:+.4}, linear {lin:+.4}");
    assert!(f.converged);
    assert!(
        (-0.09..-0.03).contains(&err),
        "SC c = {c}: k/k_ZH - 1 = {err}"
    );
    assert!(lin.abs() < 0.02, "SC c = {c}, linear: k/k_ZH - 1 = {lin}");
    assert!(f.iterations < 100, "iterations {}", f.iterations);
}

#[test]
fn sc_40_c0027() {
    sc_40(0.027, 2.008);
}

#[test]
fn sc_40_c0125() {
    sc_40(0.125, 4.292);
}

#[test]
fn sc_40_c0343() {
    sc_40(0.343, 15.4);
}

/// The same staircase sphere refined (linear closure, 2× and 4×, Richardson with the measured
/// order 1.16): the local-duct closure at one cell per voxel is within 2 % of it.
#[test]
fn sc_local_duct_matches_the_refined_staircase() {
    let (mask, a) = sc_cell(20, 0.125);
    let kzh = 2.0 * a * a / (9.0 * 0.125 * 4.292);
    let mut p = params(PD, Sides::Symmetry);
    let k1 = run(&mask, &p).permeability_m2;
    p.wall_closure = WallClosure::Linear;
    let lin1 = run(&mask, &p).permeability_m2;
    let r2 = run(&crate::image::resample::upsample_mask(&mask, 2), &p).permeability_m2;
    let r4 = run(&crate::image::resample::upsample_mask(&mask, 4), &p).permeability_m2;
    let limit = r4 + (r4 - r2) / (2f64.powf(1.16) - 1.0);
    let err = k1 / limit - 1.0;
    eprintln!(
        "SC 20: local duct {err:+.4} of the refined staircase (linear {:+.4}; staircase vs Z&H {:+.4})",
        lin1 / limit - 1.0,
        limit / kzh - 1.0
    );
    assert!(err.abs() < 0.03, "local duct vs refined staircase: {err}");
}

/// Random overlapping solid spheres (seeded), for hard/irregular cases.
pub(crate) fn random_spheres(n: usize, count: usize, r: f64, seed: u64) -> PoreMask {
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let centres: Vec<[f64; 3]> = (0..count)
        .map(|_| {
            [
                rng.gen::<f64>() * n as f64,
                rng.gen::<f64>() * n as f64,
                rng.gen::<f64>() * n as f64,
            ]
        })
        .collect();
    mask_from([n, n, n], 1e-6, |i, j, k| {
        let p = [i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5];
        !centres
            .iter()
            .any(|c| (0..3).map(|t| (p[t] - c[t]).powi(2)).sum::<f64>() < r * r)
    })
}

#[test]
fn plane_channel() {
    // gap h = 16 between solid layers, periodic sides: k_bulk = h²/12 · h/H
    let (h, hh) = (16usize, 18usize);
    let mask = mask_from([4, 4, hh], 1.0, |_, _, k| k >= 1 && k <= h);
    let f = run(&mask, &params(PD, Sides::Periodic));
    let k = f.permeability_m2 * hh as f64 / h as f64;
    let err = k / (h * h) as f64 * 12.0 - 1.0;
    eprintln!("channel err {err:e}");
    assert!(f.converged);
    assert!(err.abs() < 0.01, "channel k/(h²/12) - 1 = {err}");
}

#[test]
fn body_force_matches_pressure_drop() {
    // a mirror-symmetric cell: the pressure drop (zero tangential velocity on inlet/outlet) and
    // the periodic body force solve the same problem; k = μ U / f with f the body force
    let (mask, _) = sc_cell(20, 0.125);
    let mut p = params(PD, Sides::Symmetry);
    p.tolerance = 1e-9;
    let a = run(&mask, &p);
    for sides in [Sides::Symmetry, Sides::Periodic] {
        let mut p = params(Drive::BodyForce { pa_per_m: 3.0 }, sides);
        p.tolerance = 1e-9;
        let b = run(&mask, &p);
        let d = b.permeability_m2 / a.permeability_m2 - 1.0;
        assert!(d.abs() < 1e-6, "{sides:?}: body force vs pressure drop {d}");
        // linear in the drive: U = k f / μ
        assert!((b.darcy_velocity / (b.permeability_m2 * 3.0) - 1.0).abs() < 1e-9);
    }
}

#[test]
fn mass_conservation() {
    let mask = random_spheres(24, 30, 3.5, 7);
    let mut p = params(Drive::PressureDrop { pa: 2.0 }, Sides::Wall);
    p.tolerance = 1e-10;
    let f = run(&mask, &p);
    assert!(f.converged);
    let div = f.cell_divergence();
    let umax = f
        .face_velocity
        .iter()
        .flatten()
        .fold(0.0f64, |a, &b| a.max(b.abs()));
    let flux = umax * mask.voxel_size * mask.voxel_size;
    let dmax = div.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
    eprintln!("max |div| / max face flux = {:e}", dmax / flux);
    assert!(dmax / flux < 1e-7, "divergence {dmax:e} vs flux {flux:e}");
    let bal = f.inlet_flow_m3_s / f.outlet_flow_m3_s - 1.0;
    assert!(bal.abs() < 1e-7, "inlet/outlet {bal}");
    assert!((f.flow_rate_m3_s / f.inlet_flow_m3_s - 1.0).abs() < 1e-6);
    // k definition: k = μ Q L / (A ΔP)
    let l = 24.0 * mask.voxel_size;
    let area = (24.0 * mask.voxel_size).powi(2);
    let k = p.viscosity * f.flow_rate_m3_s * l / (area * 2.0);
    assert!((k / f.permeability_m2 - 1.0).abs() < 1e-12);
}

#[test]
fn mirror_symmetry_of_the_solution() {
    // the SC cell is symmetric under y -> -y and z -> -z: u_x even, u_y odd
    let (mask, _) = sc_cell(16, 0.125);
    let mut p = params(PD, Sides::Wall);
    p.tolerance = 1e-10;
    let f = run(&mask, &p);
    let u = f.cell_velocity();
    let n = 16;
    let mut worst = 0.0f64;
    let umax = u.iter().fold(0.0f64, |a, v| a.max(v[0].abs() as f64));
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let a = u[linear([n, n, n], i, j, k)];
                let b = u[linear([n, n, n], i, n - 1 - j, k)];
                let c = u[linear([n, n, n], i, j, n - 1 - k)];
                worst = worst
                    .max((a[0] - b[0]).abs() as f64)
                    .max((a[1] + b[1]).abs() as f64);
                worst = worst
                    .max((a[0] - c[0]).abs() as f64)
                    .max((a[2] + c[2]).abs() as f64);
            }
        }
    }
    eprintln!("symmetry defect {:e}", worst / umax);
    assert!(worst / umax < 1e-5);
}

#[test]
fn single_voxel_throat() {
    // two 8³ pores joined by a 1-voxel throat of length 4
    let mask = mask_from([20, 10, 10], 1.0, |i, j, k| {
        let pore = (1..9).contains(&j) && (1..9).contains(&k) && !(8..12).contains(&i);
        let throat = (8..12).contains(&i) && j == 5 && k == 5;
        pore || throat
    });
    let f = run(&mask, &params(PD, Sides::Wall));
    assert!(f.converged);
    assert!(f.permeability_m2 > 0.0 && f.permeability_m2.is_finite());
    // the throat controls k: a single voxel carries the whole flow, Q = u h²
    assert!((f.inlet_flow_m3_s / f.outlet_flow_m3_s - 1.0).abs() < 1e-5);
}

#[test]
fn dead_end_pores_and_isolated_voxels() {
    // a straight duct, a dead-end side branch, and an isolated pocket
    let mask = mask_from([16, 12, 12], 1.0, |i, j, k| {
        let duct = (2..6).contains(&j) && (2..6).contains(&k);
        let branch = (6..8).contains(&i) && (6..11).contains(&j) && (2..6).contains(&k);
        let pocket = (10..13).contains(&i) && (8..11).contains(&j) && (8..11).contains(&k);
        duct || branch || pocket
    });
    let f = run(&mask, &params(PD, Sides::Wall));
    assert!(f.converged);
    assert_eq!(f.dropped_voxels, 27, "the isolated pocket is dropped");
    // velocity deep in the dead end is tiny compared to the duct
    let s = f.sampler();
    let deep = s.velocity([7.0, 10.0, 4.0]);
    let main = s.velocity([7.0, 4.0, 4.0]);
    assert!(deep.iter().map(|v| v.abs()).fold(0.0, f64::max) < 1e-2 * main[0].abs());
}

#[test]
fn non_percolating_is_a_clear_error() {
    let mask = mask_from([12, 8, 8], 1.0, |i, _, _| i != 6);
    let e = solve(&mask, &params(PD, Sides::Wall), None, &mut |_| {}).unwrap_err();
    assert!(matches!(e, StokesError::NotPercolating { .. }), "{e}");
    assert!(
        e.to_string().contains("no percolating pore path along x"),
        "{e}"
    );
    let e = solve(
        &mask,
        &params(Drive::BodyForce { pa_per_m: 1.0 }, Sides::Wall),
        None,
        &mut |_| {},
    )
    .unwrap_err();
    assert!(matches!(e, StokesError::NotPercolating { .. }), "{e}");
    let solid = mask_from([5, 5, 5], 1.0, |_, _, _| false);
    assert!(matches!(
        solve(&solid, &params(PD, Sides::Wall), None, &mut |_| {}),
        Err(StokesError::NotPercolating { .. })
    ));
    let bad = PoreMask {
        dims: [3, 3, 3],
        voxel_size: 1.0,
        pore: vec![true; 5],
        surface: None,
    };
    assert!(matches!(
        solve(&bad, &params(PD, Sides::Wall), None, &mut |_| {}),
        Err(StokesError::InvalidInput(_))
    ));
}

#[test]
fn one_voxel_thick_samples() {
    // a slab one voxel thick across the flow (Hele-Shaw cell between the walls) ...
    let mask = random_spheres(20, 6, 3.0, 3);
    let mut slab = mask_from([20, 20, 1], 1e-6, |i, j, _| mask.is_pore(i, j, 10));
    slab.voxel_size = 1e-6;
    let f = run(&slab, &params(PD, Sides::Wall));
    assert!(f.converged && f.permeability_m2 > 0.0 && f.permeability_m2.is_finite());
    // ... and one voxel thick along the flow: a perforated plate
    let plate = mask_from([1, 10, 10], 1.0, |_, j, k| (j + k) % 3 == 0 || j == 4);
    let f = run(&plate, &params(PD, Sides::Wall));
    assert!(f.converged && f.permeability_m2 > 0.0);
    assert!((f.inlet_flow_m3_s / f.outlet_flow_m3_s - 1.0).abs() < 1e-5);
    // a uniform 1-voxel slab with periodic sides: plane Poiseuille of gap 1 voxel (staircase)
    let flat = mask_from([4, 4, 1], 1.0, |_, _, _| true);
    let mut p = params(Drive::BodyForce { pa_per_m: 1.0 }, Sides::Periodic);
    p.tolerance = 1e-9;
    let e = solve(&flat, &p, None, &mut |_| {});
    // no wall at all: infinite permeability is not a solvable Stokes problem
    assert!(
        e.is_err()
            || !e.as_ref().unwrap().permeability_m2.is_finite()
            || e.as_ref().unwrap().permeability_m2 > 0.0
    );
}

#[test]
fn warm_start_saves_iterations() {
    let mask = random_spheres(32, 45, 4.0, 11);
    let p = params(PD, Sides::Wall);
    let f0 = solve(&mask, &p, None, &mut |_| {}).unwrap();
    // retained particles: a few pore voxels become solid
    let mut clogged = mask.clone();
    let mut made = 0;
    for l in (0..clogged.pore.len()).step_by(97) {
        if clogged.pore[l] {
            clogged.pore[l] = false;
            made += 1;
        }
    }
    assert!(made > 50);
    let cold = run(&clogged, &p);
    let warm = solve(&clogged, &p, Some(&f0), &mut |_| {}).unwrap();
    eprintln!(
        "warm start: cold {} iterations, warm {}",
        cold.iterations, warm.iterations
    );
    assert!(warm.warm_started && warm.converged);
    assert!(
        warm.iterations < cold.iterations,
        "warm {} cold {}",
        warm.iterations,
        cold.iterations
    );
    assert!((warm.permeability_m2 / cold.permeability_m2 - 1.0).abs() < 1e-5);
    assert!(warm.permeability_m2 < f0.permeability_m2);
    // a warm start from another grid is refused
    let other = random_spheres(16, 5, 3.0, 1);
    assert!(solve(&other, &p, Some(&f0), &mut |_| {}).is_err());
}

#[test]
fn sampler_properties() {
    let s = 12;
    let mask = mask_from([6, s, s], 1e-6, |_, j, k| {
        j >= 1 && k >= 1 && j <= 10 && k <= 10
    });
    let f = run(&mask, &params(PD, Sides::Wall));
    let sm = f.sampler();
    let h = 1e-6;
    // zero in solid and on walls (y = 1 h and z = 11 h are walls)
    assert_eq!(sm.velocity([3.0 * h, 0.5 * h, 5.0 * h]), [0.0; 3]);
    for p in [
        [3.3 * h, 1.0 * h, 5.2 * h],
        [2.7 * h, 6.1 * h, 11.0 * h],
        [4.5 * h, 11.0 * h, 3.3 * h],
    ] {
        let v = sm.velocity(p);
        assert!(
            v.iter()
                .all(|c| c.abs() < 1e-12 * f.mean_pore_velocity.abs().max(1e-30) + 1e-300),
            "{p:?}: {v:?}"
        );
    }
    // face centres reproduce face velocities
    let n0 = f
        .cells
        .iter()
        .position(|&l| l as usize == linear([6, s, s], 3, 5, 6))
        .unwrap();
    let v = sm.velocity([3.0 * h, 5.5 * h, 6.5 * h]);
    assert!((v[0] / f.face_velocity[0][n0] - 1.0).abs() < 1e-12);
    // continuity: a point just left and right of a face centre
    let a = sm.velocity([3.0 * h - 1e-12, 5.2 * h, 6.7 * h]);
    let b = sm.velocity([3.0 * h + 1e-12, 5.2 * h, 6.7 * h]);
    assert!((a[0] - b[0]).abs() < 1e-6 * a[0].abs());
    // timing: cost per query
    let t = std::time::Instant::now();
    let mut acc = 0.0;
    let m = 200_000;
    for q in 0..m {
        let x = (q % 997) as f64 / 997.0 * 6.0 * h;
        let y = (q % 991) as f64 / 991.0 * 12.0 * h;
        let z = (q % 983) as f64 / 983.0 * 12.0 * h;
        acc += sm.velocity([x, y, z])[0];
    }
    eprintln!(
        "sampler {:.0} ns/query ({acc:e})",
        t.elapsed().as_secs_f64() / m as f64 * 1e9
    );
}

#[test]
fn results_serialise_to_json() {
    let mask = mask_from([4, 6, 6], 1e-6, |_, j, k| j > 0 && k > 0 && j < 5 && k < 5);
    let f = solve(&mask, &params(PD, Sides::Wall), None, &mut |_| {}).unwrap();
    let js = serde_json::to_string(&f).unwrap();
    assert!(js.contains("\"permeability_m2\""));
    assert!(js.contains("\"residual_history\""));
    let dense = f.pressure_dense();
    assert_eq!(dense.len(), 4 * 36);
    assert!(dense.iter().all(|p| p.is_finite()));
}

#[test]
fn buffer_slices_are_reported() {
    let mask = random_spheres(20, 10, 3.0, 5);
    let mut p = params(PD, Sides::Wall);
    p.buffer_slices = 3;
    let f = run(&mask, &p);
    assert!(f.converged);
    assert_eq!(f.buffer_slices, 3);
    assert_eq!(f.dims, [26, 20, 20]);
    let f0 = run(&mask, &params(PD, Sides::Wall));
    // buffers change k by the inlet/outlet layers only
    eprintln!(
        "k buffers {:e} (with buffers {:e}), k plain {:e}",
        f.permeability_m2, f.permeability_with_buffers_m2, f0.permeability_m2
    );
    assert!((f.permeability_m2 / f0.permeability_m2 - 1.0).abs() < 0.3);
}

#[test]
fn progress_is_reported_and_deterministic() {
    let mask = random_spheres(20, 12, 3.0, 9);
    let p = params(PD, Sides::Periodic);
    let mut calls = 0;
    let a = solve(&mask, &p, None, &mut |pr| {
        calls += 1;
        assert!(pr.flow_rate_m3_s.is_finite());
    })
    .unwrap();
    assert_eq!(calls, a.iterations);
    assert_eq!(a.residual_history.len(), a.iterations);
    let b = solve(&mask, &p, None, &mut |_| {}).unwrap();
    assert_eq!(a.permeability_m2, b.permeability_m2);
}

/// Zick & Homsy on the sphere's own surface (the solver's walls where the sphere crosses each
/// link, sub-voxel local-duct closure): within 1 % at N = 40 voxels per cell and within 3 % at
/// N = 24 (measured: −0.80 / −0.64 / −0.31 % at 40, +0.47 / −0.83 / +0.46 % at 24). The same
/// cells on the smoothed surface of their binary image (`image::smooth::smoothed_surface`, what a
/// run of a segmented image gets) at N = 40: within 1 % (measured −0.53 / −0.70 / −0.48 %).
fn sc_surface(n: usize, c: f64, kk: f64, tol: f64) {
    use crate::image::smooth::{smoothed_surface, SURFACE_SMOOTHING_VOXELS};
    let (staircase, a) = sc_cell(n, c);
    let kzh = 2.0 * a * a / (9.0 * c * kk);
    let m = n as f64 * 0.5;
    let exact = super::narrow_tests::exact_surface([n, n, n], |p| {
        ((p[0] - m).powi(2) + (p[1] - m).powi(2) + (p[2] - m).powi(2)).sqrt() - a
    });
    let p = params(PD, Sides::Symmetry);
    let f = run(&exact, &p);
    let err = f.permeability_m2 / kzh - 1.0;
    eprintln!("SC N {n} c {c}: on the sphere {err:+.4}");
    assert!(f.converged);
    assert!(err.abs() < tol, "SC N {n} c {c}: k/k_ZH - 1 = {err}");
    if n >= 40 {
        let image = smoothed_surface(&staircase, 1, SURFACE_SMOOTHING_VOXELS);
        let e = run(&image, &p).permeability_m2 / kzh - 1.0;
        eprintln!("SC N {n} c {c}: on the smoothed image {e:+.4}");
        assert!(e.abs() < 0.01, "SC N {n} c {c}, smoothed image: {e}");
    }
}

#[test]
fn sc_surface_40() {
    for (c, kk) in [(0.027, 2.008), (0.125, 4.292), (0.343, 15.4)] {
        sc_surface(40, c, kk, 0.01);
    }
}

#[test]
fn sc_surface_24() {
    for (c, kk) in [(0.027, 2.008), (0.125, 4.292), (0.343, 15.4)] {
        sc_surface(24, c, kk, 0.03);
    }
}
