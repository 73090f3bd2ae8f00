//! The constitutive study written out: the plot of T against u c with the fitted lines, λ of
//! every cell against c, the tables (constitutive.csv one row per run, windows.csv one per
//! window) and the report section (constitutive.md). Pure: text and charts in, the pipeline
//! writes them.

use super::charts::spans_decades;
use super::compare::{aligned_table, show};
use super::constitutive::{ConstitutiveStudy, Parameter, RunEntrapment};
use super::found::Found;
use super::lambda::Estimate;
use super::plots::{Chart, Corner, Mark, Series};
use std::fmt::Write;

/// The cells' labels in first-seen order.
fn distinct(values: impl Iterator<Item = String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for v in values {
        if !out.contains(&v) {
            out.push(v);
        }
    }
    out
}

/// T against ⟨u c⟩: every window (95 % counting bars), one series per concentration, the
/// fitted line and the slope-only line. Logarithmic axes when ⟨u c⟩ spans more than a decade.
pub fn rate_chart(s: &ConstitutiveStudy, title: &str) -> Result<Chart, String> {
    let windows = || s.runs.iter().flat_map(|r| &r.windows);
    if windows().next().is_none() {
        return Err("no run has a window".into());
    }
    let log = spans_decades(windows().map(|w| w.flux_m_s), 1.0);
    let mut series = Vec::new();
    for c in distinct(s.runs.iter().map(|r| r.concentration_text.clone())) {
        let ws: Vec<_> = s
            .runs
            .iter()
            .filter(|r| r.concentration_text == c)
            .flat_map(|r| &r.windows)
            .collect();
        let mut points = Series::new(
            format!("c = {c} (windows, 95 %)"),
            ws.iter().map(|w| (w.flux_m_s, w.rate_per_s)).collect(),
            Mark::Points,
        );
        points.y_range = ws
            .iter()
            .map(|w| (w.rate_low_per_s, w.rate_high_per_s))
            .collect();
        series.push(points);
    }
    if let Some(f) = s.fit.value() {
        let (lo, hi) = windows()
            .map(|w| w.flux_m_s)
            .filter(|x| *x > 0.0)
            .fold((f64::INFINITY, 0.0f64), |(l, h), x| (l.min(x), h.max(x)));
        let xs: Vec<f64> = (0..=40)
            .map(|i| {
                let t = i as f64 / 40.0;
                if log {
                    lo * (hi / lo).powf(t)
                } else {
                    hi * t
                }
            })
            .collect();
        series.push(Series::new(
            format!(
                "T = a + b u c: b = {:.0} 1/m, a = {:.2e} 1/s",
                f.slope.value, f.intercept.value
            ),
            xs.iter()
                .map(|&x| (x, f.intercept.value + f.slope.value * x))
                .collect(),
            Mark::Line,
        ));
        series.push(Series::new(
            format!("T = λ u c: λ = {:.0} 1/m", f.lambda.value),
            xs.iter().map(|&x| (x, f.lambda.value * x)).collect(),
            Mark::Line,
        ));
    }
    Ok(Chart {
        title: title.into(),
        x_label: "⟨u c⟩: particle volume flux over the sample, m/s".into(),
        y_label: "T = ∂σ/∂t, 1/s".into(),
        series,
        log_x: log,
        log_y: log,
        legend_at: Corner::UpperLeft,
    })
}

/// λ of every cell against c, one series per velocity, with the pooled λ.
pub fn lambda_chart(s: &ConstitutiveStudy, title: &str) -> Result<Chart, String> {
    let judged: Vec<&RunEntrapment> = s
        .runs
        .iter()
        .filter(|r| r.lambda.value().is_some())
        .collect();
    if judged.is_empty() {
        return Err("no run has a λ".into());
    }
    let mut series = Vec::new();
    for u in distinct(judged.iter().map(|r| r.velocity_text.clone())) {
        let rs: Vec<(&RunEntrapment, &Estimate)> = judged
            .iter()
            .filter(|r| r.velocity_text == u)
            .filter_map(|r| Some((*r, r.lambda.value()?)))
            .collect();
        let mut points = Series::new(
            format!("u = {u} (95 %)"),
            rs.iter()
                .map(|(r, l)| (100.0 * r.concentration, l.value))
                .collect(),
            Mark::LineAndPoints,
        );
        points.y_range = rs.iter().map(|(_, l)| (l.low, l.high)).collect();
        series.push(points);
    }
    if let Some(f) = s.fit.value() {
        let (lo, hi) = judged
            .iter()
            .map(|r| 100.0 * r.concentration)
            .fold((f64::INFINITY, 0.0f64), |(l, h), c| (l.min(c), h.max(c)));
        series.push(Series::new(
            format!("pooled λ = {:.0} 1/m", f.lambda.value),
            vec![(lo, f.lambda.value), (hi, f.lambda.value)],
            Mark::Line,
        ));
    }
    Ok(Chart {
        title: title.into(),
        x_label: "injected concentration c, % by volume".into(),
        y_label: "λ = T / ⟨u c⟩, 1/m".into(),
        series,
        log_x: spans_decades(judged.iter().map(|r| r.concentration), 0.5),
        log_y: false,
        legend_at: Corner::UpperRight,
    })
}

