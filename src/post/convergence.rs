//! Convergence studies: the error of each level of a numerical setting (image resolution, DEM
//! step, coupling interval, flow-update threshold) against the finest level or an analytic
//! value, the wall time each level cost, the Pareto front of (time, error), and the
//! speed-against-error chart. Pure: the levels' results in, errors and a chart out.
//!
//! Errors: permeability and λ relative, |q − q_ref| / |q_ref|; the retained fraction absolute,
//! |f − f_ref|, with the binomial counting noise √(f(1−f)/n + f_ref(1−f_ref)/n_ref) of the
//! difference; the k/k0 history as the root-mean-square difference over the reference's
//! interval ends (the level's history interpolated linearly in injected pore volumes).

use super::found::Found;
use super::plots::{Chart, Corner, Mark, Series};
use serde::Serialize;

/// The quantity a study measures its error on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StudyQuantity {
    /// Permeability k along the flow axis, m².
    Permeability,
    /// Retained / injected particles at the end of the record.
    RetainedFraction,
    /// λ from the effluent, 1/m.
    Lambda,
    /// k/k0 against injected pore volumes.
    KHistory,
}

impl StudyQuantity {
    pub const ALL: [StudyQuantity; 4] = [
        StudyQuantity::Permeability,
        StudyQuantity::RetainedFraction,
        StudyQuantity::Lambda,
        StudyQuantity::KHistory,
    ];

    pub fn name(self) -> &'static str {
        match self {
            StudyQuantity::Permeability => "permeability",
            StudyQuantity::RetainedFraction => "retained-fraction",
            StudyQuantity::Lambda => "lambda",
            StudyQuantity::KHistory => "k-history",
        }
    }

    /// Axis label of its error.
    pub fn error_label(self) -> &'static str {
        match self {
            StudyQuantity::Permeability => "relative error of k",
            StudyQuantity::RetainedFraction => "absolute error of the retained fraction",
            StudyQuantity::Lambda => "relative error of λ from the effluent",
            StudyQuantity::KHistory => "RMS error of k/k0 over the injection",
        }
    }
}

/// What one level's run gave.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct LevelResult {
    pub k_m2: Option<f64>,
    pub injected: Option<u64>,
    pub retained: Option<u64>,
    /// λ from the effluent and its 95 % interval, 1/m.
    pub lambda_per_m: Option<(f64, f64, f64)>,
    /// (pore volumes injected, k/k0) at the end of every interval, starting at (0, 1).
    pub k_history: Vec<(f64, f64)>,
}

impl LevelResult {
    fn retained_fraction(&self) -> Option<(f64, u64)> {
        match (self.retained, self.injected) {
            (Some(r), Some(n)) if n > 0 => Some((r as f64 / n as f64, n)),
            _ => None,
        }
    }

    /// The scalar value of `q` (the k history has none).
    pub fn scalar(&self, q: StudyQuantity) -> Option<f64> {
        match q {
            StudyQuantity::Permeability => self.k_m2,
            StudyQuantity::RetainedFraction => self.retained_fraction().map(|f| f.0),
            StudyQuantity::Lambda => self.lambda_per_m.map(|l| l.0),
            StudyQuantity::KHistory => None,
        }
    }
}

/// One level of a study.
#[derive(Clone, Debug, Serialize)]
pub struct Level {
    /// The value of the studied key as written ("2", "0.075", "1 ms").
    pub value: String,
    /// Its size in SI (voxels per coarse voxel, flow cell edge in voxels = 1/refine, step
    /// fraction, s, fraction): smaller is finer.
    pub fineness: f64,
    /// Wall time of the whole run, s (`None` when it failed).
    pub wall_time_s: Option<f64>,
    /// CPU time of the whole run (all threads and child processes), s (`None` when it failed).
    pub cpu_time_s: Option<f64>,
    /// The run's results, or why it failed (in JSON `{"value": null, "reason": ...}`).
    #[serde(serialize_with = "value_or_reason")]
    pub result: Result<LevelResult, String>,
    /// The value of the compared key (`--compare`, e.g. the wall closure) this level ran
    /// with; `None` in a single-series study.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub series: Option<String>,
}

/// A result as its value, a failure as `{"value": null, "reason": ...}` (as [`Found`]).
pub fn value_or_reason<T: Serialize, S: serde::Serializer>(
    r: &Result<T, String>,
    s: S,
) -> Result<S::Ok, S::Error> {
    match r {
        Ok(v) => v.serialize(s),
        Err(why) => Found::<()>::missing(why.clone()).serialize(s),
    }
}

