//! The constitutive study (PHYSICS.md §1 and §6): whether the rate of entrapment of the
//! deep-bed filtration equations, T = ∂σ/∂t = λ(σ) u c (Herzig et al. 1970; the form
//! Mirabolghasemi et al. 2015 check against their pore-scale runs), is proportional to the
//! particle volume flux u c with a λ that depends on neither the concentration nor the velocity.
//!
//! Per run, in windows of time: T = ΔN v̄ / (V_b Δt) (1/s: ΔN net captures of the interval
//! table, v̄ the mean particle volume, V_b the bulk volume) against the sample average of the
//! flux, ⟨u c⟩ = v̄ Σ_i d_i / (V_b Δt) (m/s: d_i the axial distance particle i travelled in the
//! window, each at its own mean speed, `travel::travel_during`). Averaging ∂σ/∂t = λ u c over
//! the sample and the window gives exactly T = λ ⟨u c⟩ for a constant λ, so λ = ΔN / Σ d_i
//! (`path_length::lambda_per_distance`, the rate estimator of `rate_estimate`, window by window).
//! The nominal u c0 (Darcy velocity times injected concentration) is reported beside it: it
//! assumes the particles cross at u/φ and that c does not decay along the sample.
//!
//! Across runs: T against ⟨u c⟩ by weighted least squares (IRLS) with the counting variance of
//! each window, Var T = s E[T] (s = v̄/(V_b Δt), T per capture: a Poisson count), widened by
//! the quasi-Poisson over-dispersion ĉ = X²/dof with Student's t (`overdispersion::widen`); and
//! ln λ of each run against ln c and ln u, weighted by the Poisson variance of ln λ, widened the
//! same way. A log-log slope of 0 means λ does not depend on that variable.

use super::fit::weighted_line;
use super::found::Found;
use super::history::{mean_over, mean_particle_volume, sigma_history};
use super::lambda::{Estimate, Z95};
use super::overdispersion::widen;
use super::path_length::lambda_per_distance;
use super::poisson::poisson_interval;
use super::records::{EventRow, IntervalRow};
use super::sample::SampleInfo;
use super::travel::{transits, travel_during};
use serde::Serialize;

/// One window of one run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EntrapmentWindow {
    /// Window bounds, s and pore volumes injected.
    pub t_from_s: f64,
    pub t_to_s: f64,
    pub pv_from: f64,
    pub pv_to: f64,
    /// Net captures in the window (interval table).
    pub captures: u64,
    /// Mean bed retention σ over the window (retained volume / bulk volume).
    pub sigma: f64,
    /// T = ∂σ/∂t, 1/s, with the exact (Garwood) 95 % interval of the count.
    pub rate_per_s: f64,
    pub rate_low_per_s: f64,
    pub rate_high_per_s: f64,
    /// T per capture, s = v̄/(V_b Δt), 1/s (the variance of T is s E[T]).
    pub rate_per_capture: f64,
    /// ⟨u c⟩ over the sample, m/s: the middle of its bounds (particles still in flight at the
    /// end of the record travelled between nothing and the rest of the sample).
    pub flux_m_s: f64,
    pub flux_least_m_s: f64,
    pub flux_most_m_s: f64,
    /// λ = T/⟨u c⟩, 1/m, 95 % interval.
    pub lambda: Found<Estimate>,
}

/// What one run of the grid gives.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunEntrapment {
    /// The grid cell as written on the command line.
    pub concentration_text: String,
    pub velocity_text: String,
    /// Injected volume concentration c0 and Darcy velocity u, m/s (from the run's sample.json).
    pub concentration: f64,
    pub darcy_velocity_m_s: f64,
    /// u c0, m/s.
    pub nominal_flux_m_s: f64,
    /// Counts at the last interval: injected = exited + retained + in flight.
    pub injected: u64,
    pub exited: u64,
    pub retained: u64,
    pub in_flight: u64,
    pub windows: Vec<EntrapmentWindow>,
    /// λ of the run over all its windows: captures over the distance travelled, 1/m.
    pub lambda: Found<Estimate>,
    /// Mean ⟨u c⟩ over the windows over u c0.
    pub flux_over_nominal: Found<f64>,
    /// σ at the end of the last window.
    pub sigma_end: f64,
    /// Retained by straining, bridging, deposition (from the run's results.json; set by the
    /// caller, which reads it).
    pub mechanisms: Option<[u64; 3]>,
    /// Wall time of the run, s (results.json → timings_s.total; set by the caller).
    pub wall_time_s: Option<f64>,
}

