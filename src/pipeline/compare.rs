//! `poretrap compare RUN_A RUN_B ...`: read run folders written by `poretrap run` (any flow
//! and particle solver), compare them with [`crate::post::compare`] and
//! [`crate::post::compare_series`], and write compare.json, compare.md and the overlay plots
//! into the output folder (each file atomically).

use super::output::{write_atomic, write_json, write_plot};
use super::post_stage::{read_records, SAMPLE_FILE};
use crate::post::compare::{compare_quantities, render_table, run_label, Quantity};
use crate::post::compare_series::{compare_profiles, overlay_charts, ProfileComparison, Records};
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// How to compare.
#[derive(Clone, Debug)]
pub struct CompareOptions {
    /// Slices of the common retention profile.
    pub slices: usize,
    /// Bins of the overlaid effluent histories.
    pub effluent_bins: usize,
}

impl Default for CompareOptions {
    fn default() -> Self {
        CompareOptions {
            slices: 10,
            effluent_bins: 20,
        }
    }
}

/// compare.json → runs[].
#[derive(Debug, Serialize)]
pub struct RunEntry {
    pub label: String,
    pub folder: PathBuf,
    /// The scene name of results.json.
    pub name: String,
}

/// compare.json.
#[derive(Debug, Serialize)]
pub struct Comparison {
    /// Differences are of each run from this one (the first given).
    pub reference: String,
    pub runs: Vec<RunEntry>,
    pub quantities: Vec<Quantity>,
    pub retention_profile: ProfileComparison,
    /// Plots written (file stems under plots/), and those that could not be drawn.
    pub plots: Vec<String>,
    pub plots_skipped: Vec<(String, String)>,
}

/// results.json of a run folder, parsed; errors name the file.
fn read_results(dir: &Path) -> Result<serde_json::Value> {
    let path = dir.join("results.json");
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "{}: cannot read the results of the run (is {} a folder written by `poretrap run`?)",
            path.display(),
            dir.display()
        )
    })?;
    let value: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("{}: not valid JSON", path.display()))?;
    if !value.is_object() {
        bail!("{}: expected a JSON object", path.display());
    }
    Ok(value)
}

/// The records of a run folder; `Err(reason)` for a flow-only run, an error for broken records.
fn read_run_records(dir: &Path, results: &serde_json::Value) -> Result<Result<Records, String>> {
    if results.get("filtration").is_none() && !dir.join(SAMPLE_FILE).exists() {
        return Ok(Err("flow-only run: no particle records".into()));
    }
    let (sample, events, intervals) = read_records(dir)?;
    Ok(Ok(Records {
        sample,
        events,
        intervals,
    }))
}

/// Compare the runs in `dirs` (the first is the reference) and write the outputs into `out`.
/// Returns the comparison and the table as printed.
pub fn compare(
    dirs: &[PathBuf],
    out: &Path,
    options: &CompareOptions,
) -> Result<(Comparison, String)> {
    if dirs.len() < 2 {
        bail!("compare needs at least two run folders, got {}", dirs.len());
    }
    let mut results = Vec::new();
    let mut records = Vec::new();
    for d in dirs {
        let mut r = read_results(d)?;
        let rec = read_run_records(d, &r)?;
        // The sample description beside results.json (its clean-bed k0 is compared too).
        if let Ok(rec) = &rec {
            r["records"] = serde_json::json!({ "sample": serde_json::to_value(&rec.sample)? });
        }
        records.push(rec);
        results.push(r);
    }
    let names: Vec<String> = results
        .iter()
        .zip(dirs)
        .map(|(r, d)| {
            r.get("name")
                .and_then(|n| n.as_str())
                .map(str::to_string)
                .unwrap_or_else(|| d.display().to_string())
        })
        .collect();
    let quantities = compare_quantities(&results);
    let refs: Vec<Result<&Records, String>> = records
        .iter()
        .map(|r| r.as_ref().map_err(Clone::clone))
        .collect();
    let profiles = compare_profiles(&refs, options.slices);
    let legend: Vec<String> = dirs
        .iter()
        .zip(&names)
        .map(|(d, n)| format!("{n} ({})", d.display()))
        .collect();
    let charts = overlay_charts(&refs, &legend, &profiles, options.effluent_bins);
    let mut plots = Vec::new();
    let mut plots_skipped = Vec::new();
    for (name, chart) in &charts {
        match write_plot(&out.join("plots"), name, chart)? {
            Ok(()) => plots.push(name.to_string()),
            Err(why) => plots_skipped.push((name.to_string(), why)),
        }
    }
    if charts.is_empty() {
        plots_skipped.push((
            "retention_profile, effluent, permeability".into(),
            "no run has particle records".into(),
        ));
    }
    let comparison = Comparison {
        reference: run_label(0),
        runs: dirs
            .iter()
            .zip(&names)
            .enumerate()
            .map(|(i, (d, n))| RunEntry {
                label: run_label(i),
                folder: d.clone(),
                name: n.clone(),
            })
            .collect(),
        quantities,
        retention_profile: profiles,
        plots,
        plots_skipped,
    };
    let text = render_text(&comparison);
    write_json(&out.join("compare.json"), &comparison)?;
    write_atomic(&out.join("compare.md"), text.as_bytes())?;
    Ok((comparison, text))
}

/// The printed comparison: which run is which, the table, the profile difference, the plots.
fn render_text(c: &Comparison) -> String {
    let mut s = String::from("# poretrap compare\n\n");
    for r in &c.runs {
        s += &format!("- {}: {} ({})\n", r.label, r.name, r.folder.display());
    }
    s.push('\n');
    s += &render_table(&c.quantities, c.runs.len());
    let p = &c.retention_profile;
    s += &format!(
        "\nRetention profile σ(x), {} slices of each sample's length: L2 of the difference from A, against the L2 that counting noise alone gives (√Σ(sd_A² + sd_X²), sd = σ/√N per slice):\n\n",
        p.slices
    );
    for (i, r) in c.runs.iter().enumerate().skip(1) {
        s += &match (&p.difference[i], &p.missing[0], &p.missing[i]) {
            (Some(d), _, _) => format!(
                "- {}: L2 = {:.4e}, noise L2 = {:.4e}{}, χ² = {:.2} over {} slices\n",
                r.label,
                d.l2,
                d.l2_noise,
                d.l2_over_noise
                    .map(|x| format!(" (ratio {x:.2})"))
                    .unwrap_or_default(),
                d.chi2,
                d.dof
            ),
            (None, Some(why), _) => format!("- {}: — (A: {why})\n", r.label),
            (None, _, Some(why)) => format!("- {}: — ({why})\n", r.label),
            (None, None, None) => format!("- {}: —\n", r.label),
        };
    }
    if !c.plots.is_empty() {
        s += &format!(
            "\nPlots: {}\n",
            c.plots
                .iter()
                .map(|p| format!("plots/{p}.svg"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    for (name, why) in &c.plots_skipped {
        s += &format!("Not drawn: {name} ({why})\n");
    }
    s
}
