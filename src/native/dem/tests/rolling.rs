//! Enduring wall contacts: the quasi-static steady state (rolling.rs) against its closed form
//! and against the same contact resolved in contact steps.

use super::*;
use std::f64::consts::PI;

/// A 10 µm sphere resting on the floor of a box (z < 8 µm solid) in a uniform flow along x,
/// advanced for `t` s; returns the final velocity, and the displacement along x and the
/// stats over the last 80 % of `t`.
fn on_floor(quasi_static: bool, friction: f64, u: f64, t: f64) -> ([f64; 3], f64, StepStats) {
    let p = DemParams {
        friction,
        quasi_static_contacts: quasi_static,
        capture: CaptureParams {
            enabled: false,
            ..Default::default()
        },
        ..Default::default()
    };
    let a = 5e-6;
    let walls = WallField::from_mask(&floor_box([400, 8, 16], 2e-6, 4)).unwrap();
    let mut set = ParticleSet::new();
    let x0 = 20e-6;
    set.push([x0, 8e-6, 8e-6 + a], [0.0; 3], a);
    let mut dem = Dem::new(p).unwrap();
    let flow = Uniform([u, 0.0, 0.0]);
    // settle onto the floor and relax, then measure over the rest
    dem.advance(&mut set, &flow, &walls, 0.2 * t, &mut Vec::new());
    let x1 = set.position[0][0];
    let s = dem.advance(&mut set, &flow, &walls, 0.8 * t, &mut Vec::new());
    (set.velocity[0], set.position[0][0] - x1, s)
}

#[test]
fn steady_glide_closed_form() {
    let p = DemParams::default();
    let a = 5e-6;
    let mu = p.fluid_viscosity;
    let n = [0.0, 0.0, 1.0];
    // pressed on by 1e-4 m/s, dragged along x by 1e-5 m/s: rolls at 3/7 of the drift
    let g = steady_glide(&p, a, 1.0, [1e-5, 0.0, -1e-4], n).unwrap();
    assert!(g.rolling);
    assert!((g.velocity[0] / (3.0 / 7.0 * 1e-5) - 1.0).abs() < 1e-12);
    // no slip at the contact point: v + ω × (−a n) = 0
    let slip = g.velocity[0] - a * g.spin[1];
    assert!(slip.abs() < 1e-12 * 1e-5, "slip {slip}");
    assert!((g.normal_force - 6.0 * PI * mu * a * 1e-4).abs() < 1e-12 * g.normal_force);
    // Hertz overlap carries the normal force
    let k = 4.0 / 3.0 * p.effective_modulus() * a.sqrt();
    assert!((k * g.overlap.powf(1.5) / g.normal_force - 1.0).abs() < 1e-12);
    // dragged harder than friction allows: slides with |f| = μ F_n
    let g = steady_glide(&p, a, 1.0, [1e-3, 0.0, -1e-4], n).unwrap();
    assert!(!g.rolling);
    let zeta = 6.0 * PI * mu * a;
    let want = 1e-3 - p.friction * g.normal_force / zeta;
    assert!((g.velocity[0] / want - 1.0).abs() < 1e-12);
    // not pressed on: no glide
    assert!(steady_glide(&p, a, 1.0, [1e-3, 0.0, 1e-6], n).is_none());
}

#[test]
fn rolling_on_a_floor_matches_the_resolved_contact() {
    // v_t ≈ 9.0e-5 m/s presses the particle on; 4e-5 m/s along x is below the rolling limit
    // (u < 7/8 μ_f/0.5 · v_t for μ_f = 0.5)
    let u = 4e-5;
    let t = 0.02;
    let (v_q, dx_q, s_q) = on_floor(true, 0.5, u, t);
    let (v_r, dx_r, s_r) = on_floor(false, 0.5, u, t);
    let want = 3.0 / 7.0 * u;
    eprintln!(
        "rolling: quasi-static v {:.6e}, resolved {:.6e}, want {want:.6e}; dx {dx_q:.6e} vs \
         {dx_r:.6e}; steps {} (glide {}) vs {}",
        v_q[0], v_r[0], s_q.particle_steps, s_q.glide_particle_steps, s_r.particle_steps
    );
    assert!((v_r[0] / want - 1.0).abs() < 0.01);
    assert!((v_q[0] / want - 1.0).abs() < 1e-6);
    assert!((dx_q / dx_r - 1.0).abs() < 0.01);
    assert!(s_q.glide_particle_steps > 0);
    assert!(s_q.particle_steps * 100 < s_r.particle_steps);
}

#[test]
fn sliding_on_a_floor_matches_the_resolved_contact() {
    let u = 1e-3;
    let t = 2e-3;
    let (v_q, dx_q, s_q) = on_floor(true, 0.3, u, t);
    let (v_r, dx_r, s_r) = on_floor(false, 0.3, u, t);
    eprintln!(
        "sliding: quasi-static v {:.6e}, resolved {:.6e}; dx {dx_q:.6e} vs {dx_r:.6e}; steps \
         {} (glide {}) vs {}",
        v_q[0], v_r[0], s_q.particle_steps, s_q.glide_particle_steps, s_r.particle_steps
    );
    assert!((v_q[0] / v_r[0] - 1.0).abs() < 0.01);
    assert!((dx_q / dx_r - 1.0).abs() < 0.01);
    assert!(s_q.particle_steps * 10 < s_r.particle_steps);
}