/// The windows of a run: `windows` equal spans of [0, t_w], each end snapped to the last
/// interval at or before it, t_w the last interval at least one pore volume before the end of
/// the record (so that nearly every particle in flight during the windows has a known fate) and
/// before the sample clogged (the rule of `rate_estimate`). `Err` with the reason when the
/// record has no such interval.
pub fn entrapment_windows(
    sample: &SampleInfo,
    events: &[EventRow],
    intervals: &[IntervalRow],
    windows: usize,
) -> Result<Vec<EntrapmentWindow>, String> {
    let t_end = intervals.last().map_or(0.0, |r| r.time_s);
    let cut = t_end - sample.pore_volume_time_s;
    let usable: Vec<&IntervalRow> = intervals
        .iter()
        .take_while(|r| r.permeability_m2 > 0.0)
        .filter(|r| r.time_s <= cut)
        .collect();
    let Some(last) = usable.last() else {
        return Err(format!(
            "no interval ends one pore volume before the end of the record ({:.2} pore volumes) and before the sample clogged: inject at least two pore volumes",
            t_end / sample.pore_volume_time_s
        ));
    };
    let t_w = last.time_s;
    let n = windows.max(1);
    // Window ends: rows, snapped down, without repeats; the first window starts at (0, 0).
    let mut ends: Vec<&IntervalRow> = Vec::new();
    for k in 1..=n {
        let target = t_w * k as f64 / n as f64 * (1.0 + 1e-12);
        if let Some(r) = usable.iter().rev().find(|r| r.time_s <= target) {
            if ends.last().is_none_or(|e| e.time_s < r.time_s) {
                ends.push(r);
            }
        }
    }
    let v = mean_particle_volume(events);
    let vb = sample.bulk_volume();
    let history = sigma_history(intervals, sample, v);
    let travels = transits(events, sample, t_end);
    let (mut t0, mut n0) = (0.0, 0u64);
    let mut out = Vec::new();
    for r in ends {
        let dt = r.time_s - t0;
        let captures = r.retained.saturating_sub(n0);
        let (least, most) = travel_during(&travels, t0, r.time_s);
        let s = v / (vb * dt);
        let (k_low, k_high) = poisson_interval(captures);
        out.push(EntrapmentWindow {
            t_from_s: t0,
            t_to_s: r.time_s,
            pv_from: t0 / sample.pore_volume_time_s,
            pv_to: r.pore_volumes,
            captures,
            sigma: mean_over(&history, t0, r.time_s),
            rate_per_s: captures as f64 * s,
            rate_low_per_s: k_low * s,
            rate_high_per_s: k_high * s,
            rate_per_capture: s,
            flux_m_s: 0.5 * (least + most) * s,
            flux_least_m_s: least * s,
            flux_most_m_s: most * s,
            lambda: Found::from_option(lambda_per_distance(captures, least, most), || {
                "the particles travelled no distance in the window".into()
            }),
        });
        (t0, n0) = (r.time_s, r.retained);
    }
    Ok(out)
}