fn e(v: f64) -> String {
    format!("{v:e}")
}

fn est_cells(l: &Found<Estimate>) -> String {
    match l.value() {
        Some(l) => format!("{},{},{}", e(l.value), e(l.low), e(l.high)),
        None => ",,".into(),
    }
}

/// constitutive.csv: one row per run.
pub fn runs_csv(s: &ConstitutiveStudy) -> String {
    let mut out = String::from(
        "concentration,darcy_velocity_m_s,concentration_text,velocity_text,injected,exited,retained,in_flight,straining,bridging,deposition,windows,captures,lambda_per_m,lambda_low_per_m,lambda_high_per_m,nominal_flux_m_s,flux_over_nominal,sigma_end,deviates,wall_time_s\n",
    );
    let deviates = |r: &RunEntrapment| {
        s.verdict.deviations.iter().any(|d| {
            d.concentration_text == r.concentration_text && d.velocity_text == r.velocity_text
        })
    };
    for r in &s.runs {
        let [st, br, de] = r
            .mechanisms
            .map(|m| m.map(|v| v.to_string()))
            .unwrap_or_default();
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{st},{br},{de},{},{},{},{},{},{},{},{}",
            e(r.concentration),
            e(r.darcy_velocity_m_s),
            r.concentration_text,
            r.velocity_text,
            r.injected,
            r.exited,
            r.retained,
            r.in_flight,
            r.windows.len(),
            r.windows.iter().map(|w| w.captures).sum::<u64>(),
            est_cells(&r.lambda),
            e(r.nominal_flux_m_s),
            r.flux_over_nominal
                .value()
                .map(|v| e(*v))
                .unwrap_or_default(),
            e(r.sigma_end),
            deviates(r),
            r.wall_time_s.map(e).unwrap_or_default(),
        );
    }
    out
}

/// windows.csv: one row per window of every run.
pub fn windows_csv(s: &ConstitutiveStudy) -> String {
    let mut out = String::from(
        "concentration_text,velocity_text,pv_from,pv_to,captures,sigma,rate_per_s,rate_low_per_s,rate_high_per_s,flux_m_s,flux_least_m_s,flux_most_m_s,lambda_per_m,lambda_low_per_m,lambda_high_per_m\n",
    );
    for r in &s.runs {
        for w in &r.windows {
            let _ = writeln!(
                out,
                "{},{},{},{},{},{},{},{},{},{},{},{},{}",
                r.concentration_text,
                r.velocity_text,
                e(w.pv_from),
                e(w.pv_to),
                w.captures,
                e(w.sigma),
                e(w.rate_per_s),
                e(w.rate_low_per_s),
                e(w.rate_high_per_s),
                e(w.flux_m_s),
                e(w.flux_least_m_s),
                e(w.flux_most_m_s),
                est_cells(&w.lambda),
            );
        }
    }
    out
}

fn range(p: &Parameter) -> String {
    format!("{} ({} to {})", show(p.value), show(p.low), show(p.high))
}

