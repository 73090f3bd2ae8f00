//! Whether the λ estimators agree within their intervals, said one sentence per estimator.
//! Two estimates agree when each value lies inside the other's 95 % interval; they overlap when
//! only their intervals overlap; otherwise they disagree.

use super::found::Found;
use super::lambda::Estimate;
use serde::Serialize;

/// How two estimates relate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Relation {
    /// Each value inside the other's interval.
    Agree,
    /// The intervals overlap, but a value lies outside the other's interval.
    Overlap,
    /// Disjoint intervals.
    Disagree,
}

pub fn relation(a: &Estimate, b: &Estimate) -> Relation {
    let inside = |v: f64, e: &Estimate| e.low <= v && v <= e.high;
    if inside(a.value, b) && inside(b.value, a) {
        Relation::Agree
    } else if a.low <= b.high && b.low <= a.high {
        Relation::Overlap
    } else {
        Relation::Disagree
    }
}

/// One estimator against the others (results.json → lambda.agreement).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Agreement {
    pub estimator: String,
    pub agrees_with: Vec<String>,
    pub overlaps: Vec<String>,
    pub disagrees_with: Vec<String>,
    pub sentence: String,
}

/// "a", "a and b", "a, b and c".
fn list(names: &[String]) -> String {
    match names {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} and {last}", init.join(", ")),
    }
}

/// One [`Agreement`] per named estimate, in order; a missing estimate gets its reason.
pub fn agreement(named: &[(&str, &Found<Estimate>)]) -> Vec<Agreement> {
    named
        .iter()
        .map(|&(name, found)| {
            let Some(a) = found.value() else {
                return Agreement {
                    estimator: name.into(),
                    agrees_with: vec![],
                    overlaps: vec![],
                    disagrees_with: vec![],
                    sentence: format!(
                        "{}: no estimate ({}).",
                        capitalised(name),
                        found.reason().unwrap_or("")
                    ),
                };
            };
            let (mut agree, mut overlap, mut disagree) = (vec![], vec![], vec![]);
            for &(other, f) in named {
                let Some(b) = f.value().filter(|_| other != name) else {
                    continue;
                };
                match relation(a, b) {
                    Relation::Agree => agree.push(other.to_string()),
                    Relation::Overlap => overlap.push(other.to_string()),
                    Relation::Disagree => disagree.push(other.to_string()),
                }
            }
            let mut parts = Vec::new();
            if !agree.is_empty() {
                parts.push(format!(
                    "agrees with {} (each value inside the other's interval)",
                    list(&agree)
                ));
            }
            if !overlap.is_empty() {
                parts.push(format!(
                    "only overlaps {} (a value outside the other's interval)",
                    list(&overlap)
                ));
            }
            if !disagree.is_empty() {
                parts.push(format!(
                    "disagrees with {} (disjoint intervals)",
                    list(&disagree)
                ));
            }
            let verdict = if parts.is_empty() {
                "has no other estimate to compare with".to_string()
            } else {
                list(&parts)
            };
            Agreement {
                estimator: name.into(),
                sentence: format!(
                    "{}, {:.0} /m (95 %: {:.0} – {:.0}), {verdict}.",
                    capitalised(name),
                    a.value,
                    a.low,
                    a.high
                ),
                agrees_with: agree,
                overlaps: overlap,
                disagrees_with: disagree,
            }
        })
        .collect()
}

fn capitalised(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().chain(c).collect(),
        None => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn e(value: f64, low: f64, high: f64) -> Found<Estimate> {
        Found::Value(Estimate {
            value,
            low,
            high,
            count: 1,
        })
    }

    #[test]
    fn relations_and_sentences() {
        let a = e(265.0, 225.0, 313.0);
        let b = e(271.0, 229.0, 320.0);
        let c = e(340.0, 300.0, 380.0);
        let d = e(2483.0, 1000.0, 4000.0);
        let m: Found<Estimate> = Found::missing("too few slices".into());
        let out = agreement(&[
            ("effluent", &a),
            ("path length", &b),
            ("rates", &c),
            ("profile likelihood", &d),
            ("profile slope", &m),
        ]);
        assert_eq!(
            out[0].sentence,
            "Effluent, 265 /m (95 %: 225 – 313), agrees with path length (each value inside the other's interval), only overlaps rates (a value outside the other's interval) and disagrees with profile likelihood (disjoint intervals)."
        );
        assert_eq!(out[2].overlaps, vec!["effluent", "path length"]);
        assert_eq!(
            out[3].disagrees_with,
            vec!["effluent", "path length", "rates"]
        );
        assert_eq!(
            out[4].sentence,
            "Profile slope: no estimate (too few slices)."
        );
        assert_eq!(
            relation(a.value().unwrap(), b.value().unwrap()),
            Relation::Agree
        );
    }
}
