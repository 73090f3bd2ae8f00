//! The wall closure in narrow gaps at one cell per voxel, against exact references: plane
//! channels, square ducts (Shah & London's C = 0.0351443), and staircase tubes against the same
//! staircase refined.

use super::tests::mask_from;
use super::*;
use crate::geom::Axis;
use crate::geom::Dims;
use crate::image::resample::upsample_mask;

fn params(closure: WallClosure) -> StokesParams {
    StokesParams {
        axis: Axis::X,
        drive: Drive::PressureDrop { pa: 1.0 },
        sides: Sides::Wall,
        viscosity: 1.0,
        tolerance: 1e-9,
        max_iterations: 5000,
        buffer_slices: 0,
        wall_closure: closure,
    }
}

/// Flow rate per unit pressure gradient in units of the voxel edge 1 (μ = 1): k · cross-section.
fn conductance(mask: &PoreMask, closure: WallClosure) -> f64 {
    let f = solve(mask, &params(closure), None, &mut |_| {}).expect("solve");
    assert!(f.converged);
    let h = mask.voxel_size;
    f.permeability_m2 * (mask.dims[1] * mask.dims[2]) as f64 * h * h
}

#[test]
fn plane_channels_of_two_to_eight_voxels_are_exact() {
    for gap in [1usize, 2, 3, 4, 8] {
        // periodic in z is not needed: a wide channel (40) with wall sides, per unit width
        // measured on the middle by taking the difference of two widths
        let q = |w: usize| {
            let mask = mask_from([4, gap + 2, w], 1.0, |_, j, _| j >= 1 && j <= gap);
            conductance(&mask, WallClosure::LocalDuct)
        };
        let per_width = (q(60) - q(40)) / 20.0;
        let exact = (gap as f64).powi(3) / 12.0;
        let err = per_width / exact - 1.0;
        eprintln!("channel {gap}: {err:+.5}");
        assert!(err.abs() < 0.01, "gap {gap}: {err}");
    }
}

#[test]
fn square_ducts_against_the_exact_duct() {
    for (s, tol) in [(1usize, 0.10), (2, 0.10), (3, 0.05), (4, 0.03), (6, 0.02)] {
        let mask = mask_from([6, s + 2, s + 2], 1.0, |_, j, k| {
            (1..=s).contains(&j) && (1..=s).contains(&k)
        });
        let exact = 0.0351443 * (s as f64).powi(4);
        let new = conductance(&mask, WallClosure::LocalDuct) / exact - 1.0;
        let old = conductance(&mask, WallClosure::Linear) / exact - 1.0;
        eprintln!("duct {s}: local duct {new:+.5}, linear {old:+.5}");
        assert!(new.abs() < tol, "duct {s}: {new}");
    }
}

#[test]
fn staircase_tubes_against_the_refined_staircase() {
    for (r, tol) in [
        (2.0f64, 0.10),
        (3.0, 0.05),
        (4.0, 0.05),
        (5.0, 0.05),
        (6.0, 0.05),
        (10.0, 0.03),
    ] {
        let n = 2 * r.ceil() as usize + 2;
        let c = n as f64 / 2.0;
        let mask = mask_from([2, n, n], 1.0, |_, j, k| {
            (j as f64 + 0.5 - c).powi(2) + (k as f64 + 0.5 - c).powi(2) < r * r
        });
        let fine = |f: usize| conductance(&upsample_mask(&mask, f), WallClosure::Linear);
        let (q4, q8) = (fine(4), fine(8));
        let staircase = q8 + (q8 - q4) / 3.0;
        let new = conductance(&mask, WallClosure::LocalDuct) / staircase - 1.0;
        let old = conductance(&mask, WallClosure::Linear) / staircase - 1.0;
        let circle = staircase / (std::f64::consts::PI * r.powi(4) / 8.0) - 1.0;
        eprintln!(
            "tube {r}: local duct {new:+.5}, linear {old:+.5} (staircase vs circle {circle:+.4})"
        );
        assert!(new.abs() < tol, "tube {r}: {new}");
    }
}

/// A 2×2 duct stepping one voxel sideways every 3 voxels: the steps are where the closure is
/// least exact (the rectangle model sees the 1-voxel window at each step). Against the refined
/// staircase (linear closure 2×, 4×, 8×, Richardson with the order of the last three).
#[test]
fn zigzag_duct_against_the_refined_staircase() {
    let mask = mask_from([12, 7, 4], 1.0, |i, j, k| {
        let off = (i / 3) % 2;
        (1 + off..3 + off).contains(&j) && (1..3).contains(&k)
    });
    let fine = |f: usize| conductance(&upsample_mask(&mask, f), WallClosure::Linear);
    let (q2, q4, q8) = (fine(2), fine(4), fine(8));
    let p = ((q2 - q4) / (q4 - q8)).log2();
    let limit = q8 - (q4 - q8) / (2f64.powf(p) - 1.0);
    let new = conductance(&mask, WallClosure::LocalDuct) / limit - 1.0;
    let old = conductance(&mask, WallClosure::Linear) / limit - 1.0;
    eprintln!("zigzag: local duct {new:+.4}, linear {old:+.4} (order {p:.2})");
    assert!(new.abs() < 0.15, "zigzag: {new}");
}

