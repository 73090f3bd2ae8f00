//! Single-particle physics: settling, streamlines, wall bounce, collisions, friction.

use super::*;

fn one(set: &mut ParticleSet, x: [f64; 3], v: [f64; 3], a: f64) {
    set.push(x, v, a);
}

#[test]
fn terminal_settling_matches_stokes() {
    for mu in [1e-3, 1.0] {
        let p = DemParams {
            fluid_viscosity: mu,
            ..Default::default()
        };
        let d = 10e-6;
        let vt = (p.density - p.fluid_density) * 9.81 * d * d / (18.0 * mu);
        let tau = response_time(p.density, d, mu);
        let walls = WallField::from_mask(&open_box([10, 10, 10], 10e-6)).unwrap();
        let mut set = ParticleSet::new();
        one(&mut set, [50e-6; 3], [0.0; 3], 0.5 * d);
        let mut dem = Dem::new(p).unwrap();
        let mut ev = Vec::new();
        // transient: v(t) = −v_t (1 − e^{−t/τ}) exactly, whatever the step
        let t1 = 0.7 * tau;
        let s = dem.advance(&mut set, &Still, &walls, t1, &mut ev);
        let want = -vt * (1.0 - (-t1 / tau).exp());
        assert!(
            (set.velocity[0][2] - want).abs() < 1e-9 * vt,
            "transient {} vs {}",
            set.velocity[0][2],
            want
        );
        dem.advance(&mut set, &Still, &walls, 40.0 * tau, &mut ev);
        let err = (set.velocity[0][2] + vt).abs() / vt;
        eprintln!("mu {mu}: v_t {vt:.6e} m/s, simulated {:.6e}, rel err {err:.2e}, tau_p {tau:.2e} s, H/tau_p {:.2e}", -set.velocity[0][2], s.mean_macro_step / tau);
        assert!(err < 1e-3);
        assert_eq!(set.velocity[0][0], 0.0);
    }
}

#[test]
fn follows_straight_streamline_in_channel() {
    let p = DemParams {
        gravity: [0.0; 3],
        ..Default::default()
    };
    let flow = PlaneChannel {
        gap: 40e-6,
        u_max: 1e-3,
    };
    let walls = WallField::from_mask(&open_box([100, 10, 20], 2e-6)).unwrap();
    let mut set = ParticleSet::new();
    let x0 = [10e-6, 10e-6, 15e-6];
    one(&mut set, x0, [0.0; 3], 2.5e-6);
    let mut dem = Dem::new(p.clone()).unwrap();
    let t = 0.04;
    dem.advance(&mut set, &flow, &walls, t, &mut Vec::new());
    let u = flow.velocity(x0)[0];
    let tau = response_time(p.density, 5e-6, p.fluid_viscosity);
    let want = x0[0] + u * (t - tau * (1.0 - (-t / tau).exp()));
    let x = set.position[0];
    eprintln!(
        "channel: x {:.9e} want {:.9e}, drift y {:.1e} z {:.1e}",
        x[0],
        want,
        x[1] - x0[1],
        x[2] - x0[2]
    );
    assert!((x[0] - want).abs() < 1e-9 * want);
    assert!((x[1] - x0[1]).abs() < 1e-15 && (x[2] - x0[2]).abs() < 1e-15);
}

#[test]
fn follows_curved_streamline_through_constriction() {
    let p = DemParams {
        gravity: [0.0; 3],
        ..Default::default()
    };
    let c = Constriction {
        length: 200e-6,
        centre: 40e-6,
        r_in: 36e-6,
        r_throat: 12e-6,
        q: 1e-12,
    };
    let walls = WallField::from_mask(&open_box([100, 40, 40], 2e-6)).unwrap();
    let mut set = ParticleSet::new();
    let r0 = 0.5 * c.radius(5e-6).0;
    let x0 = [5e-6, c.centre + r0, c.centre];
    let v0 = c.velocity(x0);
    one(&mut set, x0, v0, 1e-6);
    let mut dem = Dem::new(p).unwrap();
    let mut worst = 0.0f64;
    for _ in 0..400 {
        dem.advance(&mut set, &c, &walls, 2e-3, &mut Vec::new());
        if set.is_empty() || set.position[0][0] > 0.95 * c.length {
            break;
        }
        let x = set.position[0];
        let r = ((x[1] - c.centre).powi(2) + (x[2] - c.centre).powi(2)).sqrt();
        worst = worst.max((r / c.radius(x[0]).0 - 0.5).abs());
    }
    eprintln!("constriction streamline: max |Δ(r/R)| = {worst:.2e}");
    assert!(worst < 5e-3, "drift {worst}");
}