/// A run's windows and λ; `concentration_text` / `velocity_text` label its grid cell.
pub fn run_entrapment(
    sample: &SampleInfo,
    events: &[EventRow],
    intervals: &[IntervalRow],
    windows: usize,
    concentration_text: &str,
    velocity_text: &str,
) -> RunEntrapment {
    let last = intervals.last().copied();
    let count = |f: fn(&IntervalRow) -> u64| last.as_ref().map_or(0, f);
    let nominal = sample.darcy_velocity_m_s * sample.concentration;
    let (windows, lambda, flux_over_nominal) =
        match entrapment_windows(sample, events, intervals, windows) {
            Err(why) => (Vec::new(), Found::missing(why.clone()), Found::missing(why)),
            Ok(ws) => {
                let captures: u64 = ws.iter().map(|w| w.captures).sum();
                let per = |w: &EntrapmentWindow| 1.0 / w.rate_per_capture;
                let least: f64 = ws.iter().map(|w| w.flux_least_m_s * per(w)).sum();
                let most: f64 = ws.iter().map(|w| w.flux_most_m_s * per(w)).sum();
                let time: f64 = ws.iter().map(|w| w.t_to_s - w.t_from_s).sum();
                let mean_flux: f64 = ws
                    .iter()
                    .map(|w| w.flux_m_s * (w.t_to_s - w.t_from_s))
                    .sum::<f64>()
                    / time;
                let lambda = Found::from_option(lambda_per_distance(captures, least, most), || {
                    "the particles travelled no distance in the windows".into()
                });
                (ws, lambda, Found::Value(mean_flux / nominal))
            }
        };
    RunEntrapment {
        concentration_text: concentration_text.into(),
        velocity_text: velocity_text.into(),
        concentration: sample.concentration,
        darcy_velocity_m_s: sample.darcy_velocity_m_s,
        nominal_flux_m_s: nominal,
        injected: count(|r| r.injected),
        exited: count(|r| r.exited),
        retained: count(|r| r.retained),
        in_flight: count(|r| r.in_flight),
        sigma_end: windows.last().map_or(0.0, |w| {
            let history = sigma_history(intervals, sample, mean_particle_volume(events));
            mean_over(&history, w.t_to_s, w.t_to_s)
        }),
        windows,
        lambda,
        flux_over_nominal,
        mechanisms: None,
        wall_time_s: None,
    }
}

/// A fitted parameter with its 95 % interval (widened for over-dispersion) and standard error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Parameter {
    pub value: f64,
    pub low: f64,
    pub high: f64,
    /// Counting-noise standard error before widening.
    pub se: f64,
}

impl Parameter {
    /// Whether `v` lies inside the interval.
    pub fn contains(&self, v: f64) -> bool {
        self.low <= v && v <= self.high
    }
}

/// How the points scatter about a fit beyond counting noise.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Dispersion {
    /// Pearson X² of the points about the fit.
    pub chi2: f64,
    pub dof: usize,
    /// ĉ = X²/dof; above 1 the intervals were widened by (t95(dof)/1.96)√ĉ.
    pub dispersion: f64,
    pub widening: f64,
}

/// `value ± 1.96 se` widened for the X² `chi2` of `points` about a fit of `parameters`
/// parameters; without a degree of freedom left, the counting interval alone.
fn parameter(
    value: f64,
    se: f64,
    chi2: f64,
    points: usize,
    parameters: usize,
) -> (Parameter, Dispersion) {
    let counting = Estimate {
        value,
        low: value - Z95 * se,
        high: value + Z95 * se,
        count: points,
    };
    match widen(&counting, chi2, points, parameters) {
        Some((e, s)) => (
            Parameter {
                value,
                low: e.low,
                high: e.high,
                se,
            },
            Dispersion {
                chi2,
                dof: s.dof,
                dispersion: s.dispersion,
                widening: s.widening,
            },
        ),
        None => (
            Parameter {
                value,
                low: counting.low,
                high: counting.high,
                se,
            },
            Dispersion {
                chi2,
                dof: 0,
                dispersion: f64::NAN,
                widening: 1.0,
            },
        ),
    }
}

/// One point of the fit: a window's ⟨u c⟩ (m/s), T (1/s) and T per capture (1/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RatePoint {
    pub flux: f64,
    pub rate: f64,
    pub rate_per_capture: f64,
}

/// T = a + b ⟨u c⟩ and T = λ ⟨u c⟩ over all windows of all runs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ProportionalityFit {
    pub points: usize,
    /// a, 1/s.
    pub intercept: Parameter,
    /// b, 1/m.
    pub slope: Parameter,
    pub line_dispersion: Dispersion,
    /// The slope-only model: λ = Σ captures / Σ distance (its Poisson maximum likelihood),
    /// 1/m, exact (Garwood) interval widened by its own over-dispersion.
    pub lambda: Parameter,
    pub lambda_dispersion: Dispersion,
}

