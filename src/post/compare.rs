//! `poretrap compare`: the scalar results of several runs side by side, read from each run's
//! results.json, with their differences from the first run (the reference). A run lacking a
//! quantity (a flow-only run has no λ, a short run no λ(σ) fit) gets no number but the reason.
//! Pure: parsed results in, [`Quantity`] rows and the rendered table out. The series (σ(x),
//! effluent, k(t)) are compared in [`super::compare_series`].

use serde::Serialize;
use serde_json::Value;

/// One compared value of one run: a number (with its 95 % interval when the run gives one), a
/// text (solver names, the better λ(σ) form), or missing with the reason.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Cell {
    Number {
        value: f64,
        #[serde(skip_serializing_if = "Option::is_none")]
        low: Option<f64>,
        #[serde(skip_serializing_if = "Option::is_none")]
        high: Option<f64>,
    },
    Text {
        text: String,
    },
    Missing {
        value: (),
        reason: String,
    },
}

impl Cell {
    fn number(value: f64) -> Cell {
        Cell::Number {
            value,
            low: None,
            high: None,
        }
    }

    fn missing(reason: impl Into<String>) -> Cell {
        Cell::Missing {
            value: (),
            reason: reason.into(),
        }
    }

    /// The number, if this cell holds one.
    pub fn value(&self) -> Option<f64> {
        match self {
            Cell::Number { value, .. } => Some(*value),
            _ => None,
        }
    }
}

/// One row of the comparison: a quantity of every run and its difference from the reference.
#[derive(Clone, Debug, Serialize)]
pub struct Quantity {
    /// Where the value comes from in results.json (dotted path), or how it is derived.
    pub key: String,
    pub label: String,
    /// SI unit ("" for counts and ratios).
    pub unit: &'static str,
    /// One per run, in the order given.
    pub values: Vec<Cell>,
    /// value − reference value, one per run (`None` where either is not a number).
    pub difference: Vec<Option<f64>>,
    /// (value − reference) / |reference|; `None` also where the reference is 0 and the value
    /// is not.
    pub relative_difference: Vec<Option<f64>>,
}

/// The value at a dotted `path` of results.json; array elements by index ("flow.0.solver").
fn at<'a>(v: &'a Value, path: &str) -> Option<&'a Value> {
    path.split('.').try_fold(v, |node, part| match node {
        Value::Array(a) => part.parse::<usize>().ok().and_then(|i| a.get(i)),
        _ => node.get(part),
    })
}

/// Why a run has no value at `path`: the reason results.json gives, or which section is absent.
fn absent(results: &Value, path: &str) -> String {
    let mut node = results;
    let mut walked = Vec::new();
    for part in path.split('.') {
        if let Some(reason) = node.get("reason").and_then(Value::as_str) {
            return format!("{}: {reason}", walked.join("."));
        }
        match at(node, part) {
            Some(n) => {
                node = n;
                walked.push(part);
            }
            None if walked.is_empty() && part == "filtration" => {
                return "flow-only run: results.json has no filtration section (no particles)"
                    .into()
            }
            None => {
                let section = if walked.is_empty() {
                    "results.json".to_string()
                } else {
                    walked.join(".")
                };
                return format!("{section} has no '{part}' (a run of another poretrap version, or another kind of run)");
            }
        }
    }
    match node.get("reason").and_then(Value::as_str) {
        Some(reason) => reason.to_string(),
        None => format!("{path} is not a number"),
    }
}

/// The cell of `path`: a number, an estimate `{value, low, high}`, or missing with a reason.
fn read_number(results: &Value, path: &str) -> Cell {
    match at(results, path) {
        Some(Value::Number(n)) => n
            .as_f64()
            .map(Cell::number)
            .unwrap_or_else(|| Cell::missing("not finite")),
        Some(Value::Object(o)) if o.get("value").is_some_and(Value::is_number) => Cell::Number {
            value: o["value"].as_f64().unwrap_or(f64::NAN),
            low: o.get("low").and_then(Value::as_f64),
            high: o.get("high").and_then(Value::as_f64),
        },
        _ => Cell::missing(absent(results, path)),
    }
}

