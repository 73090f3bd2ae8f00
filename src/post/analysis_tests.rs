//! Record-level checks of [`analyse`]: records drawn at random from the clean-bed DBF solution
//! (and from λ(σ) = λ0(1 + εσ)) give back the λ and ε they were drawn with.

use super::*;
use crate::geom::Axis;
use rand::{Rng, SeedableRng};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

fn sample() -> SampleInfo {
    // L = 4 mm, φ = 0.3, u = 0.1 mm/s: one pore volume every 12 s.
    SampleInfo {
        name: "synthetic".into(),
        axis: Axis::X,
        length_m: 4e-3,
        cross_section_m2: 1e-6,
        voxel_size_m: 1e-5,
        porosity: 0.3,
        darcy_velocity_m_s: 1e-4,
        concentration: 1e-3,
        pore_volume_time_s: 12.0,
        planned_pore_volumes: 50.0,
        clean_permeability_m2: 1e-12,
        plan_sha256: None,
    }
}

/// Particles injected at a constant rate over `t_end`; each moves at the pore velocity u/φ
/// ([`draw_moving`]: at `speed_factor` times it) and is captured with probability λ per unit length (the kinetics of ∂σ/∂t = λuc), with λ taken at
/// the bed retention σ it meets: σ when it enters, or with `seen` σ(t + τ/2) of that history
/// (mid-transit). Retained where it stops inside [0, L], exits at L otherwise. Returns the
/// events and an interval table of `rows` rows.
#[allow(clippy::too_many_arguments)]
fn draw(
    s: &SampleInfo,
    lambda_of: impl Fn(f64) -> f64,
    seen: Option<&[(f64, f64)]>,
    diameter: f64,
    n: usize,
    t_end: f64,
    rows: usize,
    seed: u64,
) -> (Vec<EventRow>, Vec<IntervalRow>) {
    draw_moving(s, 1.0, lambda_of, seen, diameter, n, t_end, rows, seed)
}

#[allow(clippy::too_many_arguments)]
fn draw_moving(
    s: &SampleInfo,
    speed_factor: f64,
    lambda_of: impl Fn(f64) -> f64,
    seen: Option<&[(f64, f64)]>,
    diameter: f64,
    n: usize,
    t_end: f64,
    rows: usize,
    seed: u64,
) -> (Vec<EventRow>, Vec<IntervalRow>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let v = std::f64::consts::PI / 6.0 * diameter.powi(3);
    let speed = speed_factor * s.length_m / s.pore_volume_time_s;
    let mut pending: BinaryHeap<Reverse<u64>> = BinaryHeap::new();
    let mut retained_now = 0usize;
    let mut events = Vec::with_capacity(n);
    for i in 0..n {
        let t = (i as f64 + 0.5) * t_end / n as f64;
        while pending.peek().is_some_and(|r| f64::from_bits(r.0) <= t) {
            pending.pop();
            retained_now += 1;
        }
        let sigma = match seen {
            Some(h) => {
                let t_mid = t + 0.5 * s.pore_volume_time_s / speed_factor;
                mean_over(h, t_mid, t_mid)
            }
            None => retained_now as f64 * v / s.bulk_volume(),
        };
        let u: f64 = rng.gen();
        let d = -(1.0 - u).ln() / lambda_of(sigma);
        let fate = if d > s.length_m {
            FateRecord::Exited {
                time: t + s.length_m / speed,
                position: [s.length_m, 0.0, 0.0],
            }
        } else {
            pending.push(Reverse((t + d / speed).to_bits()));
            FateRecord::Retained {
                time: t + d / speed,
                position: [d, 0.0, 0.0],
                mechanism: Mechanism::Straining,
            }
        };
        events.push(EventRow {
            id: i as u64,
            diameter,
            injected_s: t,
            injected_position: Some([0.0; 3]),
            fate,
        });
    }
    let mut inj: Vec<f64> = events.iter().map(|e| e.injected_s).collect();
    let mut out = Vec::new();
    let mut ret = Vec::new();
    for e in &events {
        match e.fate {
            FateRecord::Exited { time, .. } => out.push(time),
            FateRecord::Retained { time, .. } => ret.push(time),
            FateRecord::InFlight => {}
        }
    }
    for v in [&mut inj, &mut out, &mut ret] {
        v.sort_by(f64::total_cmp);
    }
    let count = |v: &[f64], t: f64| v.partition_point(|&x| x <= t) as u64;
    let intervals = (1..=rows)
        .map(|k| {
            let t = t_end * k as f64 / rows as f64;
            let (i, x, r) = (count(&inj, t), count(&out, t), count(&ret, t));
            IntervalRow {
                time_s: t,
                pore_volumes: t / s.pore_volume_time_s,
                injected: i,
                exited: x,
                retained: r,
                in_flight: i - x - r,
                permeability_m2: s.clean_permeability_m2,
                pressure_drop_pa: 1.0,
                painted_voxels: 0,
            }
        })
        .collect();
    // What the run would write: fates decided after the last row are still in flight.
    for e in &mut events {
        let t = match e.fate {
            FateRecord::Exited { time, .. } | FateRecord::Retained { time, .. } => time,
            FateRecord::InFlight => continue,
        };
        if t > t_end {
            e.fate = FateRecord::InFlight;
        }
    }
    (events, intervals)
}

