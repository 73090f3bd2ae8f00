//! Distance field and cell list checks.

use super::*;
use crate::geom::{linear, Axis};

#[test]
fn edt_matches_brute_force() {
    let dims = [9, 7, 6];
    let h = 1e-6;
    let mut pore = Vec::new();
    let mut s: u64 = 12345;
    for _ in 0..dims[0] * dims[1] * dims[2] {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        pore.push(!(s >> 33).is_multiple_of(5));
    }
    let mask = PoreMask::new(dims, h, pore.clone());
    let w = WallField::from_mask(&mask).unwrap();
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let me = pore[linear(dims, i, j, k)];
                let mut best = f64::INFINITY;
                for c in 0..dims[2] {
                    for b in 0..dims[1] {
                        for a in 0..dims[0] {
                            if pore[linear(dims, a, b, c)] != me {
                                let d2 = ((a as f64 - i as f64).powi(2)
                                    + (b as f64 - j as f64).powi(2)
                                    + (c as f64 - k as f64).powi(2))
                                .sqrt();
                                best = best.min(d2);
                            }
                        }
                    }
                }
                let want = if me { best - 0.5 } else { -(best - 0.5) } * h;
                assert!((w.at_voxel(i, j, k) - want).abs() < 1e-12, "{i} {j} {k}");
            }
        }
    }
}

#[test]
fn flat_wall_at_voxel_face_with_normal() {
    let h = 2e-6;
    let w = WallField::from_mask(&floor_box([6, 6, 20], h, 5)).unwrap();
    // interface at z = 5 h
    for z in [5.0 * h, 6.3 * h, 9.1 * h] {
        let (phi, n) = w.distance_and_normal([5e-6, 7e-6, z]);
        assert!((phi - (z - 5.0 * h)).abs() < 1e-12, "{phi} at {z}");
        assert!((n[2] - 1.0).abs() < 1e-12);
    }
    let closed = WallField::from_mask_closed(&open_box([10, 6, 6], h), Axis::X).unwrap();
    let (phi, n) = closed.distance_and_normal([10e-6, 3e-6, 6e-6]);
    assert!(
        (phi - 3e-6).abs() < 1e-12 && (n[1] - 1.0).abs() < 1e-9,
        "{phi} {n:?}"
    );
}

#[test]
fn scene_numbers_for_default_scene() {
    let p = DemParams::default();
    let s = scene_numbers(
        &p,
        &SceneInputs {
            voxel_size: 5e-6,
            pore_velocity: 1e-4,
            pore_length: 50e-6,
            percolation_diameter: 20e-6,
            concentration: 1e-3,
        },
    );
    eprintln!("{s:#?}");
    for c in s.choices() {
        eprintln!("{:>18} = {:.3e}: {}", c.name, c.value, c.decision);
    }
    assert!((s.tau_p - 2650.0 * 1e-10 / 18e-3).abs() < 1e-12);
    assert!(
        s.contact_step > 5e-8 && s.contact_step < 2e-7,
        "{}",
        s.contact_step
    );
    assert!((s.d_over_percolation_diameter - 0.5).abs() < 1e-12);
    assert!(s.re_pore < 0.1 && s.macro_step >= 999.0 * s.contact_step);
}

#[test]
fn size_distributions() {
    let t = SizeDistribution::Table(vec![(4e-6, 1.0), (8e-6, 1.0)]);
    let v = |d: f64| std::f64::consts::PI * d * d * d / 6.0;
    assert!((t.mean_volume() - 0.5 * (v(4e-6) + v(8e-6))).abs() < 1e-30);
    assert_eq!(t.sample(0.2, 0.0), 4e-6);
    assert_eq!(t.sample(0.7, 0.0), 8e-6);
    let l = SizeDistribution::LogNormal {
        median: 5e-6,
        sigma_ln: 0.3,
        min: 2e-6,
        max: 12e-6,
    };
    let mut sum = 0.0;
    let n = 20000;
    for k in 0..n {
        let d = l.sample(
            (k as f64 + 0.5) / n as f64,
            ((k * 7919) % n) as f64 / n as f64,
        );
        assert!((2e-6..=12e-6).contains(&d));
        sum += v(d);
    }
    let mean = sum / n as f64;
    assert!(
        (mean / l.mean_volume() - 1.0).abs() < 0.03,
        "{mean} vs {}",
        l.mean_volume()
    );
}

#[test]
fn an_inconsistent_mask_gives_an_error_not_empty_walls() {
    let bad = crate::image::voxel::PoreMask {
        dims: [4, 4, 4],
        voxel_size: 1e-6,
        pore: vec![true; 63],
        surface: None,
    };
    let err = WallField::from_mask(&bad).unwrap_err().to_string();
    assert!(err.starts_with("pore mask unusable for walls:"), "{err}");
}