fn read_text(results: &Value, path: &str) -> Cell {
    match at(results, path).and_then(Value::as_str) {
        Some(t) => Cell::Text { text: t.into() },
        None => Cell::missing(absent(results, path)),
    }
}

/// Which solvers made the run: "flow + particles" ("native", "openfoam", "liggghts").
fn solvers(results: &Value) -> Cell {
    let flow = at(results, "flow.0.solver").and_then(Value::as_str);
    let particles = at(results, "filtration.particle_solver").and_then(Value::as_str);
    match (flow, particles) {
        (Some(f), Some(p)) => Cell::Text {
            text: format!("{f} + {p}"),
        },
        (Some(f), None) if at(results, "filtration").is_none() => Cell::Text {
            text: format!("{f} (flow only)"),
        },
        (Some(f), None) => Cell::Text {
            text: format!("{f} + ?"),
        },
        _ => Cell::missing(absent(results, "flow.0.solver")),
    }
}

/// retained / injected at the end of the record.
fn retained_fraction(results: &Value) -> Cell {
    let n = |k: &str| at(results, &format!("filtration.{k}")).and_then(Value::as_f64);
    match (n("retained"), n("injected")) {
        (Some(r), Some(i)) if i > 0.0 => Cell::number(r / i),
        (Some(_), Some(_)) => Cell::missing("no particle injected"),
        _ => Cell::missing(absent(results, "filtration.injected")),
    }
}

/// Share of the retained volume caught by `mechanism`.
fn mechanism_share(results: &Value, mechanism: &str) -> Cell {
    let Some(shares) = at(results, "filtration.retention_by_mechanism").and_then(Value::as_array)
    else {
        return Cell::missing(absent(results, "filtration.retention_by_mechanism"));
    };
    if at(results, "filtration.retained").and_then(Value::as_u64) == Some(0) {
        return Cell::missing("no particle retained");
    }
    shares
        .iter()
        .find(|s| s.get("mechanism").and_then(Value::as_str) == Some(mechanism))
        .and_then(|s| s.get("fraction").and_then(Value::as_f64))
        .map(Cell::number)
        .unwrap_or_else(|| {
            Cell::missing(format!(
                "no '{mechanism}' in filtration.retention_by_mechanism"
            ))
        })
}

type Extract = fn(&Value, &str) -> Cell;

