//! Injection, mass balance, straining, bridging, deposition and release.

use super::*;
use crate::geom::Axis;

/// The generated constriction used by the capture tests: tube of 26 µm inlet radius narrowing
/// to 8 µm, 120 µm long, 2 µm voxels; walls closed on the sides; mean inlet speed `u_in`.
pub fn constriction(u_in: f64) -> (Constriction, PoreMask, WallField, f64) {
    let h = 2e-6;
    let r_in = 26e-6;
    let c = Constriction {
        length: 120e-6,
        centre: 30e-6,
        r_in,
        r_throat: 8e-6,
        q: u_in * std::f64::consts::PI * r_in * r_in,
    };
    let mask = c.mask([60, 30, 30], h);
    let walls = WallField::from_mask_closed(&mask, Axis::X).unwrap();
    // percolation diameter: twice the largest clearance on the throat plane
    let mut best = 0.0f64;
    for j in 0..120 {
        for k in 0..120 {
            let x = [
                60e-6,
                15e-6 + 30e-6 * j as f64 / 120.0,
                15e-6 + 30e-6 * k as f64 / 120.0,
            ];
            best = best.max(walls.distance_and_normal(x).0);
        }
    }
    (c, mask, walls, 2.0 * best)
}

pub fn run_injection(
    p: &DemParams,
    conc: f64,
    u_in: f64,
    t_inject: f64,
    t_after: f64,
) -> (ParticleSet, Vec<ParticleEvent>, StepStats, f64) {
    let (flow, mask, walls, dperc) = constriction(u_in);
    let mut inj = Injector::new(&mask, &flow, Axis::X, conc, p).unwrap();
    let mut dem = Dem::new(p.clone()).unwrap();
    let mut set = ParticleSet::new();
    let mut ev = Vec::new();
    let mut s = dem.advance_with_injection(&mut set, &flow, &walls, &mut inj, t_inject, &mut ev);
    let s2 = dem.advance(&mut set, &flow, &walls, t_after, &mut ev);
    s.particle_steps += s2.particle_steps;
    s.max_overlap_ratio = s.max_overlap_ratio.max(s2.max_overlap_ratio);
    s.max_kinetic_energy = s.max_kinetic_energy.max(s2.max_kinetic_energy);
    s.non_finite |= s2.non_finite;
    (set, ev, s, dperc)
}

fn no_gravity() -> DemParams {
    DemParams {
        gravity: [0.0; 3],
        ..Default::default()
    }
}

#[test]
fn straining_is_geometric() {
    let (_, _, _, dperc) = constriction(1e-3);
    eprintln!("percolation diameter {:.2} µm", dperc * 1e6);
    // larger than the throat: all retained
    let big = DemParams {
        diameter: SizeDistribution::Constant(1.3 * dperc),
        ..no_gravity()
    };
    let (set, ev, s, _) = run_injection(&big, 0.15, 2e-3, 0.06, 0.06);
    let strained = ev
        .iter()
        .filter(|e| e.kind == EventKind::Retained(Mechanism::Straining))
        .count();
    eprintln!(
        "big: injected {} retained {} exited {} strained {strained}, steps {}",
        set.injected,
        set.retained(),
        set.exited,
        s.particle_steps
    );
    assert!(set.injected >= 5);
    assert_eq!(set.exited, 0);
    assert_eq!(set.retained(), set.injected);
    assert!(strained >= 1);
    // well below: mostly pass
    let small = DemParams {
        diameter: SizeDistribution::Constant(0.3 * dperc),
        ..no_gravity()
    };
    let (set, _, s, _) = run_injection(&small, 0.01, 2e-3, 0.06, 0.1);
    eprintln!(
        "small: injected {} retained {} exited {} in flight {}, steps {}",
        set.injected,
        set.retained(),
        set.exited,
        set.in_flight(),
        s.particle_steps
    );
    assert!(set.injected >= 20);
    assert!(set.exited as f64 >= 0.8 * set.injected as f64);
    assert!(set.mass_balance_holds());
}

#[test]
fn bridging_at_a_throat_two_diameters_wide() {
    let (_, _, _, dperc) = constriction(1e-3);
    let p = DemParams {
        diameter: SizeDistribution::Constant(dperc / 2.0),
        youngs_modulus: 1e6,
        ..no_gravity()
    };
    let (set, ev, s, _) = run_injection(&p, 0.2, 5e-3, 0.01, 0.005);
    let count = |m| {
        ev.iter()
            .filter(|e| e.kind == EventKind::Retained(m))
            .count()
    };
    eprintln!(
        "bridging scene: injected {} retained {} (straining {}, bridging {}, deposition {}) exited {}, steps {}, lock {:.2}",
        set.injected,
        set.retained(),
        count(Mechanism::Straining),
        count(Mechanism::Bridging),
        count(Mechanism::Deposition),
        set.exited,
        s.particle_steps,
        s.lock_fraction
    );
    assert!(count(Mechanism::Bridging) >= 5);
    assert_eq!(
        count(Mechanism::Straining),
        0,
        "each particle is smaller than the throat"
    );
    assert!(!s.non_finite);
}