#[test]
fn both_estimators_and_the_rates_recover_a_known_lambda_from_records() {
    // λL = 1. The profile estimate is the weaker one (±1.1 % at 95 % with 2·10⁵ captures):
    // 3·10⁵ injected particles put 2 % beyond three standard deviations for both.
    let s = sample();
    let lambda = 250.0;
    let (events, intervals) = draw(&s, |_| lambda, None, 1e-7, 300_000, 20.0 * 12.0, 400, 11);
    let a = analyse(&events, &intervals, &s, &PostSettings::default());
    let l = &a.filtration.lambda;
    let e = l.effluent_per_m.value().unwrap();
    let p = l.profile_per_m.value().unwrap();
    let r = l.rate_per_m.value().unwrap();
    println!("λ = {lambda}: effluent {e:?}\nprofile {p:?}\nrates {r:?}");
    assert!((e.value / lambda - 1.0).abs() < 0.02, "effluent {e:?}");
    assert!((p.value / lambda - 1.0).abs() < 0.02, "profile {p:?}");
    assert!((r.value / lambda - 1.0).abs() < 0.02, "rates {r:?}");
    assert!(e.low < lambda && lambda < e.high, "{e:?}");
    assert!(p.low < lambda && lambda < p.high, "{p:?}");
    // Constant λ: the windows see no trend and the core prediction uses a constant λ.
    let fits = l.lambda_of_sigma.fits.value().unwrap();
    assert_eq!(fits.better, "constant", "{}", fits.why);
    let core = l.core_prediction.value().unwrap();
    assert!(matches!(core.lambda_model, LambdaModel::Constant { .. }));
    assert!(core.mass_balance_relative.abs() < 1e-12);
    // The effluent plateau after breakthrough is e^(−λL) = 0.368.
    let late: Vec<f64> = a.effluent.iter().skip(5).filter_map(|b| b.ratio).collect();
    let mean = late.iter().sum::<f64>() / late.len() as f64;
    assert!(
        (mean / (-1.0f64).exp() - 1.0).abs() < 0.02,
        "plateau {mean}"
    );
}