/// (key, label, unit, how to read it) of every compared quantity, in table order.
const ROWS: &[(&str, &str, &str, Extract)] = &[
    ("solvers", "solvers (flow + particles)", "", |r, _| {
        solvers(r)
    }),
    ("porosity", "porosity", "", read_number),
    ("connected_porosity", "connected porosity", "", read_number),
    (
        "permeability.k_m2",
        "permeability k (results.json)",
        "m²",
        read_number,
    ),
    (
        "permeability.k_mD",
        "permeability k (results.json)",
        "mD",
        read_number,
    ),
    (
        "records.sample.clean_permeability_m2",
        "clean-bed k0 (sample.json)",
        "m²",
        |r, p| match at(r, "records") {
            None => Cell::missing("flow-only run: no sample.json (k above is the clean bed)"),
            Some(_) => read_number(r, p),
        },
    ),
    (
        "flow.0.iterations",
        "flow solver iterations",
        "",
        read_number,
    ),
    ("filtration.injected", "particles injected", "", read_number),
    ("filtration.exited", "exited", "", read_number),
    ("filtration.retained", "retained", "", read_number),
    (
        "filtration.in_flight",
        "in flight at the end",
        "",
        read_number,
    ),
    ("retained / injected", "retained fraction", "", |r, _| {
        retained_fraction(r)
    }),
    (
        "filtration.pore_volumes_injected",
        "pore volumes injected",
        "",
        read_number,
    ),
    (
        "filtration.lambda.effluent_per_m",
        "λ from the effluent (95 %)",
        "1/m",
        read_number,
    ),
    (
        "filtration.lambda.path_length_per_m",
        "λ from the path length (95 %)",
        "1/m",
        read_number,
    ),
    (
        "filtration.lambda.profile_per_m",
        "λ from the profile (95 %)",
        "1/m",
        read_number,
    ),
    (
        "filtration.lambda.rate_per_m",
        "λ from the rates (95 %)",
        "1/m",
        read_number,
    ),
    (
        "filtration.lambda.lambda_of_sigma.fits.better",
        "λ(σ): better form",
        "",
        read_text,
    ),
    (
        "filtration.lambda.lambda_of_sigma.fits.filling.lambda0",
        "λ(σ) filling fit λ0",
        "1/m",
        read_number,
    ),
    (
        "filtration.lambda.lambda_of_sigma.fits.filling.epsilon",
        "λ(σ) filling fit ε",
        "",
        read_number,
    ),
    (
        "filtration.lambda.lambda_of_sigma.fits.langmuir.lambda0",
        "λ(σ) Langmuir fit λ0",
        "1/m",
        read_number,
    ),
    (
        "filtration.lambda.lambda_of_sigma.fits.langmuir.sigma_max",
        "λ(σ) Langmuir fit σmax",
        "",
        read_number,
    ),
    (
        "filtration.lambda.lambda_of_sigma.fits.constant.lambda",
        "λ(σ) constant fit",
        "1/m",
        read_number,
    ),
    (
        "filtration.lambda.beta.beta",
        "β (k0/k = 1 + βσ)",
        "",
        read_number,
    ),
    (
        "filtration.lambda.beta.beta_se",
        "β standard error",
        "",
        read_number,
    ),
    ("filtration.final_k_over_k0", "final k/k0", "", read_number),
    ("filtration.flow_solves", "flow solves", "", read_number),
    (
        "filtration.clogged_at_s",
        "clogged at",
        "s",
        |r, p| match at(r, "filtration") {
            Some(_) if at(r, p).is_none() => Cell::missing("did not clog"),
            _ => read_number(r, p),
        },
    ),
    (
        "straining",
        "straining share of retained volume",
        "",
        mechanism_share,
    ),
    (
        "bridging",
        "bridging share of retained volume",
        "",
        mechanism_share,
    ),
    (
        "deposition",
        "deposition share of retained volume",
        "",
        mechanism_share,
    ),
    (
        "filtration.work.particle_steps",
        "particle steps",
        "",
        // LIGGGHTS' steps are counted by the exchange (filtration.work is the native DEM's)
        |r, p| match at(r, "filtration.particle_solver").and_then(Value::as_str) {
            Some("liggghts") => read_number(r, "filtration.exchange.particle_steps"),
            _ => read_number(r, p),
        },
    ),
    (
        "flow.0.time_s",
        "time: clean-bed flow solve",
        "s",
        read_number,
    ),
    (
        "timings_s.load",
        "time: reading the image",
        "s",
        read_number,
    ),
    ("timings_s.pore_space", "time: pore space", "s", read_number),
    (
        "timings_s.flow",
        "time: flow (flow-only runs)",
        "s",
        read_number,
    ),
    (
        "timings_s.particles",
        "time: particles + coupled flow",
        "s",
        read_number,
    ),
    ("timings_s.output", "time: output", "s", read_number),
    ("timings_s.post", "time: post-processing", "s", read_number),
    ("timings_s.total", "time: total", "s", read_number),
];

/// Differences of every run from run 0.
fn differences(values: &[Cell]) -> (Vec<Option<f64>>, Vec<Option<f64>>) {
    let reference = values.first().and_then(Cell::value);
    values
        .iter()
        .map(|c| match (reference, c.value()) {
            (Some(a), Some(b)) => {
                let rel = if a != 0.0 {
                    Some((b - a) / a.abs())
                } else if b == 0.0 {
                    Some(0.0)
                } else {
                    None
                };
                (Some(b - a), rel)
            }
            _ => (None, None),
        })
        .unzip()
}

/// The quantities of `results` (one parsed results.json per run), compared with the first.
pub fn compare_quantities(results: &[Value]) -> Vec<Quantity> {
    ROWS.iter()
        .map(|&(key, label, unit, read)| {
            let values: Vec<Cell> = results.iter().map(|r| read(r, key)).collect();
            let (difference, relative_difference) = differences(&values);
            Quantity {
                key: key.into(),
                label: label.into(),
                unit,
                values,
                difference,
                relative_difference,
            }
        })
        .collect()
}