/// A level field for a known surface: ½ + (signed distance into the pore)/6 voxels, clamped to
/// [0, 1], at every voxel centre, and the mask of the centres inside. Linear in the distance near
/// the surface, so the solver's crossings are those of the surface itself to O(h²κ).
pub(crate) fn exact_surface(dims: Dims, distance: impl Fn([f64; 3]) -> f64) -> PoreMask {
    let mut level = Vec::with_capacity(dims[0] * dims[1] * dims[2]);
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let d = distance([i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5]);
                level.push((0.5 + d / 6.0).clamp(0.0, 1.0) as f32);
            }
        }
    }
    let pore = level.iter().map(|&v| v > 0.5).collect();
    PoreMask::new(dims, 1.0, pore).with_surface(vec![level])
}

/// Plane channels whose walls are not on voxel faces (0.3 voxel inside the first cell, 0.2
/// voxel beyond the last): the sub-voxel closure carries the exact flux of the true gap.
#[test]
fn plane_channels_with_walls_inside_the_voxels() {
    for n in [2usize, 3, 4, 8] {
        let (lo, hi) = (1.3, n as f64 + 1.2);
        let q = |w: usize| {
            let mask = exact_surface([4, n + 3, w], |p| (p[1] - lo).min(hi - p[1]));
            conductance(&mask, WallClosure::LocalDuct)
        };
        let per_width = (q(60) - q(40)) / 20.0;
        let exact = (hi - lo).powi(3) / 12.0;
        let err = per_width / exact - 1.0;
        eprintln!("sub-voxel channel {n}: {err:+.5}");
        assert!(err.abs() < 0.01, "n {n}: {err}");
    }
}

/// Circular tubes of radius 2–6 voxels on the surface of a level field sampled from the exact
/// distance (`exact_surface`): within 5 % of Poiseuille's π R⁴ / 8 from R = 3, within 10 % at
/// R = 2 and 2.5. The solver's geometry is the ½-level set of the *trilinear* interpolant of
/// that field, which cuts inside the circle between the voxel centres: its own flux is 8.4 /
/// 5.5 / 3.8 % below the circle at R = 2 / 2.5 / 3 (`section.rs`, fine solve of the cross-section),
/// and the calibrated sections give −8.4 / −5.5 / −3.7 %; from R = 4 (wider than `MAX_SPAN`)
/// the sum of plane gaps acts alone (−0.5 / −0.2 / −0.2 % at R = 4 / 5 / 6). The linear
/// closure on the same surface is +11 % at R = 2.
#[test]
fn circular_tubes_on_their_surface() {
    for r in [2.0f64, 2.5, 3.0, 4.0, 5.0, 6.0] {
        let err = tube_error(r, WallClosure::LocalDuct);
        let lin = tube_error(r, WallClosure::Linear);
        eprintln!("tube {r}: sub-voxel local duct {err:+.4}, linear {lin:+.4}");
        let tol = if r < 3.0 { 0.10 } else { 0.05 };
        assert!(err.abs() < tol, "tube {r}: {err}");
    }
}

/// Relative error of k of a circular tube of radius `r` voxels on its own surface, against
/// Poiseuille's π R⁴ / 8.
fn tube_error(r: f64, closure: WallClosure) -> f64 {
    let n = 2 * r.ceil() as usize + 4;
    let c = n as f64 / 2.0;
    let mask = exact_surface([2, n, n], |p| {
        r - ((p[1] - c).powi(2) + (p[2] - c).powi(2)).sqrt()
    });
    conductance(&mask, closure) / (std::f64::consts::PI * r.powi(4) / 8.0) - 1.0
}

/// Measurement, not an assertion (BENCHMARKS.md, "Where refine 1 goes wrong"): straight narrow
/// throats on their own surface at one cell per voxel against Poiseuille (tubes) and the exact
/// square duct (C = 0.0351443). Run with
/// `cargo test --release --lib narrow_surface_throats -- --ignored --nocapture`.
#[test]
#[ignore]
fn narrow_surface_throats() {
    for r in [0.75f64, 1.0, 1.25, 1.5, 1.75, 2.0, 3.0] {
        let err = tube_error(r, WallClosure::LocalDuct);
        eprintln!("tube R {r}: {err:+.4}");
    }
    // (side, how far inside the first voxel the walls are)
    let ducts = [
        (1.0f64, 0.0),
        (1.5, 0.25),
        (2.0, 0.0),
        (2.0, 0.3),
        (2.5, 0.1),
        (3.0, 0.0),
        (3.0, 0.4),
        (4.0, 0.2),
    ];
    for (s, inside) in ducts {
        let n = s.ceil() as usize + 4;
        let lo = 2.0 + inside;
        let hi = lo + s;
        let mask = exact_surface([2, n, n], |p| {
            (p[1] - lo).min(hi - p[1]).min(p[2] - lo).min(hi - p[2])
        });
        let exact = 0.0351443 * s.powi(4);
        let err = conductance(&mask, WallClosure::LocalDuct) / exact - 1.0;
        eprintln!("square duct {s} (walls {inside} inside): {err:+.4}");
    }
}