/// Variance of T at the model value `mean` (1/s): s·E[T], at least that of half a capture, so
/// that a window whose model rate is 0 still has a finite weight.
fn rate_variance(p: &RatePoint, mean: f64) -> f64 {
    p.rate_per_capture * mean.max(0.5 * p.rate_per_capture)
}

/// Fit T against ⟨u c⟩ (module doc). `None` for fewer than three points, no spread in ⟨u c⟩ or
/// no capture at all.
pub fn fit_proportionality(points: &[RatePoint]) -> Option<ProportionalityFit> {
    let n = points.len();
    let captures: f64 = points.iter().map(|p| p.rate / p.rate_per_capture).sum();
    let distance: f64 = points.iter().map(|p| p.flux / p.rate_per_capture).sum();
    if n < 3 || distance.is_nan() || distance <= 0.0 {
        return None;
    }
    // Slope only: λ = Σk/ΣD, exact Poisson limits of Σk over ΣD.
    let lambda0 = captures / distance;
    let (k_low, k_high) = poisson_interval(captures.round() as u64);
    let chi2_0: f64 = points
        .iter()
        .map(|p| (p.rate - lambda0 * p.flux).powi(2) / rate_variance(p, lambda0 * p.flux))
        .sum();
    let counting = Estimate {
        value: lambda0,
        low: k_low / distance,
        high: k_high / distance,
        count: captures.round() as usize,
    };
    let (lambda, lambda_dispersion) = match widen(&counting, chi2_0, n, 1) {
        Some((e, s)) => (
            Parameter {
                value: lambda0,
                low: e.low,
                high: e.high,
                se: lambda0 / captures.max(1.0).sqrt(),
            },
            Dispersion {
                chi2: chi2_0,
                dof: s.dof,
                dispersion: s.dispersion,
                widening: s.widening,
            },
        ),
        None => return None,
    };
    // The line, by iteratively reweighted least squares from the slope-only model.
    let x: Vec<f64> = points.iter().map(|p| p.flux).collect();
    let y: Vec<f64> = points.iter().map(|p| p.rate).collect();
    let (mut a, mut b) = (0.0, lambda0);
    let x_scale = x.iter().sum::<f64>() / n as f64;
    let mut line = None;
    for _ in 0..50 {
        let w: Vec<f64> = points
            .iter()
            .map(|p| 1.0 / rate_variance(p, a + b * p.flux))
            .collect();
        let l = weighted_line(&x, &y, &w)?;
        let scale = 1e-12 * (a.abs() + (b * x_scale).abs()).max(f64::MIN_POSITIVE);
        let done = (l.intercept - a).abs() <= scale && ((l.slope - b) * x_scale).abs() <= scale;
        (a, b) = (l.intercept, l.slope);
        line = Some(l);
        if done {
            break;
        }
    }
    let line = line?;
    let (intercept, line_dispersion) =
        parameter(line.intercept, line.var_intercept.sqrt(), line.chi2, n, 2);
    let (slope, _) = parameter(line.slope, line.var_slope.sqrt(), line.chi2, n, 2);
    Some(ProportionalityFit {
        points: n,
        intercept,
        slope,
        line_dispersion,
        lambda,
        lambda_dispersion,
    })
}

/// ln λ = a + p ln x over the runs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LogSlope {
    /// The exponent p of λ ∝ x^p (0: λ independent of x).
    pub exponent: Parameter,
    pub dispersion: Dispersion,
    /// Runs fitted (those with at least one capture).
    pub runs: usize,
}