/// A number in 5 significant digits: plain for ordinary magnitudes, else scientific.
pub fn show(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if v.fract() == 0.0 && a < 1e9 {
        format!("{v:.0}")
    } else if (1e-2..1e5).contains(&a) {
        let decimals = (4 - a.log10().floor() as i32).clamp(0, 6) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.4e}")
    }
}

/// Label of run `i`: A, B, ..., Z, then R27, R28, ...
pub fn run_label(i: usize) -> String {
    if i < 26 {
        char::from(b'A' + i as u8).to_string()
    } else {
        format!("R{}", i + 1)
    }
}

/// Columns padded to their widest cell, as a Markdown table (readable as text).
pub fn aligned_table(header: &[String], rows: &[Vec<String>]) -> String {
    let n = header.len();
    let width = |c: usize| {
        rows.iter()
            .map(|r| r.get(c).map_or(0, |s| s.chars().count()))
            .chain(std::iter::once(header[c].chars().count()))
            .max()
            .unwrap_or(0)
            .max(3)
    };
    let widths: Vec<usize> = (0..n).map(width).collect();
    let line = |cells: &[String]| {
        let padded: Vec<String> = (0..n)
            .map(|c| {
                let s = cells.get(c).map(String::as_str).unwrap_or("");
                format!("{s}{}", " ".repeat(widths[c] - s.chars().count()))
            })
            .collect();
        format!("| {} |\n", padded.join(" | "))
    };
    let mut out = line(header);
    out += &format!(
        "|{}|\n",
        widths
            .iter()
            .map(|w| "-".repeat(w + 2))
            .collect::<Vec<_>>()
            .join("|")
    );
    for r in rows {
        out += &line(r);
    }
    out
}