/// The reference of a study.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Reference {
    /// The finest level that ran (index into the levels).
    Finest(usize),
    /// A value given by the user (an analytic solution), in the quantity's unit.
    Given(f64),
}

/// The error of one level in one quantity, with its counting noise where it has one.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LevelError {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise: Option<f64>,
    /// Why there is no error.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

impl LevelError {
    fn missing(reason: impl Into<String>) -> Self {
        LevelError {
            error: None,
            noise: None,
            reason: Some(reason.into()),
        }
    }
}

/// Linear interpolation of `h` (sorted by x) at `x`, held constant past its ends.
fn interpolate(h: &[(f64, f64)], x: f64) -> Option<f64> {
    let k = h.partition_point(|p| p.0 < x);
    if h.is_empty() {
        None
    } else if k == 0 {
        Some(h[0].1)
    } else if k == h.len() {
        Some(h[k - 1].1)
    } else {
        let (a, b) = (h[k - 1], h[k]);
        Some(if b.0 > a.0 {
            a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0)
        } else {
            b.1
        })
    }
}

/// The error of `level` in `q` against `reference` (the finest level's result, or a value).
pub fn level_error(
    level: &LevelResult,
    reference: Result<&LevelResult, f64>,
    q: StudyQuantity,
) -> LevelError {
    if q == StudyQuantity::KHistory {
        let Ok(r) = reference else {
            return LevelError::missing("the k/k0 history has no given reference");
        };
        if level.k_history.len() < 2 || r.k_history.len() < 2 {
            return LevelError::missing("no k/k0 history (a flow-only run, or no interval)");
        }
        let squares: Vec<f64> = r
            .k_history
            .iter()
            .filter_map(|&(pv, k)| interpolate(&level.k_history, pv).map(|x| (x - k).powi(2)))
            .collect();
        let rms = (squares.iter().sum::<f64>() / squares.len() as f64).sqrt();
        return LevelError {
            error: Some(rms),
            noise: None,
            reason: None,
        };
    }
    let Some(value) = level.scalar(q) else {
        return LevelError::missing(format!("the run gave no {}", q.name()));
    };
    let reference_value = match reference {
        Ok(r) => r.scalar(q),
        Err(v) => Some(v),
    };
    let Some(rv) = reference_value else {
        return LevelError::missing(format!("the reference gave no {}", q.name()));
    };
    match q {
        StudyQuantity::RetainedFraction => {
            let var = |f: f64, n: u64| f * (1.0 - f) / n as f64;
            let noise = match (level.retained_fraction(), reference) {
                (Some((f, n)), Ok(r)) => r
                    .retained_fraction()
                    .map(|(g, m)| (var(f, n) + var(g, m)).sqrt()),
                (Some((f, n)), Err(_)) => Some(var(f, n).sqrt()),
                _ => None,
            };
            LevelError {
                error: Some((value - rv).abs()),
                noise,
                reason: None,
            }
        }
        _ if rv == 0.0 => LevelError::missing(format!(
            "the reference {} is 0: no relative error",
            q.name()
        )),
        StudyQuantity::Lambda => {
            // Standard error from the 95 % interval's half-width, relative, both runs.
            let rel_se = |l: (f64, f64, f64)| (l.2 - l.1) / (2.0 * 1.959963984540054 * l.0.abs());
            let noise = match (level.lambda_per_m, reference) {
                (Some(a), Ok(r)) => r
                    .lambda_per_m
                    .map(|b| (rel_se(a).powi(2) + rel_se(b).powi(2)).sqrt()),
                (Some(a), Err(_)) => Some(rel_se(a)),
                _ => None,
            };
            LevelError {
                error: Some(((value - rv) / rv).abs()),
                noise,
                reason: None,
            }
        }
        _ => LevelError {
            error: Some(((value - rv) / rv).abs()),
            noise: None,
            reason: None,
        },
    }
}