#[test]
fn the_filling_fit_recovers_epsilon_from_records() {
    let s = sample();
    let (lambda0, epsilon) = (250.0, 5000.0);
    // Particle volume 1e-9 of the bulk: σ reaches about 1.5e-4, so λ grows by ~75 %.
    let d = (6.0 * 1e-9 * s.bulk_volume() / std::f64::consts::PI).cbrt();
    let settings = PostSettings {
        windows: 10,
        ..PostSettings::default()
    };
    // Two passes: the first gives the bed history σ(t), the second draws each particle with
    // λ at σ(t + τ/2) of that history, the σ the windows assign (their mid-transit).
    let law = |sigma: f64| lambda0 * (1.0 + epsilon * sigma);
    let (first, rows) = draw(&s, law, None, d, 300_000, 50.0 * 12.0, 400, 12);
    let history = sigma_history(&rows, &s, mean_particle_volume(&first));
    let (events, intervals) = draw(&s, law, Some(&history), d, 300_000, 50.0 * 12.0, 400, 12);
    let a = analyse(&events, &intervals, &s, &settings);
    let fits = a.filtration.lambda.lambda_of_sigma.fits.value().unwrap();
    let f = &fits.filling;
    println!("ε = {epsilon}, λ0 = {lambda0}: {f:?}");
    assert_eq!(fits.better, "filling", "{}", fits.why);
    assert!(
        (f.epsilon - epsilon).abs() <= 1.96 * f.epsilon_se,
        "ε = {} ± {} against {epsilon}",
        f.epsilon,
        f.epsilon_se
    );
    assert!(f.epsilon_se < 0.2 * epsilon, "{f:?}");
    assert!((f.lambda0 - lambda0).abs() <= 1.96 * f.lambda0_se, "{f:?}");
    assert!(fits.langmuir.value().is_none());
    let core = a.filtration.lambda.core_prediction.value().unwrap();
    assert!(matches!(core.lambda_model, LambdaModel::Linear { .. }));
}

#[test]
fn too_few_events_give_reasons_not_numbers() {
    let s = sample();
    let (events, intervals) = draw(&s, |_| 250.0, None, 1e-7, 12, 24.0, 4, 3);
    let a = analyse(&events, &intervals, &s, &PostSettings::default());
    let l = &a.filtration.lambda;
    assert_eq!(
        l.lambda_of_sigma.fits.reason(),
        Some("0 of 5 windows have enough decided particles (injected one pore volume before the end, at least 10 and 90 % with known fates); a fit of λ(σ) needs 3")
    );
    assert_eq!(
        l.beta.beta.reason(),
        Some("no flow re-solve after particles were retained: k(σ) has only the clean bed")
    );
    let json = serde_json::to_value(&a.filtration).unwrap();
    // every estimator is a value with an interval or null with a reason
    for key in [
        "effluent_per_m",
        "path_length_per_m",
        "rate_per_m",
        "profile_per_m",
        "profile_binned_per_m",
    ] {
        let v = &json["lambda"][key];
        let interval = v["value"].is_number() && v["low"].is_number() && v["high"].is_number();
        let reasoned = v["value"].is_null() && v["reason"].is_string();
        assert!(interval || reasoned, "{key}: {v}");
    }
    assert!(json["lambda"]["lambda_of_sigma"]["fits"]["value"].is_null());
    assert!(json["lambda"]["beta"]["beta"]["value"].is_null());
}

#[test]
fn beta_comes_from_the_re_solves() {
    let s = sample();
    let (events, mut intervals) = draw(&s, |_| 250.0, None, 1e-7, 200, 24.0, 8, 4);
    // Two re-solves: σ of the particles retained at the re-solve (the DBF model's σ), k0/k =
    // 1 + 200σ exactly; the painted voxels are fewer than the particles' volume.
    let beta = 200.0;
    let v = mean_particle_volume(&events);
    for (row, painted) in [(3usize, 400u64), (6, 1000)] {
        let sigma = intervals[row].retained as f64 * v / s.bulk_volume();
        assert!(sigma > 0.0);
        for r in &mut intervals[row..] {
            r.painted_voxels = painted;
            r.permeability_m2 = s.clean_permeability_m2 / (1.0 + beta * sigma);
        }
    }
    let a = analyse(&events, &intervals, &s, &PostSettings::default());
    let b = &a.filtration.lambda.beta;
    assert_eq!(b.table.len(), 3);
    let voxel = s.voxel_size_m.powi(3);
    assert_eq!(b.table[1].sigma_painted, 400.0 * voxel / s.bulk_volume());
    // k/k0 = 1 − 2e-9 here: 1/k − 1 keeps about seven digits
    assert!((b.beta.value().unwrap() / beta - 1.0).abs() < 1e-6);
    assert!(b.beta_se.value().unwrap().abs() < 1e-6 * beta);
    assert_eq!(a.filtration.flow_solves, 3);
}

