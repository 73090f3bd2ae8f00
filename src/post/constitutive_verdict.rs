//! The constitutive study's judgement (`constitutive`): T = λ(σ) u c holds when the intercept
//! of T against u c and the log-log slopes of λ against c and against u are all consistent with
//! 0 within their 95 % intervals. The law lets λ change with σ, and a run at a higher c reaches
//! a higher σ in the same pore volumes, so the grid is judged at matched σ on the clean bed
//! (the first window of every run: σ close to 0 everywhere) and again over whole runs (every
//! window); the verdict is the clean bed's, with the whole runs' beside it.

use super::constitutive::{
    fit_proportionality, log_slope, pooled_lambda, EntrapmentWindow, LogSlope, Parameter,
    ProportionalityFit, RatePoint, RunEntrapment,
};
use super::found::Found;
use super::lambda::Estimate;
use serde::Serialize;

/// A cell whose λ differs from the pooled λ beyond the cell's own 95 % interval.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Deviation {
    pub concentration_text: String,
    pub velocity_text: String,
    pub lambda: Estimate,
}

/// One cell as judged: its labels and λ over the judged windows.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Cell {
    pub concentration_text: String,
    pub velocity_text: String,
    pub lambda: Option<Estimate>,
}

/// Cells whose counting interval excludes `pooled`.
pub fn deviations(cells: &[Cell], pooled: f64) -> Vec<Deviation> {
    cells
        .iter()
        .filter_map(|c| {
            let l = c.lambda?;
            (pooled < l.low || pooled > l.high).then(|| Deviation {
                concentration_text: c.concentration_text.clone(),
                velocity_text: c.velocity_text.clone(),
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

/// A conclusion: whether the law holds, in a sentence, and the deviating cells.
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
pub fn sig(v: f64) -> String {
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

/// The verdict of one judgement, its sentence opening with `scope` ("On the clean bed (...)").
pub fn verdict(
    scope: &str,
    fit: &Result<ProportionalityFit, String>,
    with_c: &Result<LogSlope, String>,
    with_u: &Result<LogSlope, String>,
    cells: &[Cell],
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
                    "{scope}, whether T = λ(σ) u c holds cannot be judged: {}.",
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
    let deviations = deviations(cells, fit.lambda.value);
    let judged = cells.iter().filter(|c| c.lambda.is_some()).count();
    let cells_text = if deviations.is_empty() {
        format!(
            "No cell's λ differs from the pooled λ beyond its own 95 % interval ({judged} cells)."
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
                "{scope}, T = λ(σ) u c holds: the intercept is consistent with 0 and λ is independent of c and of u within the intervals ({fits}). {cells_text}"
            ),
        )
    } else {
        (
            Holds::No,
            format!(
                "{scope}, T = λ(σ) u c does not hold: {} ({fits}). {cells_text}",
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

/// The grid judged on one choice of windows.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Judgement {
    /// Which windows, and the σ they span.
    pub scope: String,
    pub sigma_max: f64,
    /// T against ⟨u c⟩ over the windows.
    pub fit: Found<ProportionalityFit>,
    /// λ ∝ c^p and λ ∝ u^q over the runs.
    pub lambda_against_concentration: Found<LogSlope>,
    pub lambda_against_velocity: Found<LogSlope>,
    /// λ of every cell over these windows.
    pub cells: Vec<Cell>,
    pub verdict: Verdict,
}

fn found<T>(r: &Result<T, String>) -> Found<T>
where
    T: Clone,
{
    match r {
        Ok(v) => Found::Value(v.clone()),
        Err(why) => Found::missing(why.clone()),
    }
}

/// Judge the grid on the windows `take` picks from each run; `scope` names them.
pub fn judge(
    runs: &[RunEntrapment],
    scope: &str,
    take: impl Fn(&RunEntrapment) -> Vec<&EntrapmentWindow>,
) -> Judgement {
    let chosen: Vec<Vec<&EntrapmentWindow>> = runs.iter().map(&take).collect();
    let points: Vec<RatePoint> = chosen
        .iter()
        .flatten()
        .map(|w| RatePoint {
            flux: w.flux_m_s,
            rate: w.rate_per_s,
            rate_per_capture: w.rate_per_capture,
        })
        .collect();
    let fit = fit_proportionality(&points).ok_or_else(|| {
        format!(
            "{} windows: the fit needs at least three with a spread of u c and a distance travelled",
            points.len()
        )
    });
    let pooled: Vec<(Option<Estimate>, u64, f64)> =
        chosen.iter().map(|ws| pooled_lambda(ws)).collect();
    let captures: Vec<f64> = pooled.iter().map(|p| p.1 as f64).collect();
    let distance: Vec<f64> = pooled.iter().map(|p| p.2).collect();
    let c: Vec<f64> = runs.iter().map(|r| r.concentration).collect();
    let u: Vec<f64> = runs.iter().map(|r| r.darcy_velocity_m_s).collect();
    let with_c = log_slope(&c, &captures, &distance);
    let with_u = log_slope(&u, &captures, &distance);
    let cells: Vec<Cell> = runs
        .iter()
        .zip(&pooled)
        .map(|(r, p)| Cell {
            concentration_text: r.concentration_text.clone(),
            velocity_text: r.velocity_text.clone(),
            lambda: p.0,
        })
        .collect();
    let sigma_max = chosen.iter().flatten().map(|w| w.sigma).fold(0.0, f64::max);
    let scope = format!("{scope}, mean σ up to {}", sig(sigma_max));
    let verdict = verdict(&scope, &fit, &with_c, &with_u, &cells);
    Judgement {
        scope,
        sigma_max,
        fit: found(&fit),
        lambda_against_concentration: found(&with_c),
        lambda_against_velocity: found(&with_u),
        cells,
        verdict,
    }
}

/// The whole study: the runs, both judgements and the verdict (constitutive.json).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ConstitutiveStudy {
    pub runs: Vec<RunEntrapment>,
    /// Each run's first window: the grid at matched, near-zero σ.
    pub clean_bed: Judgement,
    /// Every window of every run.
    pub whole_runs: Judgement,
    /// The clean bed's verdict, its sentence followed by the whole runs'.
    pub verdict: Verdict,
}

/// Fit the runs and judge them.
pub fn study(runs: Vec<RunEntrapment>) -> ConstitutiveStudy {
    let clean_bed = judge(
        &runs,
        "On the clean bed (the first window of each run)",
        |r| r.windows.iter().take(1).collect(),
    );
    let whole_runs = judge(&runs, "Over whole runs (every window)", |r| {
        r.windows.iter().collect()
    });
    let sigma_end = runs
        .iter()
        .filter(|r| !r.windows.is_empty())
        .map(|r| r.sigma_end);
    let (lo, hi) = sigma_end.fold((f64::INFINITY, 0.0f64), |(l, h), s| (l.min(s), h.max(s)));
    let mut sentence = format!(
        "{} {}",
        clean_bed.verdict.sentence, whole_runs.verdict.sentence
    );
    if clean_bed.verdict.holds == Holds::Yes && whole_runs.verdict.holds == Holds::No {
        sentence += &format!(
            " The runs end their windows at different σ ({} to {}), and λ may change with σ: over whole runs the law is tested at unmatched σ.",
            sig(lo),
            sig(hi)
        );
    }
    let verdict = Verdict {
        holds: clean_bed.verdict.holds,
        sentence,
        deviations: clean_bed.verdict.deviations.clone(),
    };
    ConstitutiveStudy {
        runs,
        clean_bed,
        whole_runs,
        verdict,
    }
}
