//! Hard cases (no NaN, bounded energy) and determinism.

use super::capture::run_injection;
use super::*;

fn energy_scale(p: &DemParams, set: &ParticleSet, speed: f64) -> f64 {
    // every particle ever injected moving at twice the largest fluid speed
    let a = set
        .radius
        .iter()
        .copied()
        .fold(0.5 * p.diameter.range().1, f64::max);
    let m = p.density * 4.0 / 3.0 * std::f64::consts::PI * a * a * a;
    0.5 * m * (2.0 * speed).powi(2) * set.injected as f64
}

fn check(name: &str, p: &DemParams, set: &ParticleSet, s: &StepStats, speed: f64) {
    check_overlap(name, p, set, s, speed, 0.05)
}

fn check_overlap(
    name: &str,
    p: &DemParams,
    set: &ParticleSet,
    s: &StepStats,
    speed: f64,
    max_overlap: f64,
) {
    eprintln!(
        "{name}: injected {} retained {} exited {}, steps {}, reach violations {}, max overlap/a {:.3e}, KE max {:.3e} J (bound {:.3e}), lock {:.2}",
        set.injected, set.retained(), set.exited, s.particle_steps, s.reach_violations, s.max_overlap_ratio,
        s.max_kinetic_energy, energy_scale(p, set, speed), s.lock_fraction
    );
    assert!(!s.non_finite, "{name}: NaN");
    assert!(
        s.max_kinetic_energy <= energy_scale(p, set, speed),
        "{name}: energy"
    );
    assert!(s.max_overlap_ratio < max_overlap, "{name}: overlap");
    assert!(set.mass_balance_holds());
}

/// Fastest fluid speed of the constriction at mean inlet speed u_in (throat centre line).
fn throat_speed(u_in: f64) -> f64 {
    2.0 * u_in * (26.0f64 / 8.0).powi(2)
}

#[test]
fn hard_tau_p_thousand_times_below_contact_step() {
    let d = 6e-6;
    let base = DemParams {
        diameter: SizeDistribution::Constant(d),
        ..Default::default()
    };
    let dt = contact_step(&base, 0.5 * d, 2.0 * throat_speed(2e-3));
    let mu = base.density * d * d / (18.0 * dt / 1000.0);
    let p = DemParams {
        fluid_viscosity: mu,
        ..base
    };
    let tau = response_time(p.density, d, mu);
    eprintln!("tau_p {tau:.2e} s, contact step {dt:.2e} s, mu {mu:.1} Pa s");
    let (set, _, s, _) = run_injection(&p, 0.05, 2e-3, 0.01, 0.01);
    // The drag of this viscous fluid squashes the soft particle against the wall: Hertz balance
    // ζ u = 4/3 E* √a δ^{3/2} gives the static overlap to expect.
    let zeta = 3.0 * std::f64::consts::PI * mu * d;
    let k = 4.0 / 3.0 * p.effective_modulus() * (0.5 * d).sqrt();
    let delta = (zeta * throat_speed(2e-3) / k).powf(2.0 / 3.0) / (0.5 * d);
    eprintln!("expected static overlap/a up to {delta:.3}");
    check_overlap(
        "tau_p << dt",
        &p,
        &set,
        &s,
        throat_speed(2e-3),
        (2.0 * delta + 0.05).min(1.0),
    );
}

#[test]
fn hard_ten_percent_inlet_concentration() {
    let (_, _, _, dperc) = super::capture::constriction(1e-3);
    let p = DemParams {
        diameter: SizeDistribution::Constant(0.3 * dperc),
        ..Default::default()
    };
    let (set, _, s, _) = run_injection(&p, 0.10, 2e-3, 0.012, 0.005);
    check("c = 10%", &p, &set, &s, throat_speed(2e-3));
    assert!(set.injected > 100);
}

#[test]
fn hard_particle_equal_to_throat() {
    let (_, _, _, dperc) = super::capture::constriction(1e-3);
    let p = DemParams {
        diameter: SizeDistribution::Constant(dperc),
        ..Default::default()
    };
    let (set, _, s, _) = run_injection(&p, 0.1, 2e-3, 0.04, 0.03);
    check("d = d_perc", &p, &set, &s, throat_speed(2e-3));
}

/// Uniform flow above z = 30 µm, stagnant below.
struct DeadZone;
impl FluidVelocity for DeadZone {
    fn velocity(&self, x: [f64; 3]) -> [f64; 3] {
        if x[2] > 30e-6 {
            [1e-3, 0.0, 0.0]
        } else {
            [0.0; 3]
        }
    }
}

#[test]
fn hard_stagnant_pore() {
    let h = 2e-6;
    let walls = WallField::from_mask(&floor_box([30, 30, 30], h, 2)).unwrap();
    let p = DemParams::default();
    let mut set = ParticleSet::new();
    for z in [10e-6, 21e-6, 32e-6] {
        for j in 0..4 {
            for i in 0..4 {
                let x = [12e-6 + 11e-6 * i as f64, 12e-6 + 11e-6 * j as f64, z];
                set.push(x, [0.0; 3], 5e-6);
            }
        }
    }
    let mut dem = Dem::new(p.clone()).unwrap();
    let mut ev = Vec::new();
    let s = dem.advance(&mut set, &DeadZone, &walls, 0.15, &mut ev);
    check("stagnant pore", &p, &set, &s, 1e-3);
    let s2 = dem.advance(&mut set, &Still, &walls, 0.1, &mut ev);
    check("still", &p, &set, &s2, 1e-3);
    assert!(set.retained() >= 16);
}

#[test]
fn deterministic_for_seed_and_threads() {
    let p = DemParams {
        diameter: SizeDistribution::LogNormal {
            median: 5e-6,
            sigma_ln: 0.25,
            min: 3e-6,
            max: 9e-6,
        },
        seed: 7,
        ..Default::default()
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let (set, ev, _, _) = run_injection(&p, 0.05, 2e-3, 0.01, 0.004);
            (set.state_hash(), ev.len())
        })
    };
    let a = run(2);
    let b = run(2);
    let c = run(1);
    eprintln!("hashes {a:?} {b:?} {c:?}");
    assert_eq!(a, b);
    assert_eq!(a, c, "the scheme does not depend on the thread count");
}

#[test]
fn fixed_step_reference_agrees_with_adaptive() {
    // same scene, both schemes: a particle landing on the floor, one free above it, one pair
    let walls = WallField::from_mask(&floor_box([20, 10, 20], 2e-6, 2)).unwrap();
    let mk = |scheme| {
        let p = DemParams {
            scheme,
            ..Default::default()
        };
        let mut set = ParticleSet::new();
        set.push([10e-6, 10e-6, 30e-6], [0.0; 3], 4e-6);
        set.push([20e-6, 10e-6, 8.5e-6], [0.0; 3], 4e-6);
        let mut dem = Dem::new(p).unwrap();
        let s = dem.advance(
            &mut set,
            &Uniform([2e-4, 0.0, 0.0]),
            &walls,
            0.01,
            &mut Vec::new(),
        );
        (set, s)
    };
    let (a, sa) = mk(Scheme::Adaptive);
    let (b, sb) = mk(Scheme::FixedStep);
    eprintln!(
        "adaptive {} steps, fixed {} steps",
        sa.particle_steps, sb.particle_steps
    );
    assert!(sa.particle_steps * 3 < sb.particle_steps);
    for i in 0..2 {
        for k in 0..3 {
            assert!(
                (a.position[i][k] - b.position[i][k]).abs() < 1e-3 * 4e-6,
                "{i} {k}: {:?} {:?}",
                a.position[i],
                b.position[i]
            );
        }
    }
}
