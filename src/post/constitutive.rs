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
//! λ of the runs against c and u as power laws λ ∝ x^p, a Poisson regression of their captures
//! over their distances, widened the same way. A log-log slope p of 0 means λ does not depend
//! on that variable. Since the law allows λ to change with σ, and runs at a higher c reach a
//! higher σ in the same pore volumes, `constitutive_verdict` judges the grid twice: on the
//! clean bed (each run's first window) and over whole runs.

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
                let time: f64 = ws.iter().map(|w| w.t_to_s - w.t_from_s).sum();
                let mean_flux: f64 = ws
                    .iter()
                    .map(|w| w.flux_m_s * (w.t_to_s - w.t_from_s))
                    .sum::<f64>()
                    / time;
                let (pooled, _, _) = pooled_lambda(&ws.iter().collect::<Vec<_>>());
                let lambda = Found::from_option(pooled, || {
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

/// λ ∝ x^p over the runs, fitted to their counts.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LogSlope {
    /// The exponent p of λ ∝ x^p (0: λ independent of x).
    pub exponent: Parameter,
    pub dispersion: Dispersion,
    /// Runs fitted (those whose particles travelled a distance).
    pub runs: usize,
}

/// The log-log slope of λ against `x` (c or u, any positive unit): the Poisson regression
/// k_i ~ Poisson(D_i e^(a + p ln x_i)) of each run's `captures` k_i over its axial `distance`
/// D_i (m), by Newton's method on the log-likelihood, so that runs without a capture count too
/// (McCullagh & Nelder, Generalized Linear Models, 2nd ed. 1989, §6.2); the standard error of p
/// from the Fisher information, widened by the Pearson dispersion (`overdispersion::widen`).
/// `Err` with the reason for fewer than two distinct x, no capture, or no finite maximum (all
/// captures at one end of x).
pub fn log_slope(x: &[f64], captures: &[f64], distance: &[f64]) -> Result<LogSlope, String> {
    let pts: Vec<(f64, f64, f64)> = x
        .iter()
        .zip(captures)
        .zip(distance)
        .filter(|((&x, _), &d)| x > 0.0 && d > 0.0)
        .map(|((&x, &k), &d)| (x.ln(), k, d))
        .collect();
    let mut zs: Vec<f64> = pts.iter().map(|p| p.0).collect();
    zs.sort_by(f64::total_cmp);
    zs.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    let total: f64 = pts.iter().map(|p| p.1).sum();
    if pts.len() < 2 || zs.len() < 2 {
        return Err(format!(
            "{} runs at {} distinct values: a slope needs two values",
            pts.len(),
            zs.len()
        ));
    }
    if total <= 0.0 {
        return Err(format!("no capture in {} runs: no λ to fit", pts.len()));
    }
    // Centre ln x so that a and p are nearly uncorrelated.
    let zm = pts.iter().map(|p| p.0).sum::<f64>() / pts.len() as f64;
    let dsum: f64 = pts.iter().map(|p| p.2).sum();
    let (mut a, mut p) = ((total / dsum).ln(), 0.0);
    let info = |a: f64, p: f64| {
        let (mut s0, mut s1, mut i00, mut i01, mut i11) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for &(z, k, d) in &pts {
            let z = z - zm;
            let mu = d * (a + p * z).exp();
            s0 += k - mu;
            s1 += z * (k - mu);
            i00 += mu;
            i01 += mu * z;
            i11 += mu * z * z;
        }
        (s0, s1, i00, i01, i11)
    };
    let mut converged = false;
    for _ in 0..200 {
        let (s0, s1, i00, i01, i11) = info(a, p);
        let det = i00 * i11 - i01 * i01;
        if !(det.is_finite() && det > 0.0) {
            break;
        }
        let (da, dp) = ((i11 * s0 - i01 * s1) / det, (i00 * s1 - i01 * s0) / det);
        // Damped: a step of more than a factor e in λ at once is halved.
        let scale = 1.0f64.min(1.0 / dp.abs().max(da.abs()).max(1e-300));
        (a, p) = (a + scale * da, p + scale * dp);
        if !p.is_finite() || p.abs() > 100.0 {
            break;
        }
        if scale == 1.0 && da.abs() < 1e-13 && dp.abs() < 1e-13 {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(
            "the Poisson fit has no finite maximum (the captures sit at one end of the values)"
                .into(),
        );
    }
    let (_, _, i00, i01, i11) = info(a, p);
    let var_p = i00 / (i00 * i11 - i01 * i01);
    let chi2: f64 = pts
        .iter()
        .map(|&(z, k, d)| {
            let mu = d * (a + p * (z - zm)).exp();
            (k - mu).powi(2) / mu
        })
        .sum();
    let (exponent, dispersion) = parameter(p, var_p.sqrt(), chi2, pts.len(), 2);
    Ok(LogSlope {
        exponent,
        dispersion,
        runs: pts.len(),
    })
}

/// λ of a set of windows: their captures over the distance the particles travelled in them
/// (`path_length::lambda_per_distance`), with the distance's bounds; and that distance (m, the
/// middle of the bounds).
pub fn pooled_lambda(windows: &[&EntrapmentWindow]) -> (Option<Estimate>, u64, f64) {
    let captures: u64 = windows.iter().map(|w| w.captures).sum();
    let per = |w: &&EntrapmentWindow| 1.0 / w.rate_per_capture;
    let least: f64 = windows.iter().map(|w| w.flux_least_m_s * per(w)).sum();
    let most: f64 = windows.iter().map(|w| w.flux_most_m_s * per(w)).sum();
    (
        lambda_per_distance(captures, least, most),
        captures,
        0.5 * (least + most),
    )
}

#[cfg(test)]
#[path = "constitutive_tests.rs"]
mod tests;
