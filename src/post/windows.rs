//! λ(σ): λ from the effluent of the particles injected in successive windows of injected
//! volume, each paired with the bed retention σ those particles met, fitted to the filling form
//! λ0(1 + εσ) and to Langmuir blocking λ0(1 − σ/σ_max) (PHYSICS.md §1).

use super::fit::{fit_lambda_of_sigma, weighted_line, LambdaTrend};
use super::found::Found;
use super::history::{is_outlet_exit, mean_over};
use super::lambda::lambda_from_effluent;
use super::records::{EventRow, FateRecord};
use super::sample::SampleInfo;
use serde::Serialize;

/// 1.96: the two-sided 95 % normal quantile.
const Z95: f64 = 1.959963984540054;

/// One window of injected volume.
#[derive(Clone, Debug, Serialize)]
pub struct Window {
    pub pv_from: f64,
    pub pv_to: f64,
    /// Particles injected in the window whose fate is known (outlet exit or retained).
    pub decided: usize,
    /// Of those injected, the fraction with a known fate.
    pub decided_fraction: f64,
    pub exited: usize,
    /// Bed retention met by the window's particles: σ(t) averaged over the window shifted by
    /// half a pore volume (the particles' mid-transit).
    pub sigma: f64,
    /// λ, 1/m, with its 95 % interval, from the window's decided particles (absent when none
    /// passed or none was decided).
    pub lambda_per_m: Option<f64>,
    pub low: Option<f64>,
    pub high: Option<f64>,
    /// Whether the window enters the fits; `note` says why not.
    pub used: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// Fewest decided particles a window needs to enter the fit.
pub const MIN_DECIDED: usize = 10;
/// Smallest decided fraction a window needs: the particles of a late window are decided only
/// when their fate came early, which biases λ upwards.
pub const MIN_DECIDED_FRACTION: f64 = 0.9;

/// Windows of λ over `windows` equal spans of injection time [0, t_end].
pub fn lambda_windows(
    events: &[EventRow],
    sample: &SampleInfo,
    sigma_history: &[(f64, f64)],
    t_end: f64,
    windows: usize,
) -> Vec<Window> {
    let n = windows.max(1);
    let dt = t_end / n as f64;
    let half_pv = 0.5 * sample.pore_volume_time_s;
    (0..n)
        .map(|k| {
            let (a, b) = (k as f64 * dt, (k + 1) as f64 * dt);
            let mine = events
                .iter()
                .filter(|e| e.injected_s >= a && (e.injected_s < b || (k + 1 == n && e.injected_s <= b)));
            let (mut injected, mut exited, mut retained) = (0, 0, 0);
            for e in mine {
                injected += 1;
                match e.fate {
                    FateRecord::Exited { position, .. } if is_outlet_exit(&position, sample) => {
                        exited += 1
                    }
                    FateRecord::Retained { .. } => retained += 1,
                    _ => {}
                }
            }
            let decided = exited + retained;
            let decided_fraction = if injected > 0 {
                decided as f64 / injected as f64
            } else {
                0.0
            };
            let mut w = Window {
                pv_from: a / sample.pore_volume_time_s,
                pv_to: b / sample.pore_volume_time_s,
                decided,
                decided_fraction,
                exited,
                sigma: mean_over(sigma_history, a + half_pv, b + half_pv),
                lambda_per_m: None,
                low: None,
                high: None,
                used: false,
                note: None,
            };
            if let Some(e) = lambda_from_effluent(exited, retained, sample.length_m) {
                w.lambda_per_m = Some(e.value);
                w.low = Some(e.low);
                w.high = Some(e.high);
            }
            if b > t_end - sample.pore_volume_time_s + 1e-9 * t_end {
                w.note = Some(
                    "ends less than one pore volume before the end of the record (only early fates known)".into(),
                );
            } else if decided < MIN_DECIDED {
                w.note = Some(format!("{decided} decided particles, fewer than {MIN_DECIDED}"));
            } else if decided_fraction < MIN_DECIDED_FRACTION {
                w.note = Some(format!(
                    "only {:.0} % of its particles have a known fate",
                    100.0 * decided_fraction
                ));
            } else if w.lambda_per_m.is_some() {
                w.used = true;
            } else {
                w.note = Some("no particle passed: λ unbounded".into());
            }
            w
        })
        .collect()
}

/// λ0(1 + εσ) with standard errors.
#[derive(Clone, Debug, Serialize)]
pub struct FillingFit {
    pub lambda0: f64,
    pub lambda0_se: f64,
    pub epsilon: f64,
    pub epsilon_se: f64,
    pub chi2: f64,
    pub dof: usize,
}

/// λ0(1 − σ/σ_max) with standard errors (σ_max > 0 only: a falling λ).
#[derive(Clone, Debug, Serialize)]
pub struct LangmuirFit {
    pub lambda0: f64,
    pub lambda0_se: f64,
    pub sigma_max: f64,
    pub sigma_max_se: f64,
    pub chi2: f64,
    pub dof: usize,
}

/// A constant λ (the weighted mean of the windows).
#[derive(Clone, Debug, Serialize)]
pub struct ConstantFit {
    pub lambda: f64,
    pub lambda_se: f64,
    pub chi2: f64,
    pub dof: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct LambdaOfSigmaFits {
    pub filling: FillingFit,
    pub langmuir: Found<LangmuirFit>,
    pub constant: ConstantFit,
    /// "filling", "langmuir" or "constant".
    pub better: &'static str,
    pub why: String,
}

/// Fit the usable windows; `Missing` with the reason when fewer than three are usable.
pub fn fit_windows(windows: &[Window]) -> Found<LambdaOfSigmaFits> {
    let used: Vec<(f64, f64, f64)> = windows
        .iter()
        .filter(|w| w.used)
        .filter_map(|w| {
            let (l, lo, hi) = (w.lambda_per_m?, w.low?, w.high?);
            Some((w.sigma, l, ((hi - lo) / (2.0 * Z95)).max(1e-12)))
        })
        .collect();
    if used.len() < 3 {
        return Found::missing(format!(
            "{} of {} windows have enough decided particles (injected one pore volume before the end, at least {MIN_DECIDED} and {:.0} % with known fates); a fit of λ(σ) needs 3",
            used.len(),
            windows.len(),
            100.0 * MIN_DECIDED_FRACTION
        ));
    }
    let sigma: Vec<f64> = used.iter().map(|p| p.0).collect();
    let lambda: Vec<f64> = used.iter().map(|p| p.1).collect();
    let sd: Vec<f64> = used.iter().map(|p| p.2).collect();
    let Some(fit) = fit_lambda_of_sigma(&sigma, &lambda, &sd) else {
        return Found::missing("the windows' σ do not spread: no slope can be fitted".into());
    };
    let w: Vec<f64> = sd.iter().map(|s| 1.0 / (s * s)).collect();
    let sw: f64 = w.iter().sum();
    let mean = lambda.iter().zip(&w).map(|(l, w)| l * w).sum::<f64>() / sw;
    let chi2_constant: f64 = lambda
        .iter()
        .zip(&w)
        .map(|(l, w)| w * (l - mean).powi(2))
        .sum();
    let line = weighted_line(&sigma, &lambda, &w).expect("fitted above");
    let dof = used.len() - 2;
    let filling = FillingFit {
        lambda0: fit.lambda0,
        lambda0_se: fit.lambda0_se,
        epsilon: fit.epsilon,
        epsilon_se: fit.epsilon_se,
        chi2: line.chi2,
        dof,
    };
    let langmuir = match (fit.sigma_max, fit.sigma_max_se) {
        (Some(s), Some(se)) => Found::Value(LangmuirFit {
            lambda0: fit.lambda0,
            lambda0_se: fit.lambda0_se,
            sigma_max: s,
            sigma_max_se: se,
            chi2: line.chi2,
            dof,
        }),
        _ => Found::missing(format!(
            "λ does not fall with σ (slope {:+.3e} 1/m per unit σ): Langmuir blocking needs σ_max > 0, its best fit is the constant λ",
            fit.lambda0 * fit.epsilon
        )),
    };
    let (better, why) = match fit.trend {
        LambdaTrend::Filling => (
            "filling",
            format!(
                "λ grows with σ: slope {:.1} standard errors above zero (χ² {:.2} against {:.2} for a constant λ)",
                fit.slope_significance, line.chi2, chi2_constant
            ),
        ),
        LambdaTrend::Blocking => (
            "langmuir",
            format!(
                "λ falls with σ: slope {:.1} standard errors below zero (χ² {:.2} against {:.2} for a constant λ)",
                -fit.slope_significance, line.chi2, chi2_constant
            ),
        ),
        LambdaTrend::Constant => (
            "constant",
            format!(
                "the slope is {:.1} standard errors from zero: neither form is distinguishable from a constant λ",
                fit.slope_significance.abs()
            ),
        ),
    };
    Found::Value(LambdaOfSigmaFits {
        filling,
        langmuir,
        constant: ConstantFit {
            lambda: mean,
            lambda_se: (1.0 / sw).sqrt(),
            chi2: chi2_constant,
            dof: used.len() - 1,
        },
        better,
        why,
    })
}
