//! The charts of a run, built from its [`Analysis`]: effluent, σ(x), λ(σ) with fits, k/k0 vs σ,
//! the rate check and the core-scale prediction. Each is (file stem, chart); a chart without
//! data is left out, and `skipped` says why.

use super::analysis::Analysis;
use super::plots::{Chart, Corner, Mark, Series};
use super::sample::SampleInfo;

/// Charts to draw and charts left out with the reason.
pub struct RunCharts {
    pub charts: Vec<(&'static str, Chart)>,
    pub skipped: Vec<(&'static str, String)>,
}

fn chart(
    title: &str,
    x: &str,
    y: &str,
    series: Vec<Series>,
    log_y: bool,
    legend_at: Corner,
) -> Chart {
    Chart {
        title: title.into(),
        x_label: x.into(),
        y_label: y.into(),
        series,
        log_x: false,
        log_y,
        legend_at,
    }
}

/// A logarithmic axis only pays when the positive values span more than `decades`.
pub(crate) fn spans_decades(values: impl Iterator<Item = f64>, decades: f64) -> bool {
    let (lo, hi) = values
        .filter(|v| *v > 0.0 && v.is_finite())
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    hi > 0.0 && (hi / lo).log10() > decades
}

/// All charts of a run.
pub fn run_charts(a: &Analysis, sample: &SampleInfo) -> RunCharts {
    let mut out = RunCharts {
        charts: Vec::new(),
        skipped: Vec::new(),
    };
    let f = &a.filtration;
    let mut add = |name: &'static str, c: Result<Chart, String>| match c {
        Ok(c) => out.charts.push((name, c)),
        Err(why) => out.skipped.push((name, why)),
    };

    // Effluent history against the DBF model of the sample.
    let measured: Vec<(f64, f64)> = a
        .effluent
        .iter()
        .filter_map(|b| Some((0.5 * (b.pv_from + b.pv_to), b.ratio?)))
        .collect();
    let mut series = vec![Series::new(
        "simulation (particle volume out/in per bin)",
        measured.clone(),
        Mark::LineAndPoints,
    )];
    if let Some(e) = f.lambda.effluent_per_m.value() {
        let plateau = (-e.value * sample.length_m).exp();
        let pv_end = a.effluent.last().map(|b| b.pv_to).unwrap_or(1.0);
        series.push(Series::new(
            format!("clean-bed plateau exp(−λL) = {plateau:.3}, λ from the effluent"),
            vec![(0.0, plateau), (pv_end, plateau)],
            Mark::Line,
        ));
    }
    if let (Some(m), Some(c)) = (&a.sample_model, f.lambda.closure.value()) {
        let dispersed = if c.peclet.is_finite() {
            format!(", Pe = {:.0}", c.peclet)
        } else {
            String::new()
        };
        series.push(Series::new(
            format!(
                "deep-bed filtration model (fitted λ(σ), particles at {:.2} u/φ{dispersed})",
                c.particle_speed_ratio
            ),
            m.effluent_history(),
            Mark::Line,
        ));
    }
    add(
        "effluent",
        if measured.is_empty() {
            Err("no particle injected".into())
        } else {
            Ok(chart(
                &format!("{}: effluent", sample.name),
                "pore volumes injected",
                "c_out / c_in",
                series,
                false,
                Corner::UpperLeft,
            ))
        },
    );

    // σ(x) with the profile fit.
    let mm = 1e3;
    let slices: Vec<(f64, f64)> = a
        .profile
        .iter()
        .filter(|s| s.sigma > 0.0)
        .map(|s| (0.5 * (s.x_from + s.x_to) * mm, s.sigma))
        .collect();
    let mut series = vec![Series::new(
        "retained (slices)",
        slices.clone(),
        Mark::Points,
    )];
    if let Some(p) = f.lambda.profile_per_m.value() {
        let total: f64 = a.profile.iter().map(|s| s.sigma).sum::<f64>() / a.profile.len() as f64;
        let (l, len) = (p.value, sample.length_m);
        // σ(x) = σ̄ L λ e^(−λx)/(1 − e^(−λL)): the maximum-likelihood profile with the run's mean σ̄.
        let norm = if (l * len).abs() < 1e-9 {
            1.0
        } else {
            l * len / (-(-l * len).exp_m1())
        };
        series.push(Series::new(
            format!("σ ∝ exp(−λx), λ = {:.0} 1/m (likelihood fit)", l),
            (0..=50)
                .map(|i| {
                    let x = len * i as f64 / 50.0;
                    (x * mm, total * norm * (-l * x).exp())
                })
                .collect(),
            Mark::Line,
        ));
    }
    add(
        "retention_profile",
        if slices.is_empty() {
            Err("no particle retained".into())
        } else {
            Ok(chart(
                &format!("{}: retention profile", sample.name),
                &format!("distance from the inlet along {}, mm", sample.axis),
                "σ (retained volume / bulk volume)",
                series,
                spans_decades(a.profile.iter().map(|s| s.sigma), 1.3),
                Corner::UpperRight,
            ))
        },
    );

    // λ(σ) windows with fits.
    let table = &f.lambda.lambda_of_sigma.table;
    let with_error_bars = |label: &str, ws: &[&super::windows::Window], mark| {
        let mut series = Series::new(
            label,
            ws.iter()
                .map(|w| (w.sigma, w.lambda_per_m.unwrap_or(f64::NAN)))
                .collect(),
            mark,
        );
        series.y_range = ws
            .iter()
            .map(|w| (w.low.unwrap_or(f64::NAN), w.high.unwrap_or(f64::NAN)))
            .collect();
        series
    };
    let used: Vec<_> = table.iter().filter(|w| w.used).collect();
    let unused: Vec<_> = table
        .iter()
        .filter(|w| !w.used && w.lambda_per_m.is_some())
        .collect();
    let mut series = Vec::new();
    if !used.is_empty() {
        series.push(with_error_bars(
            "windows of injected volume (95 %), fitted",
            &used,
            Mark::Points,
        ));
    }
    if !unused.is_empty() {
        series.push(with_error_bars(
            "windows not fitted: late or few decided particles (biased)",
            &unused,
            Mark::Points,
        ));
    }
    if let Some(fits) = f.lambda.lambda_of_sigma.fits.value() {
        let smax = table.iter().map(|w| w.sigma).fold(0.0, f64::max) * 1.1;
        let line = |g: &dyn Fn(f64) -> f64| -> Vec<(f64, f64)> {
            (0..=40)
                .map(|i| {
                    let s = smax * i as f64 / 40.0;
                    (s, g(s))
                })
                .collect()
        };
        let fl = &fits.filling;
        let tag = |name: &str| if fits.better == name { " (better)" } else { "" };
        // A falling line is both forms at once (ε = −1/σmax): one curve, both labels.
        let label = match fits.langmuir.value() {
            Some(l) => format!(
                "λ0(1+εσ) = λ0(1−σ/σmax): λ0 = {:.0}, ε = {:.3e}, σmax = {:.3e}{}",
                fl.lambda0,
                fl.epsilon,
                l.sigma_max,
                tag("langmuir")
            ),
            None => format!(
                "λ0(1+εσ): λ0 = {:.0}, ε = {:.3e}{}",
                fl.lambda0,
                fl.epsilon,
                tag("filling")
            ),
        };
        series.push(Series::new(
            label,
            line(&|s| fl.lambda0 * (1.0 + fl.epsilon * s)),
            Mark::Line,
        ));
        let c = fits.constant.lambda;
        series.push(Series::new(
            format!(
                "constant λ = {c:.0}{}",
                if fits.better == "constant" {
                    " (no trend)"
                } else {
                    ""
                }
            ),
            line(&|_| c),
            Mark::Line,
        ));
    }
    add(
        "lambda_of_sigma",
        if used.is_empty() && unused.is_empty() {
            Err("no window of injected volume has a decided particle".into())
        } else {
            Ok(chart(
                &format!("{}: λ(σ)", sample.name),
                "σ met by the window's particles (retained volume / bulk volume)",
                "λ, 1/m",
                series,
                false,
                Corner::UpperRight,
            ))
        },
    );

    // k/k0 against σ with β.
    let kp = &f.lambda.beta.table;
    let mut series = vec![Series::new(
        "flow re-solves (σ of the retained particles)",
        kp.iter().map(|p| (p.sigma, p.k_over_k0)).collect(),
        Mark::Points,
    )];
    if let Some(&beta) = f.lambda.beta.beta.value() {
        let smax = kp.iter().map(|p| p.sigma).fold(0.0, f64::max) * 1.1;
        series.push(Series::new(
            format!("k/k0 = 1/(1 + βσ), β = {beta:.1}"),
            (0..=40)
                .map(|i| {
                    let s = smax * i as f64 / 40.0;
                    (s, 1.0 / (1.0 + beta * s))
                })
                .collect(),
            Mark::Line,
        ));
    }
    add(
        "permeability",
        if kp.len() < 2 {
            Err("no flow re-solve after retention: only the clean bed".into())
        } else {
            Ok(chart(
                &format!("{}: permeability damage", sample.name),
                "σ (retained particle volume / bulk volume)",
                "k / k0",
                series,
                false,
                Corner::UpperRight,
            ))
        },
    );

    // Rate check, integrated: σ(t) measured against ∫ λ × particle flux dt.
    let measured: Vec<(f64, f64)> = std::iter::once((0.0, 0.0))
        .chain(a.rates.iter().map(|r| (r.pore_volumes, r.sigma)))
        .collect();
    let mut predicted = vec![(0.0, 0.0)];
    let (mut t0, mut acc) = (0.0, 0.0);
    for r in &a.rates {
        if let Some(p) = r.predicted_dsigma_dt {
            acc += p * (r.time_s - t0);
            predicted.push((r.pore_volumes, acc));
        }
        t0 = r.time_s;
    }
    add(
        "rate_check",
        if a.rates.is_empty() {
            Err("no interval".into())
        } else {
            Ok(chart(
                &format!("{}: rate of entrapment, integrated", sample.name),
                "pore volumes injected",
                "σ of the whole sample",
                vec![
                    Series::new(
                        "measured: retained particles / bulk volume",
                        measured,
                        Mark::LineAndPoints,
                    ),
                    Series::new(
                        "∫ λ u c dt: λ from the effluent, u c the particles' own flux",
                        predicted,
                        Mark::Line,
                    ),
                ],
                false,
                Corner::UpperLeft,
            ))
        },
    );

    // Core-scale prediction.
    match (&a.core, f.lambda.core_prediction.value()) {
        (Some(r), Some(p)) => {
            let effluent: Vec<(f64, f64)> = r.effluent_history();
            add(
                "core_effluent",
                Ok(chart(
                    &format!(
                        "core prediction: {:.3} m at u = {:.3e} m/s",
                        p.length_m, p.darcy_velocity_m_s
                    ),
                    "pore volumes injected",
                    "c_out / c0",
                    vec![Series::new(
                        "DBF solver, λ(σ) of the run",
                        effluent.clone(),
                        Mark::Line,
                    )],
                    spans_decades(effluent.iter().map(|p| p.1), 2.0),
                    Corner::LowerRight,
                )),
            );
            if p.final_impedance.value().is_some() {
                add(
                    "core_impedance",
                    Ok(chart(
                        &format!(
                            "core prediction: impedance, β = {:.1}",
                            p.beta.value().copied().unwrap_or(0.0)
                        ),
                        "pore volumes injected",
                        "J = ΔP / ΔP0",
                        vec![Series::new(
                            "DBF solver",
                            r.pore_volumes
                                .iter()
                                .copied()
                                .zip(r.impedance.iter().copied())
                                .collect(),
                            Mark::Line,
                        )],
                        false,
                        Corner::UpperLeft,
                    )),
                );
            } else {
                add("core_impedance", Err("no β from the run".into()));
            }
            add(
                "core_retention",
                Ok(chart(
                    &format!(
                        "core prediction: σ(x) after {} pore volumes",
                        p.pore_volumes
                    ),
                    "distance from the inlet, m",
                    "σ",
                    vec![Series::new(
                        "DBF solver",
                        r.x.iter().copied().zip(r.sigma.iter().copied()).collect(),
                        Mark::Line,
                    )],
                    false,
                    Corner::UpperRight,
                )),
            );
        }
        _ => add(
            "core_effluent",
            Err(f
                .lambda
                .core_prediction
                .reason()
                .unwrap_or("no prediction")
                .to_string()),
        ),
    }
    out
}