/// The quantities as an aligned table: one column per run, then the relative difference of
/// each further run from A; a missing value is "— [n]" with reason n listed under the table.
pub fn render_table(quantities: &[Quantity], runs: usize) -> String {
    let mut header = vec!["quantity".to_string(), "unit".to_string()];
    header.extend((0..runs).map(run_label));
    header.extend((1..runs).map(|i| format!("{} − A", run_label(i))));
    // Footnotes by reason, each naming the runs it applies to.
    let mut notes: Vec<(String, Vec<String>)> = Vec::new();
    let mut rows = Vec::new();
    for q in quantities {
        let mut row = vec![q.label.clone(), q.unit.to_string()];
        for (i, c) in q.values.iter().enumerate() {
            row.push(match c {
                Cell::Number { value, low, high } => match (low, high) {
                    (Some(l), Some(h)) => {
                        format!("{} ({} to {})", show(*value), show(*l), show(*h))
                    }
                    _ => show(*value),
                },
                Cell::Text { text } => text.clone(),
                Cell::Missing { reason, .. } => {
                    let k = match notes.iter().position(|x| x.0 == *reason) {
                        Some(k) => k,
                        None => {
                            notes.push((reason.clone(), Vec::new()));
                            notes.len() - 1
                        }
                    };
                    if !notes[k].1.contains(&run_label(i)) {
                        notes[k].1.push(run_label(i));
                    }
                    format!("— [{}]", k + 1)
                }
            });
        }
        for i in 1..runs {
            row.push(match (q.relative_difference[i], q.difference[i]) {
                (Some(r), _) => format!("{:+.2} %", 100.0 * r),
                (None, Some(d)) => format!("{:+}", show(d)),
                (None, None) if matches!(q.values[i], Cell::Text { .. }) => {
                    if q.values[i] == q.values[0] {
                        "same".into()
                    } else {
                        "differs".into()
                    }
                }
                _ => "—".into(),
            });
        }
        rows.push(row);
    }
    let mut out = aligned_table(&header, &rows);
    if !notes.is_empty() {
        out.push('\n');
        for (k, (reason, labels)) in notes.iter().enumerate() {
            out += &format!("[{}] {}: {reason}\n", k + 1, labels.join(", "));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn run(k: f64, lambda: Value) -> Value {
        json!({
            "porosity": 0.3,
            "permeability": {"k_m2": k, "k_mD": k / 9.869233e-16},
            "flow": [{"solver": "native", "iterations": 40}],
            "filtration": {
                "injected": 100, "exited": 60, "retained": 40, "in_flight": 0,
                "particle_solver": "native",
                "retention_by_mechanism": [
                    {"mechanism": "straining", "fraction": 0.25},
                    {"mechanism": "bridging", "fraction": 0.0},
                    {"mechanism": "deposition", "fraction": 0.75}],
                "lambda": {"effluent_per_m": lambda,
                    "lambda_of_sigma": {"fits": {"value": null, "reason": "too few windows"}}}
            },
            "timings_s": {"total": 2.0}
        })
    }

    fn row<'a>(q: &'a [Quantity], key: &str) -> &'a Quantity {
        q.iter().find(|q| q.key == key).unwrap()
    }

    #[test]
    fn values_differences_and_reasons() {
        let a = run(
            2e-12,
            json!({"value": 500.0, "low": 400.0, "high": 600.0, "count": 100}),
        );
        let b = run(2.5e-12, json!({"value": null, "reason": "no exit"}));
        let flow_only = json!({"permeability": {"k_m2": 3e-12}, "flow": [{"solver": "openfoam"}]});
        let q = compare_quantities(&[a.clone(), b, flow_only]);
        let k = row(&q, "permeability.k_m2");
        assert_eq!(k.values[1].value(), Some(2.5e-12));
        assert!((k.relative_difference[1].unwrap() - 0.25).abs() < 1e-12);
        assert!((k.relative_difference[2].unwrap() - 0.5).abs() < 1e-12);
        let l = row(&q, "filtration.lambda.effluent_per_m");
        assert_eq!(
            l.values[0],
            Cell::Number {
                value: 500.0,
                low: Some(400.0),
                high: Some(600.0)
            }
        );
        assert_eq!(l.values[1], Cell::missing("no exit"));
        assert_eq!(
            l.values[2],
            Cell::missing("flow-only run: results.json has no filtration section (no particles)")
        );
        assert_eq!(l.difference[1], None);
        let fit = row(&q, "filtration.lambda.lambda_of_sigma.fits.filling.lambda0");
        assert_eq!(
            fit.values[0],
            Cell::missing("filtration.lambda.lambda_of_sigma.fits: too few windows")
        );
        assert_eq!(row(&q, "straining").values[0].value(), Some(0.25));
        assert_eq!(row(&q, "retained / injected").values[0].value(), Some(0.4));
        assert_eq!(
            row(&q, "solvers").values[2],
            Cell::Text {
                text: "openfoam (flow only)".into()
            }
        );
        assert_eq!(
            row(&q, "timings_s.load").values[0],
            Cell::missing("timings_s has no 'load' (a run of another poretrap version, or another kind of run)")
        );
        // The same run twice: every difference is zero.
        let same = compare_quantities(&[a.clone(), a]);
        for q in &same {
            if q.values[0].value().is_some() {
                assert_eq!(q.difference[1], Some(0.0), "{}", q.key);
                assert_eq!(q.relative_difference[1], Some(0.0), "{}", q.key);
            }
        }
        let table = render_table(&same, 2);
        assert!(table.contains("| permeability k "), "{table}");
        assert!(table.contains("+0.00 %"), "{table}");
        assert!(
            table.contains("] A, B: filtration.lambda.lambda_of_sigma.fits: too few windows"),
            "{table}"
        );
    }

    #[test]
    fn tables_are_aligned_and_numbers_short() {
        let t = aligned_table(
            &["a".into(), "bb".into()],
            &[vec!["1234".into(), "x".into()]],
        );
        assert_eq!(t, "| a    | bb  |\n|------|-----|\n| 1234 | x   |\n");
        assert_eq!(show(6.289204319491326e-12), "6.2892e-12");
        assert_eq!(show(329.2516114307071), "329.25");
        assert_eq!(show(444.0), "444");
        assert_eq!(show(0.9822743157320881), "0.98227");
        assert_eq!(run_label(1), "B");
    }
}