/// The reference of `levels`: the given value, else the finest level that ran; with compared
/// series, the finest level of the series named last (`--compare key=a,b`: b is the scheme the
/// others are measured against), else of any series.
pub fn reference(levels: &[Level], given: Option<f64>) -> Option<Reference> {
    if let Some(v) = given {
        return Some(Reference::Given(v));
    }
    let last_series = levels.iter().rev().find_map(|l| l.series.clone());
    let finest = |only: Option<&String>| {
        levels
            .iter()
            .enumerate()
            .filter(|(_, l)| l.result.is_ok() && (only.is_none() || l.series.as_ref() == only))
            .min_by(|a, b| a.1.fineness.total_cmp(&b.1.fineness))
            .map(|(i, _)| Reference::Finest(i))
    };
    finest(last_series.as_ref()).or_else(|| finest(None))
}

/// Errors of every level in `q` (the reference level itself gets error 0).
pub fn errors(levels: &[Level], reference: &Reference, q: StudyQuantity) -> Vec<LevelError> {
    let r = match reference {
        Reference::Finest(i) => Ok(levels[*i].result.as_ref().ok()),
        Reference::Given(v) => Err(*v),
    };
    levels
        .iter()
        .map(|l| match (&l.result, r) {
            (Err(why), _) => LevelError::missing(format!("the run failed: {why}")),
            (Ok(x), Ok(Some(r))) => level_error(x, Ok(r), q),
            (Ok(x), Err(v)) => level_error(x, Err(v), q),
            (Ok(_), Ok(None)) => LevelError::missing("no reference"),
        })
        .collect()
}

/// Indices of the (time, error) points no other point beats in both (ties kept), by time.
pub fn pareto_front(points: &[(usize, f64, f64)]) -> Vec<usize> {
    let mut front: Vec<(usize, f64, f64)> = points
        .iter()
        .copied()
        .filter(|&(_, t, e)| {
            !points
                .iter()
                .any(|&(_, t2, e2)| t2 <= t && e2 <= e && (t2 < t || e2 < e))
        })
        .collect();
    front.sort_by(|a, b| a.1.total_cmp(&b.1));
    front.into_iter().map(|p| p.0).collect()
}

/// The corner of a log-log plot of `points` (index, x, y) whose legend-sized region (65 % of
/// the width, 35 % of the height, on the whole-decade axes the plot draws) holds the fewest
/// points.
fn emptiest_corner(points: &[(usize, f64, f64)]) -> Corner {
    let axis = |v: Vec<f64>| {
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(*x), b.max(*x))
            });
        let lo = (lo / 1.5).log10().floor();
        let hi = (hi * 1.5).log10().ceil();
        move |x: f64| (x.log10() - lo) / (hi - lo).max(1e-12)
    };
    let u = axis(points.iter().map(|p| p.1).collect());
    let v = axis(points.iter().map(|p| p.2).collect());
    let count = |left: bool, low: bool| {
        points
            .iter()
            .filter(|p| {
                let (x, y) = (u(p.1), v(p.2));
                (if left { x < 0.65 } else { x > 0.35 }) && (if low { y < 0.35 } else { y > 0.65 })
            })
            .count()
    };
    [
        (Corner::LowerLeft, count(true, true)),
        (Corner::UpperRight, count(false, false)),
        (Corner::LowerRight, count(false, true)),
        (Corner::UpperLeft, count(true, false)),
    ]
    .into_iter()
    .min_by_key(|c| c.1)
    .map(|c| c.0)
    .unwrap_or_default()
}

/// Which cost the speed-against-error chart puts on its x axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cost {
    Wall,
    Cpu,
}

impl Cost {
    fn of(self, l: &Level) -> Option<f64> {
        match self {
            Cost::Wall => l.wall_time_s,
            Cost::Cpu => l.cpu_time_s,
        }
    }

    fn label(self) -> &'static str {
        match self {
            Cost::Wall => "wall time of the run, s",
            Cost::Cpu => "CPU time of the run (all threads and child processes), s",
        }
    }
}