/// Events of particles injected at x = `x0` (m) one per second from t = 0, with the given fates
/// ("r" retained at the position, "e" exited at L, "f" in flight), and a single interval row at
/// `t_end`.
fn constructed(
    s: &SampleInfo,
    x0: Option<f64>,
    fates: &[(&str, f64)],
    t_end: f64,
) -> (Vec<EventRow>, Vec<IntervalRow>) {
    let events: Vec<EventRow> = fates
        .iter()
        .enumerate()
        .map(|(i, &(fate, x))| EventRow {
            id: i as u64,
            diameter: 1e-5,
            injected_s: i as f64,
            injected_position: x0.map(|x0| [x0, 0.0, 0.0]),
            fate: match fate {
                "r" => FateRecord::Retained {
                    time: i as f64 + 0.5,
                    position: [x, 0.0, 0.0],
                    mechanism: Mechanism::Straining,
                },
                "e" => FateRecord::Exited {
                    time: i as f64 + 0.5,
                    position: [s.length_m + 1e-6, 0.0, 0.0],
                },
                _ => FateRecord::InFlight,
            },
        })
        .collect();
    let count = |f: &str| fates.iter().filter(|(g, _)| *g == f).count() as u64;
    let intervals = vec![IntervalRow {
        time_s: t_end,
        pore_volumes: t_end / s.pore_volume_time_s,
        injected: fates.len() as u64,
        exited: count("e"),
        retained: count("r"),
        in_flight: count("f"),
        permeability_m2: s.clean_permeability_m2,
        pressure_drop_pa: 1.0,
        painted_voxels: 0,
    }];
    (events, intervals)
}

#[test]
fn path_length_lambda_is_captures_over_distance_exactly() {
    // L = 4 mm. Three captures at 1, 2 and 3 mm and seven exits: from the inlet face the
    // particles travelled 1 + 2 + 3 + 7·4 = 34 mm, so λ = 3/0.034 m; injected 0.5 mm in, each
    // travelled 0.5 mm less: 3/0.029 m. Interval: Garwood's limits for 3 over the same distance.
    let s = sample();
    let mut fates = vec![("r", 1e-3), ("r", 2e-3), ("r", 3e-3)];
    fates.extend([("e", 0.0); 7]);
    let (lo3, hi3) = (0.618_672_1, 8.767_273);
    for (x0, distance) in [(None, 0.034), (Some(0.0), 0.034), (Some(5e-4), 0.029)] {
        let (events, intervals) = constructed(&s, x0, &fates, 20.0);
        let a = analyse(&events, &intervals, &s, &PostSettings::default());
        let l = &a.filtration.lambda;
        let p = l.path_length_per_m.value().unwrap();
        assert!((p.value - 3.0 / distance).abs() < 1e-9, "{x0:?}: {p:?}");
        assert!((p.low - lo3 / distance).abs() < 1e-4, "{p:?}");
        assert!((p.high - hi3 / distance).abs() < 1e-4, "{p:?}");
        assert_eq!((l.travel.decided, l.travel.captured), (10, 3));
        assert_eq!(
            l.travel.measured_from.starts_with("the inlet face"),
            x0.is_none()
        );
        // the effluent of the same particles: −ln(7/10)/L
        let e = l.effluent_per_m.value().unwrap();
        assert!((e.value - -(0.7f64.ln()) / 4e-3).abs() < 1e-9);
    }
}

