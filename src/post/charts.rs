//! The charts of a run, built from its [`Analysis`]: effluent, σ(x), λ(σ) with fits, k/k0 vs σ,
//! the rate check and the core-scale prediction. Each is (file stem, chart); a chart without
//! data is left out, and `skipped` says why.

use super::analysis::Analysis;
use super::plots::{Chart, Mark, Series};
use super::sample::SampleInfo;

/// Charts to draw and charts left out with the reason.
pub struct RunCharts {
    pub charts: Vec<(&'static str, Chart)>,
    pub skipped: Vec<(&'static str, String)>,
}

fn chart(title: &str, x: &str, y: &str, series: Vec<Series>, log_y: bool) -> Chart {
    Chart {
        title: title.into(),
        x_label: x.into(),
        y_label: y.into(),
        series,
        log_y,
    }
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
    if let Some(m) = &a.sample_model {
        series.push(Series::new(
            "deep-bed filtration model, fitted λ(σ)",
            m.pore_volumes
                .iter()
                .copied()
                .zip(m.effluent_ratio.iter().copied())
                .collect(),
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
    let mut series = vec![Series::new("retained (slices)", slices.clone(), Mark::Points)];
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
                true,
            ))
        },
    );

    // λ(σ) windows with fits.
    let table = &f.lambda.lambda_of_sigma.table;
    let used: Vec<_> = table.iter().filter(|w| w.lambda_per_m.is_some()).collect();
    let mut windows = Series::new(
        "windows of injected volume (95 %)",
        used.iter()
            .map(|w| (w.sigma, w.lambda_per_m.unwrap_or(f64::NAN)))
            .collect(),
        Mark::Points,
    );
    windows.y_range = used
        .iter()
        .map(|w| (w.low.unwrap_or(f64::NAN), w.high.unwrap_or(f64::NAN)))
        .collect();
    let mut series = vec![windows];
    if let Some(fits) = f.lambda.lambda_of_sigma.fits.value() {
        let smax = used.iter().map(|w| w.sigma).fold(0.0, f64::max) * 1.1;
        let line = |g: &dyn Fn(f64) -> f64| -> Vec<(f64, f64)> {
            (0..=40)
                .map(|i| {
                    let s = smax * i as f64 / 40.0;
                    (s, g(s))
                })
                .collect()
        };
        let fl = &fits.filling;
        series.push(Series::new(
            format!(
                "λ0(1+εσ): λ0 = {:.0}, ε = {:.3e}{}",
                fl.lambda0,
                fl.epsilon,
                if fits.better == "filling" { " (better)" } else { "" }
            ),
            line(&|s| fl.lambda0 * (1.0 + fl.epsilon * s)),
            Mark::Line,
        ));
        if let Some(l) = fits.langmuir.value() {
            series.push(Series::new(
                format!(
                    "Langmuir: λ0 = {:.0}, σmax = {:.3e}{}",
                    l.lambda0,
                    l.sigma_max,
                    if fits.better == "langmuir" { " (better)" } else { "" }
                ),
                line(&|s| l.lambda0 * (1.0 - s / l.sigma_max)),
                Mark::Line,
            ));
        }
        let c = fits.constant.lambda;
        series.push(Series::new(
            format!(
                "constant λ = {c:.0}{}",
                if fits.better == "constant" { " (no trend)" } else { "" }
            ),
            line(&|_| c),
            Mark::Line,
        ));
    }
    add(
        "lambda_of_sigma",
        if used.is_empty() {
            Err("no window of injected volume has enough decided particles".into())
        } else {
            Ok(chart(
                &format!("{}: λ(σ)", sample.name),
                "σ met by the window's particles (retained volume / bulk volume)",
                "λ, 1/m",
                series,
                false,
            ))
        },
    );

    // k/k0 against σ with β.
    let kp = &f.lambda.beta.table;
    let mut series = vec![Series::new(
        "flow re-solves (σ of painted voxels)",
        kp.iter().map(|p| (p.sigma_painted, p.k_over_k0)).collect(),
        Mark::Points,
    )];
    if let Some(&beta) = f.lambda.beta.beta.value() {
        let smax = kp.iter().map(|p| p.sigma_painted).fold(0.0, f64::max) * 1.1;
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
                "σ (painted particle voxels / bulk volume)",
                "k / k0",
                series,
                false,
            ))
        },
    );

    // Rate check.
    let measured: Vec<(f64, f64)> = a
        .rates
        .iter()
        .map(|r| (r.pore_volumes, r.measured_dsigma_dt))
        .collect();
    let predicted: Vec<(f64, f64)> = a
        .rates
        .iter()
        .filter_map(|r| Some((r.pore_volumes, r.predicted_dsigma_dt?)))
        .collect();
    add(
        "rate_check",
        if measured.is_empty() {
            Err("no interval".into())
        } else {
            Ok(chart(
                &format!("{}: rate of entrapment", sample.name),
                "pore volumes injected",
                "dσ/dt, 1/s",
                vec![
                    Series::new("measured (whole sample)", measured, Mark::LineAndPoints),
                    Series::new("λ u c̄ (λ from the effluent)", predicted, Mark::Line),
                ],
                false,
            ))
        },
    );

    // Core-scale prediction.
    match (&a.core, f.lambda.core_prediction.value()) {
        (Some(r), Some(p)) => {
            let effluent: Vec<(f64, f64)> = r
                .pore_volumes
                .iter()
                .copied()
                .zip(r.effluent_ratio.iter().copied())
                .collect();
            let tiny = effluent.iter().all(|p| p.1 < 1e-3);
            add(
                "core_effluent",
                Ok(chart(
                    &format!(
                        "core prediction: {:.3} m at u = {:.3e} m/s",
                        p.length_m, p.darcy_velocity_m_s
                    ),
                    "pore volumes injected",
                    "c_out / c0",
                    vec![Series::new("DBF solver, fitted λ(σ)", effluent, Mark::Line)],
                    tiny,
                )),
            );
            if p.final_impedance.value().is_some() {
                add(
                    "core_impedance",
                    Ok(chart(
                        &format!("core prediction: impedance, β = {:.1}", p.beta.value().copied().unwrap_or(0.0)),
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
                    )),
                );
            } else {
                add("core_impedance", Err("no β from the run".into()));
            }
            add(
                "core_retention",
                Ok(chart(
                    &format!("core prediction: σ(x) after {} pore volumes", p.pore_volumes),
                    "distance from the inlet, m",
                    "σ",
                    vec![Series::new(
                        "DBF solver",
                        r.x.iter().copied().zip(r.sigma.iter().copied()).collect(),
                        Mark::Line,
                    )],
                    false,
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
