//! `poretrap constitutive`: the grid of concentrations × Darcy velocities run as a sweep (one
//! variant folder each, `sweep::run_sweep`), each run's records turned into windows of T and
//! ⟨u c⟩ and the whole grid fitted and judged by [`crate::post::constitutive`]; written as
//! constitutive.json, constitutive.csv, windows.csv, constitutive.md and plots/ in the study
//! folder, every file through a temp name and a rename.

use super::output::{write_atomic, write_json, write_plot};
use super::post_stage::read_records;
use super::sweep::{run_sweep, LoadPlan};
use crate::post::constitutive::{run_entrapment, RunEntrapment};
use crate::post::constitutive_report::{lambda_chart, markdown, rate_chart, runs_csv, windows_csv};
use crate::post::constitutive_verdict::{study, ConstitutiveStudy};
use anyhow::{Context, Result};
use serde::Serialize;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The manifest keys of the grid: concentration, then velocity (the faster one in the sweep).
pub const CONCENTRATION_KEY: &str = "particles.concentration";
pub const VELOCITY_KEY: &str = "coupling.darcy_velocity";

/// One grid cell's run folder and its outcome.
pub struct CellRun {
    pub folder: PathBuf,
    pub concentration_text: String,
    pub velocity_text: String,
    /// results.json, or the error that stopped the run.
    pub outcome: Result<Value, String>,
}

/// constitutive.json.
#[derive(Serialize)]
pub struct ConstitutiveReport {
    #[serde(flatten)]
    pub study: ConstitutiveStudy,
    /// Runs that gave no records: folder and error.
    pub failed: Vec<(String, String)>,
    /// Plots written (plots/<stem>.svg|png) and those left out with the reason.
    pub plots: Vec<String>,
    pub skipped_plots: Vec<(String, String)>,
}

/// Run the grid (`variants` of the two keys, with any fixed --set values) into `out` and
/// analyse it. Returns the report and the printed text.
pub fn run_study(
    variants: &[super::export::Variant],
    sets: &[(String, Vec<String>)],
    out: &Path,
    load: LoadPlan,
    command: &[String],
    windows: usize,
) -> Result<(ConstitutiveReport, String)> {
    let (runs, _) = run_sweep(variants, sets, out, load, command)?;
    let value = |values: &[(String, String)], key: &str| {
        values
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.clone())
            .unwrap_or_default()
    };
    let cells: Vec<CellRun> = runs
        .into_iter()
        .map(|r| CellRun {
            concentration_text: value(&r.values, CONCENTRATION_KEY),
            velocity_text: value(&r.values, VELOCITY_KEY),
            folder: r.folder,
            outcome: r.outcome,
        })
        .collect();
    analyse(&cells, out, windows)
}

/// Analyse the variant folders a study already wrote into `out` (v000, v001, ... with
/// variant.json and run/), without running anything.
pub fn reanalyse(out: &Path, windows: usize) -> Result<(ConstitutiveReport, String)> {
    let mut folders: Vec<PathBuf> = std::fs::read_dir(out)
        .with_context(|| format!("{}: cannot list the study folder", out.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("variant.json").is_file())
        .collect();
    folders.sort();
    if folders.is_empty() {
        anyhow::bail!(
            "{}: no variant folder (v000, ... with variant.json): is this the --out of a `poretrap constitutive` run?",
            out.display()
        );
    }
    let mut cells = Vec::new();
    for folder in folders {
        let file = folder.join("variant.json");
        let v: Value = serde_json::from_str(
            &std::fs::read_to_string(&file)
                .with_context(|| format!("reading {}", file.display()))?,
        )
        .with_context(|| format!("{}: not JSON", file.display()))?;
        let set: Vec<(String, String)> = serde_json::from_value(v["set"].clone())
            .with_context(|| format!("{}: 'set' is not a list of [key, value]", file.display()))?;
        let find = |key: &str| {
            set.iter()
                .find(|(k, _)| k == key)
                .map(|(_, v)| v.clone())
                .ok_or_else(|| anyhow::anyhow!("{}: no {key} in 'set'", file.display()))
        };
        let results = folder.join("run/results.json");
        let outcome = std::fs::read_to_string(&results)
            .map_err(|e| format!("{}: {e}", results.display()))
            .and_then(|t| {
                serde_json::from_str(&t).map_err(|e| format!("{}: {e}", results.display()))
            });
        cells.push(CellRun {
            concentration_text: find(CONCENTRATION_KEY)?,
            velocity_text: find(VELOCITY_KEY)?,
            folder,
            outcome,
        });
    }
    analyse(&cells, out, windows)
}

/// Straining, bridging and deposition counts of a results.json.
fn mechanisms(results: &Value) -> Option<[u64; 3]> {
    let m = &results["filtration"]["mechanisms"];
    Some([
        m["straining"].as_u64()?,
        m["bridging"].as_u64()?,
        m["deposition"].as_u64()?,
    ])
}

fn analyse(cells: &[CellRun], out: &Path, windows: usize) -> Result<(ConstitutiveReport, String)> {
    let mut runs: Vec<RunEntrapment> = Vec::new();
    let mut failed = Vec::new();
    for c in cells {
        let name = c.folder.display().to_string();
        let records = c
            .outcome
            .as_ref()
            .map_err(Clone::clone)
            .and_then(|_| read_records(&c.folder.join("run")).map_err(|e| format!("{e:#}")));
        match records {
            Err(e) => failed.push((name, e)),
            Ok((sample, events, intervals)) => {
                let mut r = run_entrapment(
                    &sample,
                    &events,
                    &intervals,
                    windows,
                    &c.concentration_text,
                    &c.velocity_text,
                );
                let results = c.outcome.as_ref().ok();
                r.mechanisms = results.and_then(mechanisms);
                r.wall_time_s = results.and_then(|v| v["timings_s"]["total"].as_f64());
                runs.push(r);
            }
        }
    }
    let s = study(runs);
    let mut plots = Vec::new();
    let mut skipped = Vec::new();
    for (stem, chart) in [
        (
            "entrapment_rate",
            rate_chart(&s, "rate of entrapment T against the particle flux u c"),
        ),
        (
            "lambda_by_cell",
            lambda_chart(&s, "λ = T / (u c) of each cell"),
        ),
    ] {
        match chart.map(|c| write_plot(&out.join("plots"), stem, &c)) {
            Ok(Ok(Ok(()))) => plots.push(stem.to_string()),
            Ok(Ok(Err(why))) | Err(why) => skipped.push((stem.to_string(), why)),
            Ok(Err(e)) => return Err(e),
        }
    }
    let plot_refs: Vec<&str> = plots.iter().map(String::as_str).collect();
    let skipped_refs: Vec<(&str, String)> = skipped
        .iter()
        .map(|(p, w)| (p.as_str(), w.clone()))
        .collect();
    let mut text = markdown(&s, &plot_refs, &skipped_refs);
    for (folder, why) in &failed {
        text += &format!("\n{folder} failed: {why}\n");
    }
    write_atomic(&out.join("constitutive.csv"), runs_csv(&s).as_bytes())?;
    write_atomic(&out.join("windows.csv"), windows_csv(&s).as_bytes())?;
    write_atomic(&out.join("constitutive.md"), text.as_bytes())?;
    let report = ConstitutiveReport {
        study: s,
        failed,
        plots,
        skipped_plots: skipped,
    };
    write_json(&out.join("constitutive.json"), &report)?;
    Ok((report, text))
}
