use super::*;
use crate::geom::Axis;
use crate::native::dem::Mechanism;
use crate::post::constitutive_verdict::{verdict, Cell, Holds};
use crate::post::records::FateRecord;

fn points(a: f64, b: f64) -> Vec<RatePoint> {
    // ⟨u c⟩ from 1e-6 to 8e-5 m/s over windows of different lengths (T per capture differs).
    (0..12)
        .map(|i| {
            let flux = 1e-6 * 1.5f64.powi(i);
            RatePoint {
                flux,
                rate: a + b * flux,
                rate_per_capture: 1e-5 * (1.0 + (i % 3) as f64),
            }
        })
        .collect()
}

#[test]
fn the_fit_recovers_an_exact_line_and_an_exact_proportion() {
    let (a, b) = (3e-6, 420.0);
    let f = fit_proportionality(&points(a, b)).unwrap();
    assert!((f.slope.value / b - 1.0).abs() < 1e-10, "{f:?}");
    assert!((f.intercept.value / a - 1.0).abs() < 1e-9, "{f:?}");
    assert!(f.line_dispersion.chi2 < 1e-12, "{f:?}");
    assert_eq!(f.line_dispersion.widening, 1.0);
    assert!(f.slope.contains(b) && f.intercept.contains(a));
    assert_eq!(f.points, 12);

    // Through the origin: the slope-only λ is b exactly, the intercept 0 within round-off.
    let f = fit_proportionality(&points(0.0, b)).unwrap();
    assert!((f.lambda.value / b - 1.0).abs() < 1e-12, "{f:?}");
    assert!((f.slope.value / b - 1.0).abs() < 1e-10, "{f:?}");
    assert!(f.intercept.value.abs() < 1e-12 * b * 8e-5, "{f:?}");
    assert!(f.intercept.contains(0.0));
    assert!(f.lambda_dispersion.chi2 < 1e-12);
    assert!(f.lambda.low < b && b < f.lambda.high);
}

#[test]
fn the_slope_only_lambda_is_captures_over_distance() {
    // Counts 3 and 5 over distances 0.01 and 0.02 m: λ = 8/0.03.
    let p = [
        RatePoint {
            flux: 0.01 * 2.0,
            rate: 3.0 * 2.0,
            rate_per_capture: 2.0,
        },
        RatePoint {
            flux: 0.02 * 0.5,
            rate: 5.0 * 0.5,
            rate_per_capture: 0.5,
        },
        RatePoint {
            flux: 0.0,
            rate: 0.0,
            rate_per_capture: 1.0,
        },
    ];
    let f = fit_proportionality(&p).unwrap();
    assert!((f.lambda.value - 8.0 / 0.03).abs() < 1e-9, "{f:?}");
    assert!(fit_proportionality(&p[..2]).is_none());
}

#[test]
fn log_slopes_recover_a_power_law_and_zero() {
    // Exact counts k = D · 300 c^0.5 over distances that differ from run to run.
    let c = [0.005, 0.01, 0.02, 0.04, 0.005, 0.04];
    let d = [0.4, 0.3, 0.2, 0.1, 0.25, 0.05];
    let k: Vec<f64> = c
        .iter()
        .zip(&d)
        .map(|(c, d): (&f64, &f64)| d * 300.0 * c.powf(0.5))
        .collect();
    let s = log_slope(&c, &k, &d).unwrap();
    assert!((s.exponent.value - 0.5).abs() < 1e-10, "{s:?}");
    assert!(s.dispersion.chi2 < 1e-12, "{s:?}");
    assert_eq!(s.runs, 6);
    let flat: Vec<f64> = d.iter().map(|d| d * 300.0).collect();
    let s = log_slope(&c, &flat, &d).unwrap();
    assert!(
        s.exponent.value.abs() < 1e-10 && s.exponent.contains(0.0),
        "{s:?}"
    );
    // A run without a capture still counts; one with no distance does not.
    let mut some = flat.clone();
    some[1] = 0.0;
    assert_eq!(log_slope(&c, &some, &d).unwrap().runs, 6);
    let mut gone = d;
    gone[1] = 0.0;
    assert_eq!(log_slope(&c, &flat, &gone).unwrap().runs, 5);
    assert_eq!(
        log_slope(&[0.01, 0.01], &flat[..2], &d[..2]).unwrap_err(),
        "2 runs at 1 distinct values: a slope needs two values"
    );
    assert_eq!(
        log_slope(&c, &[0.0; 6], &d).unwrap_err(),
        "no capture in 6 runs: no λ to fit"
    );
    // Captures only at the smallest c: the likelihood grows without bound as p → −∞.
    assert_eq!(
        log_slope(&[0.01, 0.02], &[5.0, 0.0], &[1.0, 1.0]).unwrap_err(),
        "the Poisson fit has no finite maximum (the captures sit at one end of the values)"
    );
}