#[test]
fn mass_balance_exact_every_interval() {
    let h = 2e-6;
    let mask = open_box([50, 12, 12], h);
    let walls = WallField::from_mask_closed(&mask, Axis::X).unwrap();
    let flow = Duct {
        side: 24e-6,
        u_max: 2e-3,
    };
    let p = DemParams {
        diameter: SizeDistribution::LogNormal {
            median: 3e-6,
            sigma_ln: 0.3,
            min: 1.5e-6,
            max: 6e-6,
        },
        ..Default::default()
    };
    let mut inj = Injector::new(&mask, &flow, Axis::X, 0.02, &p).unwrap();
    let mut dem = Dem::new(p).unwrap();
    let mut set = ParticleSet::new();
    let mut ev = Vec::new();
    let mut t = 0.0;
    for _ in 0..12 {
        dem.advance_with_injection(&mut set, &flow, &walls, &mut inj, 0.01, &mut ev);
        t += 0.01;
        assert_eq!(set.injected, set.exited + set.retained() + set.in_flight());
        let n_in = ev.iter().filter(|e| e.kind == EventKind::Injected).count() as u64;
        let n_out = ev.iter().filter(|e| e.kind == EventKind::Exited).count() as u64;
        let n_ret = ev
            .iter()
            .filter(|e| matches!(e.kind, EventKind::Retained(_)))
            .count() as u64;
        assert_eq!(n_in, set.injected);
        assert_eq!(n_out, set.exited);
        assert_eq!(n_ret, set.retained());
    }
    let expected = inj.expected_count(t);
    eprintln!("mass balance: injected {} (+{} pending) expected {expected:.2}, exited {}, retained {}, in flight {}", set.injected, inj.pending, set.exited, set.retained(), set.in_flight());
    assert!(set.injected > 50 && set.exited > 0);
    assert!((set.injected as f64 + inj.pending as f64 - expected).abs() < 1.0);
}

#[test]
fn deposition_then_release_when_flow_changes() {
    let h = 2e-6;
    let walls = WallField::from_mask(&floor_box([10, 10, 20], h, 4)).unwrap();
    let p = DemParams::default();
    let mut set = ParticleSet::new();
    set.push([10e-6, 10e-6, 8e-6 + 10e-6], [0.0; 3], 5e-6);
    let mut dem = Dem::new(p).unwrap();
    let mut ev = Vec::new();
    dem.advance(&mut set, &Still, &walls, 0.5, &mut ev);
    assert_eq!(set.retained(), 1, "{ev:?}");
    assert!(matches!(
        set.state[0],
        ParticleState::Retained {
            mechanism: Mechanism::Deposition,
            ..
        }
    ));
    assert_eq!(dem.release_check(&mut set, &Still, &mut ev), 0);
    let s = dem.advance(&mut set, &Still, &walls, 0.1, &mut ev);
    assert_eq!(s.particle_steps, 0, "frozen particles take no steps");
    assert_eq!(
        dem.release_check(&mut set, &Uniform([1e-3, 0.0, 0.0]), &mut ev),
        1
    );
    assert!(ev.iter().any(|e| e.kind == EventKind::Released));
    dem.advance(&mut set, &Uniform([1e-3, 0.0, 0.0]), &walls, 1e-3, &mut ev);
    assert!(set.velocity[0][0] > 1e-4);
}

#[test]
fn classification_rules() {
    let up = [0.0, 0.0, 1.0];
    let down = [0.0, 0.0, -1.0];
    let side = [1.0, 0.0, 0.0];
    assert_eq!(
        classify(&[up, down], &[], false, -0.5),
        Mechanism::Straining
    );
    assert_eq!(
        classify(&[up, side], &[], false, -0.5),
        Mechanism::Deposition
    );
    assert_eq!(classify(&[up], &[down], false, -0.5), Mechanism::Bridging);
    assert_eq!(classify(&[], &[up, down], false, -0.5), Mechanism::Bridging);
    assert_eq!(classify(&[up], &[side], false, -0.5), Mechanism::Deposition);
    assert_eq!(classify(&[up], &[], true, -0.5), Mechanism::Straining);
}

/// A uniform flow with the ball of radius `r` around `c` made solid (zero velocity), as after a
/// retained particle is painted into the pore space.
struct Painted {
    u: [f64; 3],
    c: [f64; 3],
    r: f64,
}

impl FluidVelocity for Painted {
    fn velocity(&self, x: [f64; 3]) -> [f64; 3] {
        let d2: f64 = (0..3).map(|i| (x[i] - self.c[i]).powi(2)).sum();
        if d2 < self.r * self.r {
            [0.0; 3]
        } else {
            self.u
        }
    }
}