fn bounce(p: DemParams, v0: f64) -> f64 {
    let h = 2e-6;
    let walls = WallField::from_mask(&floor_box([8, 8, 40], h, 4)).unwrap();
    let a = 5e-6;
    let mut set = ParticleSet::new();
    one(&mut set, [8e-6, 8e-6, 8e-6 + a + 6e-6], [0.0, 0.0, -v0], a);
    let mut dem = Dem::new(p).unwrap();
    let s = dem.advance(&mut set, &Still, &walls, 12e-6 / v0, &mut Vec::new());
    assert!(
        s.max_overlap_ratio > 0.0 && set.velocity[0][2] > 0.0,
        "no bounce: {s:?}"
    );
    set.velocity[0][2] / v0
}

#[test]
fn wall_bounce_restitution_hertz_and_linear() {
    for (e, model, v0) in [
        (0.5, ContactModel::HertzMindlin, 1e-3),
        (0.5, ContactModel::HertzMindlin, 1e-2),
        (0.9, ContactModel::HertzMindlin, 1e-3),
        (0.2, ContactModel::HertzMindlin, 1e-3),
        (
            0.5,
            ContactModel::Linear {
                kn: 1.0,
                kt_over_kn: 0.3,
            },
            1e-3,
        ),
    ] {
        let p = DemParams {
            restitution: e,
            contact: model,
            fluid_viscosity: 1e-11,
            ..ballistic()
        };
        let law = ContactLaw::new(&p);
        let (pe, qe) = if model == ContactModel::HertzMindlin {
            (1.5, 0.25)
        } else {
            (1.0, 0.0)
        };
        let e_std = restitution_of(law.standard_gamma(e), pe, qe);
        let got = bounce(p, v0);
        eprintln!("wall bounce {model:?} e {e} v0 {v0}: measured {got:.4} ({:+.2}%), standard-relation damping would give {e_std:.4}", 100.0 * (got / e - 1.0));
        assert!((got / e - 1.0).abs() < 0.02, "e {e}: got {got}");
    }
}

#[test]
fn damping_calibration_reproduces_restitution() {
    for e in [0.1, 0.3, 0.5, 0.7, 0.9, 0.99] {
        let g = calibrate_gamma(e, 1.5, 0.25);
        let r = restitution_of(g, 1.5, 0.25);
        assert!((r - e).abs() < 1e-6, "{e}: {r}");
        let gl = calibrate_gamma(e, 1.0, 0.0);
        assert!((restitution_of(gl, 1.0, 0.0) - e).abs() < 1e-6);
    }
    assert!((restitution_of(0.0, 1.5, 0.25) - 1.0).abs() < 1e-6);
}

#[test]
fn head_on_particle_collision_restitution() {
    for e in [0.5, 0.8] {
        let p = DemParams {
            restitution: e,
            fluid_viscosity: 1e-11,
            ..ballistic()
        };
        let walls = WallField::from_mask(&open_box([40, 10, 10], 2e-6)).unwrap();
        let mut set = ParticleSet::new();
        let a = 5e-6;
        let v0 = 1e-3;
        one(&mut set, [25e-6, 10e-6, 10e-6], [v0, 0.0, 0.0], a);
        one(&mut set, [55e-6, 10e-6, 10e-6], [-v0, 0.0, 0.0], a);
        let mut dem = Dem::new(p).unwrap();
        let s = dem.advance(&mut set, &Still, &walls, 15e-6 / v0, &mut Vec::new());
        let rel = (set.velocity[1][0] - set.velocity[0][0]) / (2.0 * v0);
        eprintln!(
            "head-on e {e}: measured {rel:.4}, lock fraction {:.2}, overlap {:.2e}",
            s.lock_fraction, s.max_overlap_ratio
        );
        assert!((rel / e - 1.0).abs() < 0.02, "{rel}");
        // momentum conserved
        assert!((set.velocity[0][0] + set.velocity[1][0]).abs() < 1e-9 * v0);
    }
}