fn cell(c: &str, u: &str, lambda: Option<(f64, f64, f64)>) -> Cell {
    Cell {
        concentration_text: c.into(),
        velocity_text: u.into(),
        lambda: lambda.map(|(value, low, high)| Estimate {
            value,
            low,
            high,
            count: 3,
        }),
    }
}

fn p(value: f64, low: f64, high: f64) -> Parameter {
    Parameter {
        value,
        low,
        high,
        se: (high - low) / 3.92,
    }
}

fn fit(intercept: Parameter) -> ProportionalityFit {
    let d = Dispersion {
        chi2: 1.0,
        dof: 2,
        dispersion: 0.5,
        widening: 1.0,
    };
    ProportionalityFit {
        points: 4,
        intercept,
        slope: p(300.0, 250.0, 350.0),
        line_dispersion: d,
        lambda: p(300.0, 260.0, 340.0),
        lambda_dispersion: d,
    }
}

fn slope(value: f64, low: f64, high: f64) -> LogSlope {
    LogSlope {
        exponent: p(value, low, high),
        dispersion: Dispersion {
            chi2: 0.0,
            dof: 2,
            dispersion: 0.0,
            widening: 1.0,
        },
        runs: 4,
    }
}

#[test]
fn the_verdict_says_whether_the_law_holds_and_where_it_breaks() {
    let cells = [
        cell("1 %", "1 mm/s", Some((290.0, 200.0, 400.0))),
        cell("2 %", "1 mm/s", Some((310.0, 250.0, 380.0))),
    ];
    let v = verdict(
        "On the clean bed",
        &Ok(fit(p(1e-7, -2e-7, 4e-7))),
        &Ok(slope(0.02, -0.1, 0.14)),
        &Ok(slope(-0.05, -0.2, 0.1)),
        &cells,
    );
    assert_eq!(v.holds, Holds::Yes);
    assert_eq!(
        v.sentence,
        "On the clean bed, T = λ(σ) u c holds: the intercept is consistent with 0 and λ is independent of c and of u within the intervals (T against u c: slope 300 (250 to 350) 1/m, intercept 1.00e-7 (-2.00e-7 to 4.00e-7) 1/s; slope-only λ = 300 (260 to 340) 1/m; λ against c: log-log slope 0.0200 (-0.100 to 0.140); against u: -0.0500 (-0.200 to 0.100)). No cell's λ differs from the pooled λ beyond its own 95 % interval (2 cells)."
    );

    let cells = [
        cell("1 %", "1 mm/s", Some((290.0, 200.0, 400.0))),
        cell("4 %", "0.25 mm/s", Some((600.0, 450.0, 780.0))),
        cell("4 %", "2 mm/s", None),
    ];
    let v = verdict(
        "Over whole runs",
        &Ok(fit(p(2e-6, 1e-6, 3e-6))),
        &Ok(slope(0.3, 0.1, 0.5)),
        &Ok(slope(-0.05, -0.2, 0.1)),
        &cells,
    );
    assert_eq!(v.holds, Holds::No);
    assert_eq!(
        v.sentence,
        "Over whole runs, T = λ(σ) u c does not hold: the intercept of T against u c, 2.00e-6 (1.00e-6 to 3.00e-6) 1/s, excludes 0; λ grows with c (log-log slope 0.300 (0.100 to 0.500), excluding 0) (T against u c: slope 300 (250 to 350) 1/m, intercept 2.00e-6 (1.00e-6 to 3.00e-6) 1/s; slope-only λ = 300 (260 to 340) 1/m; λ against c: log-log slope 0.300 (0.100 to 0.500); against u: -0.0500 (-0.200 to 0.100)). It breaks at 1 of 2 cells, whose λ excludes the pooled 300 1/m: c = 4 %, u = 0.25 mm/s (λ = 600 (450 to 780) 1/m) (by chance alone about 0.1 of 2 would at 95 %)."
    );
    assert_eq!(v.deviations.len(), 1);

    let v = verdict(
        "Over whole runs",
        &Err("2 windows: too few".into()),
        &Ok(slope(0.3, 0.1, 0.5)),
        &Err("1 runs at 1 distinct values".into()),
        &cells,
    );
    assert_eq!(v.holds, Holds::Undecided);
    assert_eq!(
        v.sentence,
        "Over whole runs, whether T = λ(σ) u c holds cannot be judged: the fit of T against u c: 2 windows: too few; λ against u: 1 runs at 1 distinct values."
    );
}

