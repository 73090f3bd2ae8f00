//! The particles' walls against the true surface of voxelised grains, and the refinement rule.

use super::*;
use crate::geom::Axis;
use crate::image::synthetic::{boolean_spheres, RadiusDistribution, SpherePack};
use rand::{Rng, SeedableRng};

/// Signed distance (voxel units) to the union of the periodic grains of `pack`, and its normal.
fn true_wall(pack: &SpherePack, x: [f64; 3]) -> (f64, [f64; 3]) {
    let n = pack.mask.dims.map(|d| d as f64);
    let mut best = (f64::INFINITY, [0.0; 3]);
    for s in &pack.spheres {
        let mut d = [0.0; 3];
        for a in 0..3 {
            d[a] = x[a] - s.centre[a];
            d[a] -= n[a] * (d[a] / n[a]).round();
        }
        let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if r - s.radius < best.0 {
            best = (r - s.radius, d.map(|c| c / r));
        }
    }
    best
}

/// Mean |error| of φ (voxels) and mean normal error (degrees) of `walls` at points where a
/// particle of radius one voxel touches a true grain, away from the box faces.
fn errors(walls: &WallField, pack: &SpherePack, h: f64) -> (f64, f64) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let n = pack.mask.dims[0] as f64;
    let (mut phi_err, mut angle, mut count) = (0.0, 0.0, 0);
    while count < 4000 {
        let x = [0; 3].map(|_| rng.gen_range(3.0..n - 3.0));
        let (d, normal) = true_wall(pack, x);
        if (d - 1.0).abs() > 0.05 {
            continue;
        }
        let (phi, nw) = walls.distance_and_normal(x.map(|c| c * h));
        phi_err += (phi / h - d).abs();
        let c = nw[0] * normal[0] + nw[1] * normal[1] + nw[2] * normal[2];
        angle += c.clamp(-1.0, 1.0).acos().to_degrees();
        count += 1;
    }
    (phi_err / count as f64, angle / count as f64)
}

#[test]
fn refined_smoothed_walls_follow_voxelised_grains_more_closely() {
    // Boolean grains of radius 6 voxels (the quickstart's), 32³ voxels of 5 µm.
    let h = 5e-6;
    let pack = boolean_spheres([32; 3], h, 0.35, RadiusDistribution::Constant(6.0), 3).unwrap();
    let raw = WallField::from_mask_closed(&pack.mask, Axis::X).unwrap();
    let fine = WallField::from_mask_refined(&pack.mask, Axis::X, 4).unwrap();
    assert_eq!(fine.dims, [128; 3]);
    assert!((fine.voxel_size - h / 4.0).abs() < 1e-20);
    let (raw_phi, raw_angle) = errors(&raw, &pack, h);
    let (fine_phi, fine_angle) = errors(&fine, &pack, h);
    eprintln!("image grid: |phi error| {raw_phi:.3} voxel, normal {raw_angle:.1} deg; refined 4x smoothed: {fine_phi:.3} voxel, {fine_angle:.1} deg");
    // measured on the flow's surface (σ = 0.45 voxel, the voxels' own surface kept where the
    // smoothing would pull it inside them): 0.158 → 0.131 voxel, 24.3° → 20.0° (σ = 1: 15.6°)
    assert!(fine_angle < 0.85 * raw_angle, "{fine_angle} vs {raw_angle}");
    assert!(fine_phi < raw_phi, "{fine_phi} vs {raw_phi}");
}

#[test]
fn wall_refinement_is_the_straining_thresholds_within_the_memory_cap() {
    // 4 (a quarter-voxel staircase of the surface) up to 2²⁸ fine voxels: 200³ gets 3, 400³ 1.
    assert_eq!(wall_refinement([64, 64, 64]), 4);
    assert_eq!(wall_refinement([100, 100, 100]), 4);
    assert_eq!(wall_refinement([200, 200, 200]), 3);
    assert_eq!(wall_refinement([400, 400, 400]), 1);
    assert_eq!(
        wall_refinement([150, 150, 150]),
        crate::image::surface_percolation::surface_refine([150, 150, 150])
    );
    let h = 5e-6;
    // refine 1 is the image grid itself
    let pack = boolean_spheres([16; 3], h, 0.35, RadiusDistribution::Constant(4.0), 1).unwrap();
    let a = WallField::from_mask_closed(&pack.mask, Axis::Y).unwrap();
    let b = WallField::from_mask_refined(&pack.mask, Axis::Y, 1).unwrap();
    assert_eq!(a.phi, b.phi);
}