#[test]
fn coulomb_sliding_at_friction_limit() {
    let mu_f = 0.3;
    let p = DemParams {
        friction: mu_f,
        capture: CaptureParams {
            enabled: false,
            ..Default::default()
        },
        ..Default::default()
    };
    let h = 2e-6;
    let walls = WallField::from_mask(&floor_box([200, 8, 16], h, 4)).unwrap();
    let a = 5e-6;
    let u = 1e-3;
    let mut set = ParticleSet::new();
    one(&mut set, [20e-6, 8e-6, 8e-6 + a], [u, 0.0, 0.0], a);
    let mut dem = Dem::new(p.clone()).unwrap();
    dem.advance(
        &mut set,
        &Uniform([u, 0.0, 0.0]),
        &walls,
        3e-4,
        &mut Vec::new(),
    );
    let m = p.density * 4.0 / 3.0 * std::f64::consts::PI * a * a * a;
    let weight = m * (1.0 - p.fluid_density / p.density) * 9.81;
    let zeta = 6.0 * std::f64::consts::PI * p.fluid_viscosity * a;
    let v_want = u - mu_f * weight / zeta;
    let w_want = mu_f * weight * a / (8.0 * std::f64::consts::PI * p.fluid_viscosity * a * a * a);
    let v = set.velocity[0][0];
    let w = set.omega[0][1];
    let friction = zeta * (u - v) / weight;
    eprintln!("sliding: v {v:.6e} want {v_want:.6e}; ω_y {w:.4} want {w_want:.4}; μ_eff {friction:.4} (set {mu_f})");
    assert!((friction / mu_f - 1.0).abs() < 0.01);
    assert!((w / w_want - 1.0).abs() < 0.01);
}

#[test]
fn faxen_factor_values() {
    assert!((faxen_factor(1.0, 1e9) - 1.0).abs() < 1e-8);
    let f = faxen_factor(1.0, 1.0);
    assert!((f - 1.0 / (1.0 - 9.0 / 16.0 + 1.0 / 8.0 - 45.0 / 256.0 - 1.0 / 16.0)).abs() < 1e-12);
    assert!(faxen_factor(1.0, 2.0) > 1.0 && faxen_factor(1.0, 2.0) < f);
}

#[test]
fn faxen_slows_settling_parallel_to_a_wall() {
    // gravity along x, parallel to the floor; centre at 2a above the wall
    let a = 5e-6;
    let p = DemParams {
        gravity: [9.81, 0.0, 0.0],
        faxen: true,
        ..Default::default()
    };
    let walls = WallField::from_mask(&floor_box([200, 8, 16], 2e-6, 4)).unwrap();
    let mut set = ParticleSet::new();
    one(&mut set, [20e-6, 8e-6, 8e-6 + 2.0 * a], [0.0; 3], a);
    let mut dem = Dem::new(p.clone()).unwrap();
    dem.advance(&mut set, &Still, &walls, 3e-4, &mut Vec::new());
    let vt = (p.density - p.fluid_density) * 9.81 * 4.0 * a * a / (18.0 * p.fluid_viscosity);
    let want = vt / faxen_factor(a, 2.0 * a);
    eprintln!(
        "Faxén: v {:.5e} want {want:.5e} (free {vt:.5e})",
        set.velocity[0][0]
    );
    assert!((set.velocity[0][0] / want - 1.0).abs() < 1e-3);
}