#[test]
fn the_rates_use_the_particles_own_speed() {
    // Particles crossing at twice the pore velocity: half as many are in flight at a time, so
    // the rate estimate assuming they move at u/φ comes out at twice λ; with the particles' own
    // travel it recovers λ, like the path length.
    let s = sample();
    let lambda = 250.0;
    let (events, intervals) = draw_moving(
        &s,
        2.0,
        |_| lambda,
        None,
        1e-7,
        200_000,
        20.0 * 12.0,
        400,
        21,
    );
    let a = analyse(&events, &intervals, &s, &PostSettings::default());
    let l = &a.filtration.lambda;
    let r = l.rate_per_m.value().unwrap();
    let p = l.path_length_per_m.value().unwrap();
    let e = l.effluent_per_m.value().unwrap();
    println!("speed 2 u/φ: rates {r:?}\npath length {p:?}\neffluent {e:?}");
    for (name, x) in [("rates", r), ("path length", p), ("effluent", e)] {
        assert!((x.value / lambda - 1.0).abs() < 0.02, "{name}: {x:?}");
        assert!(x.low < lambda && lambda < x.high, "{name}: {x:?}");
    }
    assert!((l.travel.speed_over_pore_velocity - 2.0).abs() < 1e-9);
    let w = l.rate_window.value().unwrap();
    assert!((w.end_pore_volumes - 19.0).abs() < 0.06, "{w:?}");
    // the old form: net retained / ((u/φ) ∫ N_in_flight dt)
    let (mut t0, mut n0, mut flight) = (0.0, 0u64, 0.0);
    for row in &intervals {
        flight += 0.5 * (n0 + row.in_flight) as f64 * (row.time_s - t0);
        (t0, n0) = (row.time_s, row.in_flight);
    }
    let retained = intervals.last().unwrap().retained as f64;
    let old = retained * s.porosity / (s.darcy_velocity_m_s * flight);
    assert!((old / lambda - 2.0).abs() < 0.04, "u/φ form: {old}");
    // the estimators agree with each other; the sample (λL = 1) is long enough for a profile
    let agree = &l.agreement[0];
    assert_eq!(agree.estimator, "effluent");
    assert!(agree.agrees_with.contains(&"path length".to_string()));
    assert!(agree.agrees_with.contains(&"rates".to_string()));
    assert!(!l.profile_check.value().unwrap().too_short);
}

#[test]
fn a_short_sample_is_flagged_and_the_core_uses_the_effluent() {
    // λL = 0.1: too short for a profile estimate; constant λ, so the core takes the effluent λ.
    let s = sample();
    let lambda = 25.0;
    let (events, intervals) = draw(&s, |_| lambda, None, 1e-7, 100_000, 20.0 * 12.0, 200, 22);
    let a = analyse(&events, &intervals, &s, &PostSettings::default());
    let l = &a.filtration.lambda;
    let c = l.profile_check.value().unwrap();
    assert!(c.too_short && (c.lambda_l - 0.1).abs() < 0.01, "{c:?}");
    assert!(
        c.note
            .starts_with("The sample is too short for a profile estimate"),
        "{}",
        c.note
    );
    let core = l.core_prediction.value().unwrap();
    let e = l.effluent_per_m.value().unwrap();
    assert_eq!(
        core.lambda_model,
        LambdaModel::Constant { lambda0: e.value }
    );
    assert!(
        l.core_uses
            .starts_with("The core prediction uses a constant λ from the effluent"),
        "{}",
        l.core_uses
    );
    // every estimator with its interval in results.json
    let json = serde_json::to_value(&a.filtration).unwrap();
    for key in [
        "effluent_per_m",
        "path_length_per_m",
        "rate_per_m",
        "profile_per_m",
        "profile_binned_per_m",
    ] {
        let v = &json["lambda"][key];
        assert!(
            v["value"].is_number() && v["low"].is_number() && v["high"].is_number(),
            "{key}: {v}"
        );
    }
    assert_eq!(json["lambda"]["agreement"].as_array().unwrap().len(), 5);
}