fn sample() -> SampleInfo {
    SampleInfo {
        name: "s".into(),
        axis: Axis::X,
        length_m: 1e-3,
        cross_section_m2: 1e-6,
        voxel_size_m: 1e-5,
        porosity: 0.25,
        darcy_velocity_m_s: 2.5e-4,
        concentration: 0.01,
        pore_volume_time_s: 1.0,
        planned_pore_volumes: 3.0,
        clean_permeability_m2: 1e-12,
        plan_sha256: None,
    }
}

fn row(t: f64, exited: u64, retained: u64) -> IntervalRow {
    IntervalRow {
        time_s: t,
        pore_volumes: t,
        injected: 4,
        exited,
        retained,
        in_flight: 4 - exited - retained,
        permeability_m2: 1e-12,
        pressure_drop_pa: 1.0,
        painted_voxels: 0,
    }
}

#[test]
fn windows_count_captures_over_the_particles_own_travel() {
    // Four particles injected at the inlet at t = 0 (L = 1 mm, one pore volume per second):
    // two leave at the outlet at 1 s, one is caught half-way at 0.5 s, one at the outlet
    // face at 1.5 s.
    let l = 1e-3;
    let d = 1e-5;
    let ev = |fate| EventRow {
        id: 0,
        diameter: d,
        injected_s: 0.0,
        injected_position: Some([0.0, 5e-4, 5e-4]),
        fate,
    };
    let events = [
        ev(FateRecord::Exited {
            time: 1.0,
            position: [l, 5e-4, 5e-4],
        }),
        ev(FateRecord::Exited {
            time: 1.0,
            position: [l, 5e-4, 5e-4],
        }),
        ev(FateRecord::Retained {
            time: 0.5,
            position: [0.5 * l, 5e-4, 5e-4],
            mechanism: Mechanism::Straining,
        }),
        ev(FateRecord::Retained {
            time: 1.5,
            position: [l, 5e-4, 5e-4],
            mechanism: Mechanism::Bridging,
        }),
    ];
    let intervals = [
        row(0.5, 0, 1),
        row(1.0, 2, 1),
        row(1.5, 2, 2),
        row(2.0, 2, 2),
        row(2.5, 2, 2),
        row(3.0, 2, 2),
    ];
    let s = sample();
    let ws = entrapment_windows(&s, &events, &intervals, 2).unwrap();
    assert_eq!(ws.len(), 2);
    assert_eq!((ws[0].t_to_s, ws[1].t_to_s), (1.0, 2.0));
    assert_eq!((ws[0].captures, ws[1].captures), (1, 1));
    let v = std::f64::consts::PI / 6.0 * d.powi(3);
    let per = v / (s.bulk_volume() * 1.0);
    assert!((ws[0].rate_per_s - per).abs() < 1e-15 * per);
    // Travel in [0, 1]: L + L + L/2 + (2/3) L; in [1, 2]: (1/3) L.
    let d0 = l * (2.5 + 2.0 / 3.0);
    assert!(
        (ws[0].flux_m_s / (d0 * per) - 1.0).abs() < 1e-12,
        "{:?}",
        ws[0]
    );
    let lam = ws[0].lambda.value().unwrap().value;
    assert!((lam * d0 - 1.0).abs() < 1e-12, "{lam}");
    let r = run_entrapment(&s, &events, &intervals, 2, "1 %", "0.25 mm/s");
    assert_eq!(r.injected, r.exited + r.retained + r.in_flight);
    let pooled = r.lambda.value().unwrap();
    assert!((pooled.value * l * 3.5 - 2.0).abs() < 1e-12, "{pooled:?}");
    assert!((r.nominal_flux_m_s - 2.5e-6).abs() < 1e-18);

    // A record shorter than two pore volumes has no window.
    assert_eq!(
        entrapment_windows(&s, &events, &intervals[..1], 2).unwrap_err(),
        "no interval ends one pore volume before the end of the record (0.50 pore volumes) and before the sample clogged: inject at least two pore volumes"
    );
}