#[test]
fn a_particle_touching_a_smooth_grain_is_seen_touching_it_in_every_direction() {
    // One grain of radius 8 voxels, walls refined 4× and smoothed; a particle of radius one
    // voxel put where φ = a (bisection along a ray from the grain's centre) is found touching
    // the wall by the contact probes, with the contact normal along the ray. 48 probes (the
    // approach-flow shell) missed such point contacts on a smooth grain.
    let h = 2e-6;
    let d = [24; 3];
    let c = [12.0, 12.0, 12.0];
    let pore: Vec<bool> = (0..24 * 24 * 24)
        .map(|n| {
            let p = [n % 24, (n / 24) % 24, n / 576].map(|v| v as f64 + 0.5);
            (0..3).map(|a| (p[a] - c[a]).powi(2)).sum::<f64>() > 64.0
        })
        .collect();
    let mask = PoreMask::new(d, h, pore);
    let walls = WallField::from_mask_refined(&mask, Axis::X, 4).unwrap();
    let a = h;
    let mut missed_by_48 = 0;
    for dir in crate::native::dem::probe_directions().iter().step_by(3) {
        let at = |s: f64| [0, 1, 2].map(|k| (c[k] + s * dir[k]) * h);
        let (mut lo, mut hi) = (8.0, 11.0);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if walls.distance_and_normal(at(mid)).0 < a {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let x = at(hi);
        let normals = wall_contact_normals(&walls, x, a, 0.1);
        assert!(!normals.is_empty(), "no contact found along {dir:?}");
        let mean = normals
            .iter()
            .fold([0.0; 3], |m, n| [m[0] + n[0], m[1] + n[1], m[2] + n[2]]);
        let l = (mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2]).sqrt();
        let cos = (mean[0] * dir[0] + mean[1] * dir[1] + mean[2] * dir[2]) / l;
        // the flow's surface of a voxel sphere keeps some of its facets: normals within 35°
        // (measured: the worst of 16 at 33°; on the σ = 1 walls the particles had before, 25°)
        assert!(cos > 0.82, "contact normal {cos} off the ray {dir:?}");
        let coarse = crate::native::dem::probe_directions().iter().any(|p| {
            let q = [0, 1, 2].map(|k| x[k] + a * p[k]);
            walls.distance_and_normal(q).0 < 0.1 * a
        });
        missed_by_48 += usize::from(!coarse);
    }
    eprintln!("48 probes missed {missed_by_48} of 16 contacts");
    assert!(
        missed_by_48 > 0,
        "the 48-probe shell found every contact: the test shows nothing"
    );
}

#[test]
fn a_particle_in_a_throat_between_grains_is_strained_on_smooth_walls() {
    // The SC array of the LIGGGHTS comparison (3 cells of 16 voxels of 2 µm, solid fraction
    // 0.3), walls refined 2× (the default for 8 µm particles): a particle of that run, held in
    // the first throat. The disk one radius ahead has a point with φ ≥ a, so with that disk
    // alone (the old rule) the particle was called deposition; nearer, in the throat, no point
    // of the disk is that far from the grains.
    use crate::image::synthetic::{sphere_array, Lattice};
    let h = 2e-6;
    let mask = sphere_array(Lattice::SimpleCubic, 0.3, 16, 3, h)
        .unwrap()
        .mask;
    // The walls that run had (σ = 1 voxel, before the walls became the flow's surface): the
    // test is of the clearance rule, on the configuration where the old rule failed.
    let fine = crate::image::smooth::smoothed_refinement(&mask, 2, 1.0);
    let walls = WallField::from_mask_closed(&fine, Axis::X).unwrap();
    let a = 4e-6;
    let x = [
        8.448493286901518e-6,
        4.862403613218968e-5,
        3.247881061858118e-5,
    ];
    let phi = walls.distance_and_normal(x).0;
    assert!(
        (phi / a - 1.0).abs() < 0.02,
        "touching: phi/a = {}",
        phi / a
    );
    let disk = |ahead: f64| clearance_disk(&walls, x, a, [1.0, 0.0, 0.0], ahead);
    assert!(disk(1.0) >= a, "one radius ahead {} < a", disk(1.0) / a);
    let clearance = downstream_clearance(&walls, x, a, [1.0, 0.0, 0.0]);
    assert!(clearance < a, "clearance {} a", clearance / a);
    assert!((clearance - disk(0.5).min(disk(1.5)).min(disk(2.0)).min(disk(1.0))).abs() < 1e-15);
}