/// Tubes and square ducts as a segmented image shows them (the voxels whose centres are
/// inside), on the pipeline's surface of that image (`smoothed_surface`, σ = 0.45): at one
/// cell per voxel within 2 % of the same surface refined 7× and 9× (Richardson, order 2), where
/// the sections are wider than `MAX_SPAN` and no calibration acts; oblique slits (voxels that
/// touch only along their edges, each its own throat on the surface, or a two-voxel staircase)
/// likewise (+0.6 / +0.03 %). Before the sections were
/// calibrated (`section.rs`) refine 1 was +188 / +32 / +14 / +7.7 % on squares of 1 / 2 / 3 /
/// 4 voxels and +4.8 / +3.3 % on tubes of radius 2 / 3 (against refine 3 and 5).
#[test]
fn voxel_throats_against_their_refined_surface() {
    let check = |name: String, mask: PoreMask| {
        let err = against_refined_surface(&name, &mask, [7, 9]);
        assert!(err.abs() < 0.02, "{name}: {err}");
    };
    for r in [2.0f64, 2.5, 3.0] {
        let n = 2 * r.ceil() as usize + 4;
        let c = n as f64 / 2.0;
        let mask = mask_from([1, n, n], 1.0, |_, j, k| {
            (j as f64 + 0.5 - c).powi(2) + (k as f64 + 0.5 - c).powi(2) < r * r
        });
        check(format!("voxel tube R {r}"), mask);
    }
    for s in [1usize, 2, 3, 4] {
        let mask = mask_from([1, s + 4, s + 4], 1.0, |_, j, k| {
            (2..2 + s).contains(&j) && (2..2 + s).contains(&k)
        });
        check(format!("voxel square {s}"), mask);
    }
    // oblique slits: voxels that touch only along their edges (one and two voxels thick)
    for (len, thick) in [(4usize, 1usize), (5, 1), (4, 2)] {
        let mask = mask_from([1, len + 5, len + 5], 1.0, |_, j, k| {
            (2..2 + len).contains(&j) && (0..thick).any(|t| k == j + t)
        });
        check(format!("voxel diagonal slit {len} x {thick}"), mask);
    }
}

/// Square throats of 1–3 voxels, 2 voxels long, that open into a pore body 2 voxels long (the
/// mouth, where a face plane's cross-section reaches into the body on one side), on the
/// pipeline's surface of the voxels, at one cell per voxel against the same surface refined 5×
/// and 7× (Richardson, order 2). With the mouth's two halves in series (`Section::fine_flux`)
/// the throats of 2 and 3 voxels are +0.5 / +5.9 % (the mouth uncalibrated: +15.0 / +11.7 %;
/// its through-flow cross-section alone: −18 / −13 %). The 1-voxel throat is +17.6 % either
/// way: its section is calibrated, and what is left is the jet's expansion into the body,
/// which one cell per voxel does not resolve (not a cross-section effect; reported, not
/// asserted).
#[test]
fn throat_mouths_against_their_refined_surface() {
    for s in [1usize, 2, 3] {
        let n = s + 6;
        let mask = mask_from([4, n, n], 1.0, |i, j, k| {
            let throat = (3..3 + s).contains(&j) && (3..3 + s).contains(&k);
            let body = (1..n - 1).contains(&j) && (1..n - 1).contains(&k);
            if i < 2 {
                throat
            } else {
                body
            }
        });
        let err = against_refined_surface(&format!("throat {s} into a body"), &mask, [5, 7]);
        if s > 1 {
            assert!(err.abs() < 0.08, "throat {s}: {err}");
        }
    }
}

/// Relative error of the conductance of `mask`'s pipeline surface (`smoothed_surface`,
/// σ = 0.45) at one cell per voxel against the same surface at the two `refines` (a < b),
/// extrapolated with order 2: limit = q_b + (q_b − q_a) a² / (b² − a²). Prints all three.
fn against_refined_surface(name: &str, mask: &PoreMask, refines: [usize; 2]) -> f64 {
    use crate::image::smooth::smoothed_surface;
    let q = |refine: usize| {
        let fine = smoothed_surface(mask, refine, 0.45);
        conductance(&fine, WallClosure::LocalDuct)
    };
    let [a, b] = refines;
    let (q1, qa, qb) = (q(1), q(a), q(b));
    let (a2, b2) = ((a * a) as f64, (b * b) as f64);
    let limit = qb + (qb - qa) * a2 / (b2 - a2);
    let err = q1 / limit - 1.0;
    eprintln!(
        "{name}: refine 1 {err:+.4}, {a} {:+.4}, {b} {:+.4} against the limit",
        qa / limit - 1.0,
        qb / limit - 1.0
    );
    err
}