/// The speed-against-error chart: wall (or CPU) time against error, log-log, one marked point per
/// level (its value, time and error in the legend), the Pareto front as a line, and the
/// counting noise of the difference as a horizontal line where the quantity has one. Levels
/// with zero error (the reference) cannot sit on a log axis and are named in the title.
pub fn speed_error_chart(
    title: &str,
    key: &str,
    levels: &[Level],
    errs: &[LevelError],
    q: StudyQuantity,
    reference: &Reference,
    cost: Cost,
) -> Option<(Chart, Vec<usize>)> {
    let points: Vec<(usize, f64, f64)> = levels
        .iter()
        .zip(errs)
        .enumerate()
        .filter_map(|(i, (l, e))| {
            let (t, e) = (cost.of(l)?, e.error?);
            (t > 0.0 && e > 0.0).then_some((i, t, e))
        })
        .collect();
    if points.is_empty() {
        return None;
    }
    let front = pareto_front(&points);
    let mut names: Vec<&String> = Vec::new();
    for &(i, _, _) in &points {
        if let Some(n) = &levels[i].series {
            if !names.contains(&n) {
                names.push(n);
            }
        }
    }
    let mut series: Vec<Series> = if names.is_empty() {
        points
            .iter()
            .map(|&(i, t, e)| {
                Series::new(
                    format!(
                        "{key} = {}: {:.3} s, error {:.3e}{}",
                        levels[i].value,
                        t,
                        e,
                        if front.contains(&i) { " (Pareto)" } else { "" }
                    ),
                    vec![(t, e)],
                    Mark::Points,
                )
            })
            .collect()
    } else {
        // One line per compared series through its levels from the coarsest to the finest,
        // named in the legend.
        names
            .iter()
            .map(|&n| {
                let mut own: Vec<(usize, f64, f64)> = points
                    .iter()
                    .copied()
                    .filter(|&(i, _, _)| levels[i].series.as_ref() == Some(n))
                    .collect();
                own.sort_by(|a, b| levels[b.0].fineness.total_cmp(&levels[a.0].fineness));
                let values: Vec<String> = own
                    .iter()
                    .map(|&(i, _, e)| format!("{} {:.1e}", levels[i].value, e))
                    .collect();
                Series::new(
                    format!("{n}: {key} = {}", values.join(", ")),
                    own.iter().map(|p| (p.1, p.2)).collect(),
                    Mark::LineAndPoints,
                )
            })
            .collect()
    };
    let front_line: Vec<(f64, f64)> = front
        .iter()
        .filter_map(|i| points.iter().find(|p| p.0 == *i).map(|p| (p.1, p.2)))
        .collect();
    series.push(Series::new("Pareto front", front_line, Mark::Line));
    let noises: Vec<f64> = errs.iter().filter_map(|e| e.noise).collect();
    if !noises.is_empty() {
        let mean = noises.iter().sum::<f64>() / noises.len() as f64;
        let (t0, t1) = points.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
        series.push(Series::new(
            format!("counting noise of the difference (mean {mean:.2e})"),
            vec![(t0, mean), (t1, mean)],
            Mark::Line,
        ));
    }
    let reference_text = match reference {
        Reference::Finest(i) => format!(
            "reference {}{} ({:.3} s)",
            levels[*i]
                .series
                .as_ref()
                .map(|n| format!("{n}, "))
                .unwrap_or_default(),
            levels[*i].value,
            cost.of(&levels[*i]).unwrap_or(f64::NAN)
        ),
        Reference::Given(v) => format!("reference {v:.5e}"),
    };
    Some((
        Chart {
            title: format!("{title}: {reference_text}"),
            x_label: cost.label().into(),
            y_label: q.error_label().into(),
            series,
            log_x: true,
            log_y: true,
            legend_at: emptiest_corner(&points),
        },
        front,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn level(value: &str, fineness: f64, t: f64, k: f64) -> Level {
        Level {
            value: value.into(),
            fineness,
            wall_time_s: Some(t),
            cpu_time_s: Some(t),
            result: Ok(LevelResult {
                k_m2: Some(k),
                ..LevelResult::default()
            }),
            series: None,
        }
    }

    #[test]
    fn errors_against_the_finest_level_and_the_pareto_front() {
        let levels = vec![
            level("4", 4.0, 0.5, 1.3),
            level("1", 1.0, 20.0, 1.0),
            level("2", 2.0, 3.0, 1.1),
            level("3", 3.0, 4.0, 1.2),
            Level {
                value: "8".into(),
                fineness: 8.0,
                wall_time_s: None,
                cpu_time_s: None,
                result: Err("does not percolate".into()),
                series: None,
            },
        ];
        let r = reference(&levels, None).unwrap();
        assert_eq!(r, Reference::Finest(1));
        let e = errors(&levels, &r, StudyQuantity::Permeability);
        let got: Vec<Option<f64>> = e.iter().map(|e| e.error).collect();
        assert!((got[0].unwrap() - 0.3).abs() < 1e-12);
        assert_eq!(got[1], Some(0.0));
        assert!((got[2].unwrap() - 0.1).abs() < 1e-12);
        assert_eq!(
            e[4].reason.as_deref(),
            Some("the run failed: does not percolate")
        );
        // Level "3" costs more than "2" and is worse: off the front.
        let pts = [(0, 0.5, 0.3), (2, 3.0, 0.1), (3, 4.0, 0.2)];
        assert_eq!(pareto_front(&pts), vec![0, 2]);
        let (chart, front) = speed_error_chart(
            "t",
            "image.downsample",
            &levels,
            &e,
            StudyQuantity::Permeability,
            &r,
            Cost::Wall,
        )
        .unwrap();
        assert_eq!(front, vec![0, 2]);
        assert!(chart.log_x && chart.log_y);
        // Three levels with an error > 0 and the front line.
        assert_eq!(chart.series.len(), 4);
        assert_eq!(chart.title, "t: reference 1 (20.000 s)");
        // A given (analytic) value: every level has an error.
        let e = errors(&levels, &Reference::Given(1.0), StudyQuantity::Permeability);
        assert_eq!(e[1].error, Some(0.0));
        assert!((e[3].error.unwrap() - 0.2).abs() < 1e-12);
    }

    /// Two schemes refined side by side (`--compare`): the reference is the finest level of the
    /// series named last, and each series is one line of the chart.
    #[test]
    fn compared_series_share_the_last_series_finest_level_as_reference() {
        let of = |series: &str, value: &str, fineness: f64, t: f64, k: f64| Level {
            series: Some(series.into()),
            ..level(value, fineness, t, k)
        };
        let levels = vec![
            of("linear", "1", 1.0, 1.0, 1.4),
            of("linear", "2", 0.5, 8.0, 1.1),
            of("local_duct", "1", 1.0, 1.2, 1.03),
            of("local_duct", "2", 0.5, 9.0, 1.0),
        ];
        let r = reference(&levels, None).unwrap();
        assert_eq!(r, Reference::Finest(3));
        let e = errors(&levels, &r, StudyQuantity::Permeability);
        let (chart, front) = speed_error_chart(
            "t",
            "flow.refine",
            &levels,
            &e,
            StudyQuantity::Permeability,
            &r,
            Cost::Wall,
        )
        .unwrap();
        // linear 1, linear 2, local_duct 1 have errors; local_duct 1 beats both linear levels.
        assert_eq!(front, vec![0, 2]);
        let labels: Vec<&str> = chart.series.iter().map(|s| s.label.as_str()).collect();
        assert_eq!(
            labels,
            [
                "linear: flow.refine = 1 4.0e-1, 2 1.0e-1",
                "local_duct: flow.refine = 1 3.0e-2",
                "Pareto front"
            ]
        );
        assert_eq!(chart.series[0].points.len(), 2);
        assert_eq!(chart.title, "t: reference local_duct, 2 (9.000 s)");
    }

    #[test]
    fn retained_fraction_and_history_errors() {
        let a = LevelResult {
            injected: Some(400),
            retained: Some(100),
            k_history: vec![(0.0, 1.0), (1.0, 0.9)],
            ..LevelResult::default()
        };
        let b = LevelResult {
            injected: Some(100),
            retained: Some(20),
            k_history: vec![(0.0, 1.0), (0.5, 0.9), (1.0, 0.9)],
            ..LevelResult::default()
        };
        let e = level_error(&b, Ok(&a), StudyQuantity::RetainedFraction);
        assert!((e.error.unwrap() - 0.05).abs() < 1e-12);
        let noise = (0.25f64 * 0.75 / 400.0 + 0.2 * 0.8 / 100.0).sqrt();
        assert!((e.noise.unwrap() - noise).abs() < 1e-12);
        // History: the reference's points 0, 1 against b at 0 (1.0) and 1 (0.9): no difference;
        // against the reverse, a at 0.5 is 0.95 against b's 0.9.
        let e = level_error(&b, Ok(&a), StudyQuantity::KHistory);
        assert_eq!(e.error, Some(0.0));
        let e = level_error(&a, Ok(&b), StudyQuantity::KHistory);
        assert!((e.error.unwrap() - (0.05f64.powi(2) / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(
            level_error(&a, Ok(&b), StudyQuantity::Lambda)
                .reason
                .as_deref(),
            Some("the run gave no lambda")
        );
    }
}