/// The log-log slope of the runs' λ against `x` (c or u, any positive unit). Each ln λ weighs by
/// its counting variance, ((ln high − ln low)/(2·1.96))² from the run's interval; runs without a
/// capture (no finite ln λ) are left out. `Err` with the reason when fewer than two runs or
/// fewer than two distinct x remain.
pub fn log_slope(x: &[f64], lambda: &[Option<Estimate>]) -> Result<LogSlope, String> {
    let pts: Vec<(f64, f64, f64)> = x
        .iter()
        .zip(lambda)
        .filter_map(|(&x, l)| {
            let l = l.as_ref()?;
            (x > 0.0 && l.value > 0.0 && l.low > 0.0 && l.high > l.low).then(|| {
                let se = (l.high.ln() - l.low.ln()) / (2.0 * Z95);
                (x.ln(), l.value.ln(), 1.0 / (se * se))
            })
        })
        .collect();
    let lx: Vec<f64> = pts.iter().map(|p| p.0).collect();
    let ly: Vec<f64> = pts.iter().map(|p| p.1).collect();
    let w: Vec<f64> = pts.iter().map(|p| p.2).collect();
    let distinct = {
        let mut v = lx.clone();
        v.sort_by(f64::total_cmp);
        v.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        v.len()
    };
    if pts.len() < 2 || distinct < 2 {
        return Err(format!(
            "{} runs with a capture at {distinct} distinct values: a slope needs two values with captures",
            pts.len()
        ));
    }
    let line = weighted_line(&lx, &ly, &w).ok_or("no spread to fit a slope")?;
    let (exponent, dispersion) =
        parameter(line.slope, line.var_slope.sqrt(), line.chi2, pts.len(), 2);
    Ok(LogSlope {
        exponent,
        dispersion,
        runs: pts.len(),
    })
}

/// A cell whose λ differs from the pooled λ beyond the cell's own 95 % interval.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Deviation {
    pub concentration_text: String,
    pub velocity_text: String,
    pub lambda: Estimate,
}

/// Cells (runs) whose counting interval excludes `pooled`.
pub fn deviations(runs: &[RunEntrapment], pooled: f64) -> Vec<Deviation> {
    runs.iter()
        .filter_map(|r| {
            let l = *r.lambda.value()?;
            (pooled < l.low || pooled > l.high).then(|| Deviation {
                concentration_text: r.concentration_text.clone(),
                velocity_text: r.velocity_text.clone(),
                lambda: l,
            })
        })
        .collect()
}

/// Whether T = λ(σ) u c holds on the grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Holds {
    /// Intercept and both log-log slopes consistent with 0.
    Yes,
    /// One of them excludes 0.
    No,
    /// A fit is missing.
    Undecided,
}

/// The study's conclusion.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verdict {
    pub holds: Holds,
    pub sentence: String,
    pub deviations: Vec<Deviation>,
}

fn interval(p: &Parameter, unit: &str) -> String {
    format!("{} ({} to {}){unit}", sig(p.value), sig(p.low), sig(p.high))
}

/// Three significant digits.
fn sig(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if (1e-2..1e5).contains(&a) {
        let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.2e}")
    }
}

