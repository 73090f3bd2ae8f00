//! The constitutive study written out: the plot of T against u c with the fitted lines, λ of
//! every cell against c, the tables (constitutive.csv one row per run, windows.csv one per
//! window) and the report section (constitutive.md). Pure: text and charts in, the pipeline
//! writes them.

use super::charts::spans_decades;
use super::compare::{aligned_table, show};
use super::constitutive::{Dispersion, Parameter, RunEntrapment};
use super::constitutive_verdict::{sig, ConstitutiveStudy, Judgement};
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
    if let Some(f) = s.whole_runs.fit.value() {
        series.push(Series::new(
            format!(
                "all windows: T = a + b u c, b = {:.0} 1/m, a = {:.2e} 1/s",
                f.slope.value, f.intercept.value
            ),
            xs.iter()
                .map(|&x| (x, f.intercept.value + f.slope.value * x))
                .collect(),
            Mark::Line,
        ));
        series.push(Series::new(
            format!("all windows: T = λ u c, λ = {:.0} 1/m", f.lambda.value),
            xs.iter().map(|&x| (x, f.lambda.value * x)).collect(),
            Mark::Line,
        ));
    }
    if let Some(f) = s.clean_bed.fit.value() {
        series.push(Series::new(
            format!("first windows: T = λ u c, λ = {:.0} 1/m", f.lambda.value),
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
        // on log axes the data climb from lower left to upper right; T = 0 is not drawn
        legend_at: if log {
            Corner::LowerRight
        } else {
            Corner::UpperLeft
        },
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
    let (lo, hi) = judged
        .iter()
        .map(|r| 100.0 * r.concentration)
        .fold((f64::INFINITY, 0.0f64), |(l, h), c| (l.min(c), h.max(c)));
    for (name, j) in [
        ("all windows", &s.whole_runs),
        ("first windows", &s.clean_bed),
    ] {
        if let Some(f) = j.fit.value() {
            series.push(Series::new(
                format!("pooled λ, {name} = {:.0} 1/m", f.lambda.value),
                vec![(lo, f.lambda.value), (hi, f.lambda.value)],
                Mark::Line,
            ));
        }
    }
    Ok(Chart {
        title: title.into(),
        x_label: "injected concentration c, % by volume".into(),
        y_label: "λ = T / ⟨u c⟩ over each run's windows, 1/m".into(),
        series,
        log_x: spans_decades(judged.iter().map(|r| r.concentration), 0.5),
        log_y: false,
        // λ rises with c when it changes at all: the upper left is free
        legend_at: Corner::UpperLeft,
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
        "concentration,darcy_velocity_m_s,concentration_text,velocity_text,injected,exited,retained,in_flight,straining,bridging,deposition,windows,captures,lambda_per_m,lambda_low_per_m,lambda_high_per_m,first_window_lambda_per_m,first_window_lambda_low_per_m,first_window_lambda_high_per_m,nominal_flux_m_s,flux_over_nominal,sigma_end,deviates_whole_run,deviates_clean_bed,wall_time_s\n",
    );
    let deviates = |j: &Judgement, r: &RunEntrapment| {
        j.verdict.deviations.iter().any(|d| {
            d.concentration_text == r.concentration_text && d.velocity_text == r.velocity_text
        })
    };
    for (i, r) in s.runs.iter().enumerate() {
        let first = Found::from_option(s.clean_bed.cells[i].lambda, String::new);
        let [st, br, de] = r
            .mechanisms
            .map(|m| m.map(|v| v.to_string()))
            .unwrap_or_default();
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{st},{br},{de},{},{},{},{},{},{},{},{},{},{}",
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
            est_cells(&first),
            e(r.nominal_flux_m_s),
            r.flux_over_nominal
                .value()
                .map(|v| e(*v))
                .unwrap_or_default(),
            e(r.sigma_end),
            deviates(&s.whole_runs, r),
            deviates(&s.clean_bed, r),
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
    format!("{} ({} to {})", sig(p.value), sig(p.low), sig(p.high))
}

fn dispersion(d: &Dispersion) -> String {
    if d.dof == 0 {
        "no degree of freedom".to_string()
    } else {
        format!(
            "ĉ = {:.2} on {} dof, ×{:.2}",
            d.dispersion, d.dof, d.widening
        )
    }
}

/// constitutive.md: the report section. `plots` are the stems written under plots/, `skipped`
/// the charts left out with the reason.
pub fn markdown(s: &ConstitutiveStudy, plots: &[&str], skipped: &[(&str, String)]) -> String {
    let mut out = String::from("## Constitutive study: is T = λ(σ) u c?\n\n");
    let _ = writeln!(out, "{}\n", s.verdict.sentence);
    out += "T = ∂σ/∂t per window against the particles' own volume flux ⟨u c⟩ over the sample \
(captures and axial distance travelled, each particle at its own speed); weighted least squares \
with Poisson counting variances; λ ∝ c^p and λ ∝ u^q by Poisson regression of each run's \
captures over its distance travelled; intervals 95 %, widened by √ĉ (Student t) when the points \
scatter beyond counting noise. The clean bed is each run's first window (σ near 0 in every \
cell, so the cells are compared at matched σ); the whole runs compare them at the different σ \
they reach.\n\n";
    let header: Vec<String> = [
        "quantity",
        "clean bed: first windows",
        "whole runs: all windows",
    ]
    .map(String::from)
    .to_vec();
    let judgements = [&s.clean_bed, &s.whole_runs];
    let row = |name: &str, cell: &dyn Fn(&Judgement) -> String| {
        let mut r = vec![name.to_string()];
        r.extend(judgements.iter().map(|j| cell(j)));
        r
    };
    let fit_cell =
        |j: &Judgement, get: &dyn Fn(&super::constitutive::ProportionalityFit) -> String| match j
            .fit
            .value()
        {
            Some(f) => get(f),
            None => format!("— ({})", j.fit.reason().unwrap_or_default()),
        };
    let slope_cell = |l: &Found<super::constitutive::LogSlope>| match l.value() {
        Some(l) => format!(
            "{}; {}, {} runs",
            range(&l.exponent),
            dispersion(&l.dispersion),
            l.runs
        ),
        None => format!("— ({})", l.reason().unwrap_or_default()),
    };
    let rows = vec![
        row("σ up to (window mean)", &|j| {
            format!("{:.3e}", j.sigma_max)
        }),
        row("slope b of T = a + b ⟨u c⟩, 1/m", &|j| {
            fit_cell(j, &|f| {
                format!("{}; {}", range(&f.slope), dispersion(&f.line_dispersion))
            })
        }),
        row("intercept a, 1/s", &|j| {
            fit_cell(j, &|f| {
                format!("{}; {} windows", range(&f.intercept), f.points)
            })
        }),
        row("slope-only λ of T = λ ⟨u c⟩, 1/m", &|j| {
            fit_cell(j, &|f| {
                format!("{}; {}", range(&f.lambda), dispersion(&f.lambda_dispersion))
            })
        }),
        row("λ ∝ c^p: p", &|j| {
            slope_cell(&j.lambda_against_concentration)
        }),
        row("λ ∝ u^q: q", &|j| slope_cell(&j.lambda_against_velocity)),
        row("verdict", &|j| {
            format!("{:?}", j.verdict.holds).to_lowercase()
        }),
    ];
    out += &aligned_table(&header, &rows);

    // λ of each cell: concentrations down, velocities across, once per judgement.
    let cs = distinct(s.runs.iter().map(|r| r.concentration_text.clone()));
    let us = distinct(s.runs.iter().map(|r| r.velocity_text.clone()));
    for (title, j) in [
        ("clean bed (first window)", &s.clean_bed),
        ("whole runs", &s.whole_runs),
    ] {
        let mut header = vec![format!("λ, 1/m (95 %), {title}")];
        header.extend(us.iter().map(|u| format!("u = {u}")));
        let rows: Vec<Vec<String>> = cs
            .iter()
            .map(|c| {
                let mut row = vec![format!("c = {c}")];
                for u in &us {
                    let cell = j
                        .cells
                        .iter()
                        .find(|x| &x.concentration_text == c && &x.velocity_text == u);
                    row.push(match cell {
                        Some(x) => match x.lambda {
                            Some(l) => {
                                let mark =
                                    if j.verdict.deviations.iter().any(|d| {
                                        &d.concentration_text == c && &d.velocity_text == u
                                    }) {
                                        " **≠**"
                                    } else {
                                        ""
                                    };
                                format!("{} ({}–{}){mark}", sig(l.value), sig(l.low), sig(l.high))
                            }
                            None => "— (no window)".into(),
                        },
                        None => "— (no run)".into(),
                    });
                }
                row
            })
            .collect();
        out += "\n";
        out += &aligned_table(&header, &rows);
    }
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
