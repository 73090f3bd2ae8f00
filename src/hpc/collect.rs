//! `poretrap collect`: one table of a sweep's results, a row per variant, the swept values as
//! the first columns, then every scalar of results.json (dotted key paths; wall-time fields,
//! which differ run to run, and per-axis lists left out).

use serde_json::{Map, Value};

/// One variant as found on disk.
#[derive(Clone, Debug)]
pub struct Row {
    pub folder: String,
    /// (swept key, value as written).
    pub values: Vec<(String, String)>,
    /// Parsed results.json; `None` when the run has not finished (no results.json).
    pub results: Option<Value>,
}

/// The collected table.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    pub columns: Vec<String>,
    /// Cells as text ("" where a variant has no value).
    pub rows: Vec<Vec<String>>,
}

/// Scalars of a results.json object under dotted names, in file order.
pub fn flatten(v: &Value) -> Vec<(String, Value)> {
    fn walk(prefix: &str, v: &Value, out: &mut Vec<(String, Value)>) {
        match v {
            Value::Object(map) => {
                for (k, x) in map {
                    if k == "timings_s" || k == "time_s" {
                        continue;
                    }
                    let name = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&name, x, out);
                }
            }
            Value::Array(_) => {}
            other => out.push((prefix.to_string(), other.clone())),
        }
    }
    let mut out = Vec::new();
    walk("", v, &mut out);
    out
}

fn cell(v: &Value) -> String {
    match v {
        Value::Null => String::new(),
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// The table: variant, swept keys, status, then the union of result columns.
pub fn table(rows: &[Row]) -> Table {
    let mut swept: Vec<String> = Vec::new();
    let mut result_cols: Vec<String> = Vec::new();
    let flat: Vec<Vec<(String, Value)>> = rows
        .iter()
        .map(|r| r.results.as_ref().map(flatten).unwrap_or_default())
        .collect();
    for r in rows {
        for (k, _) in &r.values {
            if !swept.contains(k) {
                swept.push(k.clone());
            }
        }
    }
    for f in &flat {
        for (k, _) in f {
            if !result_cols.contains(k) {
                result_cols.push(k.clone());
            }
        }
    }
    let mut columns = vec!["variant".to_string()];
    columns.extend(swept.iter().cloned());
    columns.push("status".into());
    columns.extend(result_cols.iter().cloned());
    let out = rows
        .iter()
        .zip(&flat)
        .map(|(r, f)| {
            let mut line = vec![r.folder.clone()];
            for k in &swept {
                line.push(
                    r.values
                        .iter()
                        .find(|(x, _)| x == k)
                        .map(|(_, v)| v.clone())
                        .unwrap_or_default(),
                );
            }
            line.push(
                if r.results.is_some() {
                    "done"
                } else {
                    "missing"
                }
                .into(),
            );
            for k in &result_cols {
                line.push(
                    f.iter()
                        .find(|(x, _)| x == k)
                        .map(|(_, v)| cell(v))
                        .unwrap_or_default(),
                );
            }
            line
        })
        .collect();
    Table { columns, rows: out }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

pub fn to_csv(t: &Table) -> String {
    let mut s = String::new();
    let line = |cells: &[String]| -> String {
        let v: Vec<String> = cells.iter().map(|c| csv_field(c)).collect();
        v.join(",") + "\n"
    };
    s += &line(&t.columns);
    for r in &t.rows {
        s += &line(r);
    }
    s
}

/// JSON: one object per variant with its swept values (`set`), status and the flat results.
pub fn to_json(rows: &[Row]) -> Value {
    Value::Array(
        rows.iter()
            .map(|r| {
                let mut o = Map::new();
                o.insert("variant".into(), Value::String(r.folder.clone()));
                let set: Map<String, Value> = r
                    .values
                    .iter()
                    .map(|(k, v)| (k.clone(), Value::String(v.clone())))
                    .collect();
                o.insert("set".into(), Value::Object(set));
                o.insert(
                    "status".into(),
                    Value::String(
                        if r.results.is_some() {
                            "done"
                        } else {
                            "missing"
                        }
                        .into(),
                    ),
                );
                let res: Map<String, Value> = r
                    .results
                    .as_ref()
                    .map(flatten)
                    .unwrap_or_default()
                    .into_iter()
                    .collect();
                o.insert("results".into(), Value::Object(res));
                Value::Object(o)
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn swept_values_come_first_and_missing_runs_are_marked() {
        let rows = vec![
            Row {
                folder: "v000".into(),
                values: vec![("flow.axis".into(), "x".into())],
                results: Some(serde_json::json!({
                    "name": "a, b",
                    "permeability": { "k_m2": 1.5e-12, "axis": "x" },
                    "flow": [{ "iterations": 3 }],
                    "timings_s": { "total": 2.0 }
                })),
            },
            Row {
                folder: "v001".into(),
                values: vec![("flow.axis".into(), "y".into())],
                results: None,
            },
        ];
        let t = table(&rows);
        assert_eq!(
            to_csv(&t),
            "variant,flow.axis,status,name,permeability.axis,permeability.k_m2\n\
             v000,x,done,\"a, b\",x,1.5e-12\n\
             v001,y,missing,,,\n"
        );
        let j = to_json(&rows);
        assert_eq!(j[0]["results"]["permeability.k_m2"], 1.5e-12);
        assert_eq!(j[1]["status"], "missing");
    }
}