#[test]
fn painting_a_retained_particle_does_not_release_it() {
    // Retained in a slow flow; then its own voxels (and a margin) become solid: the flow at its
    // centre drops to zero, but its approach flow only weakens, so it stays.
    let h = 2e-6;
    let walls = WallField::from_mask(&floor_box([10, 10, 20], h, 4)).unwrap();
    let mut set = ParticleSet::new();
    set.push([10e-6, 10e-6, 8e-6 + 10e-6], [0.0; 3], 5e-6);
    let mut dem = Dem::new(DemParams::default()).unwrap();
    let mut ev = Vec::new();
    dem.advance(&mut set, &Uniform([1e-6, 0.0, 0.0]), &walls, 0.5, &mut ev);
    assert_eq!(set.retained(), 1, "{ev:?}");
    let painted = Painted {
        u: [1e-6, 0.0, 0.0],
        c: set.position[0],
        r: 1.3 * set.radius[0],
    };
    assert_eq!(dem.release_check(&mut set, &painted, &mut ev), 0);
    // A reversed flow does release it.
    let reversed = Painted {
        u: [-1e-6, 0.0, 0.0],
        ..painted
    };
    assert_eq!(dem.release_check(&mut set, &reversed, &mut ev), 1);
}

#[test]
fn release_rules() {
    let cap = CaptureParams::default();
    let u = [1e-4, 0.0, 0.0];
    let weaker = [0.5e-4, 0.0, 0.0];
    let stronger = [2e-4, 0.0, 0.0];
    let reversed = [-1e-4, 0.0, 0.0];
    for m in [Mechanism::Deposition, Mechanism::Bridging] {
        assert!(!released(u, weaker, m, &cap));
        assert!(!released(u, [1.4e-4, 0.0, 0.0], m, &cap));
        assert!(released(u, stronger, m, &cap));
        assert!(released(u, reversed, m, &cap));
    }
    // Strained particles are held by the geometry: more drag presses them into the throat.
    assert!(!released(u, stronger, Mechanism::Straining, &cap));
    assert!(released(u, reversed, Mechanism::Straining, &cap));
}

/// The arrest clock over steps of `h` s at the given centres (m) and speeds (m/s), in contact,
/// under U_s = 1 mm/s for a 10 µm particle: the 1-based step at which it is retained, if any.
fn retained_at(steps: impl Iterator<Item = ([f64; 3], f64)>, h: f64) -> Option<usize> {
    let cap = CaptureParams::default();
    let mut clock = Arrest::STOPPED;
    for (k, (x, speed)) in steps.enumerate() {
        if clock.advance(true, x, speed, 1e-3, 10e-6, h, &cap) {
            return Some(k + 1);
        }
    }
    None
}

#[test]
fn arrest_clock_retains_slow_and_vibrating_particles_and_not_moving_ones() {
    let cap = CaptureParams::default();
    // defaults: threshold 0.05 × 1 mm/s = 50 µm/s; hold 0.2 × 10 µm / 1 mm/s = 2 ms;
    // hold radius 0.05 × 0.2 × 10 µm = 100 nm
    let (thr, hold, r_hold) = (5e-5, 2e-3, 1e-7);
    let h = 1e-5; // 200 steps to the hold
                  // slower than the threshold at every step: retained at the step the hold is reached, as
                  // under the instantaneous-speed rule
    let creeping = (0..1000).map(|k| ([0.5 * thr * h * k as f64, 0.0, 0.0], 0.5 * thr));
    let at = retained_at(creeping, h).unwrap();
    assert!((at as f64 * h - hold).abs() <= 1.0001 * h, "{at}");
    // vibrating in place (a particle wedged where the wall normal flips each step): the
    // instantaneous speed is 4 × the threshold on every other step, the centre stays within
    // 0.3 r_hold of where it first slowed: retained after the same hold
    let vibrating = (0..1000).map(|k| {
        let s = if k % 2 == 0 { 1.0 } else { -1.0 };
        (
            [0.3 * r_hold * s, 0.0, 0.0],
            if k % 2 == 0 { 0.5 } else { 4.0 } * thr,
        )
    });
    let at = retained_at(vibrating, h).unwrap();
    assert!((at as f64 * h - hold).abs() <= 1.0001 * h, "{at}");
    // moving at twice the threshold: the clock never starts
    let moving = (0..10_000).map(|k| ([2.0 * thr * h * k as f64, 0.0, 0.0], 2.0 * thr));
    assert_eq!(retained_at(moving, h), None);
    // slow at one step, then drifting at twice the threshold while reporting slow speeds (a
    // particle sliding along a crease with a vibrating velocity): it leaves the hold radius in
    // half the hold, and its clock restarts from there, so it is never retained
    let sliding = (0..10_000).map(|k| ([2.0 * thr * h * k as f64, 0.0, 0.0], 0.5 * thr));
    assert_eq!(retained_at(sliding, h), None);
    // losing contact stops the clock
    let mut clock = Arrest::STOPPED;
    assert!(!clock.advance(true, [0.0; 3], 0.0, 1e-3, 10e-6, h, &cap));
    assert!(clock.is_slow());
    assert!(!clock.advance(false, [0.0; 3], 0.0, 1e-3, 10e-6, h, &cap));
    assert_eq!(clock, Arrest::STOPPED);
}