/// constitutive.md: the report section. `plots` are the stems written under plots/, `skipped`
/// the charts left out with the reason.
pub fn markdown(s: &ConstitutiveStudy, plots: &[&str], skipped: &[(&str, String)]) -> String {
    let mut out = String::from("## Constitutive study: is T = λ(σ) u c?\n\n");
    let _ = writeln!(out, "{}\n", s.verdict.sentence);
    out += "T = ∂σ/∂t per window against the particles' own volume flux ⟨u c⟩ over the sample \
(captures and axial distance travelled, each particle at its own speed); weighted least squares \
with Poisson counting variances, intervals 95 %, widened by √ĉ (Student t) when the points \
scatter beyond counting noise.\n\n";
    let dispersion = |d: &super::constitutive::Dispersion| {
        if d.dof == 0 {
            "no degree of freedom".to_string()
        } else {
            format!(
                "ĉ = {:.2} on {} dof, ×{:.2}",
                d.dispersion, d.dof, d.widening
            )
        }
    };
    let header: Vec<String> = ["quantity", "value (95 %)", "scatter"]
        .map(String::from)
        .to_vec();
    let mut rows = Vec::new();
    match s.fit.value() {
        Some(f) => {
            rows.push(vec![
                "slope b of T = a + b ⟨u c⟩, 1/m".into(),
                range(&f.slope),
                dispersion(&f.line_dispersion),
            ]);
            rows.push(vec![
                "intercept a, 1/s".into(),
                range(&f.intercept),
                format!("{} windows", f.points),
            ]);
            rows.push(vec![
                "slope-only λ of T = λ ⟨u c⟩, 1/m".into(),
                range(&f.lambda),
                dispersion(&f.lambda_dispersion),
            ]);
        }
        None => rows.push(vec![
            "T against ⟨u c⟩".into(),
            format!("— ({})", s.fit.reason().unwrap_or_default()),
            String::new(),
        ]),
    }
    for (name, l) in [
        (
            "λ against c: log-log slope",
            &s.lambda_against_concentration,
        ),
        ("λ against u: log-log slope", &s.lambda_against_velocity),
    ] {
        rows.push(match l.value() {
            Some(l) => vec![
                name.into(),
                range(&l.exponent),
                format!("{}; {} runs", dispersion(&l.dispersion), l.runs),
            ],
            None => vec![
                name.into(),
                format!("— ({})", l.reason().unwrap_or_default()),
                String::new(),
            ],
        });
    }
    out += &aligned_table(&header, &rows);

    // λ of each cell: concentrations down, velocities across.
    let cs = distinct(s.runs.iter().map(|r| r.concentration_text.clone()));
    let us = distinct(s.runs.iter().map(|r| r.velocity_text.clone()));
    let mut header = vec!["λ, 1/m (95 %)".to_string()];
    header.extend(us.iter().map(|u| format!("u = {u}")));
    let rows: Vec<Vec<String>> = cs
        .iter()
        .map(|c| {
            let mut row = vec![format!("c = {c}")];
            for u in &us {
                let r = s
                    .runs
                    .iter()
                    .find(|r| &r.concentration_text == c && &r.velocity_text == u);
                row.push(match r.map(|r| &r.lambda) {
                    Some(Found::Value(l)) => {
                        let mark = if s
                            .verdict
                            .deviations
                            .iter()
                            .any(|d| &d.concentration_text == c && &d.velocity_text == u)
                        {
                            " **≠**"
                        } else {
                            ""
                        };
                        format!("{} ({}–{}){mark}", show(l.value), show(l.low), show(l.high))
                    }
                    Some(Found::Missing { reason, .. }) => format!("— ({reason})"),
                    None => "— (no run)".into(),
                });
            }
            row
        })
        .collect();
    out += "\n";
    out += &aligned_table(&header, &rows);
    out += "\n**≠**: the pooled λ lies outside the cell's interval.\n\n";

    let header: Vec<String> = [
        "c",
        "u",
        "injected",
        "exited",
        "retained",
        "in flight",
        "s / b / d",
        "windows",
        "captures",
        "⟨u c⟩ / u c0",
        "σ at the end",
        "wall time, s",
    ]
    .map(String::from)
    .to_vec();
    let rows: Vec<Vec<String>> = s
        .runs
        .iter()
        .map(|r| {
            vec![
                r.concentration_text.clone(),
                r.velocity_text.clone(),
                r.injected.to_string(),
                r.exited.to_string(),
                r.retained.to_string(),
                r.in_flight.to_string(),
                r.mechanisms
                    .map(|[a, b, c]| format!("{a} / {b} / {c}"))
                    .unwrap_or_else(|| "—".into()),
                r.windows.len().to_string(),
                r.windows
                    .iter()
                    .map(|w| w.captures)
                    .sum::<u64>()
                    .to_string(),
                r.flux_over_nominal
                    .value()
                    .map(|v| format!("{v:.3}"))
                    .unwrap_or_else(|| "—".into()),
                format!("{:.3e}", r.sigma_end),
                r.wall_time_s.map(show).unwrap_or_else(|| "—".into()),
            ]
        })
        .collect();
    out += &aligned_table(&header, &rows);
    out += "\nTables: constitutive.csv (one row per run), windows.csv (one per window). On \
logarithmic axes the plot leaves out the windows without a capture (T = 0); the fits include them.\n";
    for p in plots {
        let _ = writeln!(out, "\n![{p}](plots/{p}.svg)");
    }
    for (p, why) in skipped {
        let _ = writeln!(out, "\nNo plot {p}: {why}");
    }
    out
}