/// The verdict from the fits (each `Err` with why it is missing).
pub fn verdict(
    fit: &Result<ProportionalityFit, String>,
    with_c: &Result<LogSlope, String>,
    with_u: &Result<LogSlope, String>,
    runs: &[RunEntrapment],
) -> Verdict {
    let (fit, with_c, with_u) = match (fit, with_c, with_u) {
        (Ok(f), Ok(c), Ok(u)) => (f, c, u),
        _ => {
            let why: Vec<String> = [
                ("the fit of T against u c", fit.as_ref().err()),
                ("λ against c", with_c.as_ref().err()),
                ("λ against u", with_u.as_ref().err()),
            ]
            .iter()
            .filter_map(|(name, e)| e.map(|e| format!("{name}: {e}")))
            .collect();
            return Verdict {
                holds: Holds::Undecided,
                sentence: format!(
                    "Whether T = λ(σ) u c holds cannot be judged on this grid: {}.",
                    why.join("; ")
                ),
                deviations: Vec::new(),
            };
        }
    };
    let mut broken = Vec::new();
    if !fit.intercept.contains(0.0) {
        broken.push(format!(
            "the intercept of T against u c, {}, excludes 0",
            interval(&fit.intercept, " 1/s")
        ));
    }
    for (name, s) in [("c", with_c), ("u", with_u)] {
        if !s.exponent.contains(0.0) {
            let way = if s.exponent.value > 0.0 {
                "grows"
            } else {
                "falls"
            };
            broken.push(format!(
                "λ {way} with {name} (log-log slope {}, excluding 0)",
                interval(&s.exponent, "")
            ));
        }
    }
    let deviations = deviations(runs, fit.lambda.value);
    let judged = runs.iter().filter(|r| r.lambda.value().is_some()).count();
    let cells = if deviations.is_empty() {
        format!(
            "No cell of the grid has a λ that differs from the pooled λ beyond its own 95 % interval ({judged} cells)."
        )
    } else {
        let list: Vec<String> = deviations
            .iter()
            .map(|d| {
                format!(
                    "c = {}, u = {} (λ = {} ({} to {}) 1/m)",
                    d.concentration_text,
                    d.velocity_text,
                    sig(d.lambda.value),
                    sig(d.lambda.low),
                    sig(d.lambda.high)
                )
            })
            .collect();
        format!(
            "It breaks at {} of {judged} cells, whose λ excludes the pooled {} 1/m: {} (by chance alone about {:.1} of {judged} would at 95 %).",
            deviations.len(),
            sig(fit.lambda.value),
            list.join("; "),
            0.05 * judged as f64
        )
    };
    let fits = format!(
        "T against u c: slope {}, intercept {}; slope-only λ = {}; λ against c: log-log slope {}; against u: {}",
        interval(&fit.slope, " 1/m"),
        interval(&fit.intercept, " 1/s"),
        interval(&fit.lambda, " 1/m"),
        interval(&with_c.exponent, ""),
        interval(&with_u.exponent, "")
    );
    let (holds, sentence) = if broken.is_empty() {
        (
            Holds::Yes,
            format!(
                "T = λ(σ) u c holds on this grid: the intercept is consistent with 0 and λ is independent of c and of u within the intervals ({fits}). {cells}"
            ),
        )
    } else {
        (
            Holds::No,
            format!(
                "T = λ(σ) u c does not hold on this grid: {} ({fits}). {cells}",
                broken.join("; ")
            ),
        )
    };
    Verdict {
        holds,
        sentence,
        deviations,
    }
}

/// The whole study: the runs, the fits and the verdict (constitutive.json).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ConstitutiveStudy {
    pub runs: Vec<RunEntrapment>,
    /// T against ⟨u c⟩ over every window of every run.
    pub fit: Found<ProportionalityFit>,
    /// ln λ against ln c and ln u over the runs.
    pub lambda_against_concentration: Found<LogSlope>,
    pub lambda_against_velocity: Found<LogSlope>,
    pub verdict: Verdict,
}

/// Fit the runs and judge them.
pub fn study(runs: Vec<RunEntrapment>) -> ConstitutiveStudy {
    let points: Vec<RatePoint> = runs
        .iter()
        .flat_map(|r| &r.windows)
        .map(|w| RatePoint {
            flux: w.flux_m_s,
            rate: w.rate_per_s,
            rate_per_capture: w.rate_per_capture,
        })
        .collect();
    let fit = fit_proportionality(&points).ok_or_else(|| {
        format!(
            "{} windows over the runs: the fit needs at least three with a spread of u c and a distance travelled",
            points.len()
        )
    });
    let lambdas: Vec<Option<Estimate>> = runs.iter().map(|r| r.lambda.value().copied()).collect();
    let c: Vec<f64> = runs.iter().map(|r| r.concentration).collect();
    let u: Vec<f64> = runs.iter().map(|r| r.darcy_velocity_m_s).collect();
    let with_c = log_slope(&c, &lambdas);
    let with_u = log_slope(&u, &lambdas);
    let verdict = verdict(&fit, &with_c, &with_u, &runs);
    let found = |r: Result<LogSlope, String>| match r {
        Ok(v) => Found::Value(v),
        Err(why) => Found::missing(why),
    };
    ConstitutiveStudy {
        fit: match fit {
            Ok(f) => Found::Value(f),
            Err(why) => Found::missing(why),
        },
        lambda_against_concentration: found(with_c),
        lambda_against_velocity: found(with_u),
        verdict,
        runs,
    }
}

#[cfg(test)]
#[path = "constitutive_tests.rs"]
mod tests;
