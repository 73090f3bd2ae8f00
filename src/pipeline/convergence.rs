//! `poretrap convergence`: a sweep over the levels of one numerical setting, then the error of
//! each level against the finest (or a given analytic value) with [`crate::post::convergence`],
//! written as convergence.csv, convergence.json and the speed-against-error plot.

use super::output::{write_atomic, write_json, write_plot};
use super::plan::Plan;
use super::post_stage::read_records;
use super::sweep::{run_sweep, LoadPlan, SweepRun};
use crate::post::compare::{aligned_table, show};
use crate::post::convergence::{
    errors, reference, speed_error_chart, Cost, Level, LevelError, LevelResult, Reference,
    StudyQuantity,
};
use anyhow::Result;
use serde::Serialize;
use serde_json::Value;
use std::path::Path;

/// The numerical settings a convergence study can refine.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Study {
    /// image.downsample: voxels of the image per flow-grid voxel (1 is the image itself).
    FlowResolution,
    /// flow.refine: flow cells per voxel edge on the image's own geometry (flow-only runs).
    FlowRefine,
    /// particles.contact_step_fraction: the DEM contact step as a fraction of the contact time.
    DemStep,
    /// coupling.interval: time between drag exchanges and flow-update checks.
    CouplingInterval,
    /// coupling.flow_update: retained volume / pore volume between flow re-solves.
    FlowUpdateThreshold,
}

impl Study {
    /// The manifest key the study sets.
    pub fn key(self) -> &'static str {
        match self {
            Study::FlowResolution => "image.downsample",
            Study::FlowRefine => "flow.refine",
            Study::DemStep => "particles.contact_step_fraction",
            Study::CouplingInterval => "coupling.interval",
            Study::FlowUpdateThreshold => "coupling.flow_update",
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Study::FlowResolution => "flow-resolution",
            Study::FlowRefine => "flow-refine",
            Study::DemStep => "dem-step",
            Study::CouplingInterval => "coupling-interval",
            Study::FlowUpdateThreshold => "flow-update-threshold",
        }
    }

    /// Levels used without --levels (coupling-interval has none: its scale is the scene's).
    pub fn default_levels(self) -> Option<&'static [&'static str]> {
        match self {
            Study::FlowResolution => Some(&["1", "2", "3", "4"]),
            Study::FlowRefine => Some(&["1", "2", "3"]),
            Study::DemStep => Some(&["0.6", "0.3", "0.15", "0.075"]),
            Study::CouplingInterval => None,
            Study::FlowUpdateThreshold => Some(&["0.008", "0.004", "0.002", "0.001"]),
        }
    }

    /// The quantity whose error the plot shows unless another is asked for.
    pub fn default_quantity(self) -> StudyQuantity {
        match self {
            Study::FlowResolution | Study::FlowRefine => StudyQuantity::Permeability,
            _ => StudyQuantity::RetainedFraction,
        }
    }

    /// The level's setting in SI from its plan; smaller is finer.
    pub fn fineness(self, plan: &Plan) -> f64 {
        let p = plan.particles.as_ref();
        match self {
            Study::FlowResolution => plan.image.downsample as f64,
            // the cell edge in voxels: refine 4 is finer than 2
            Study::FlowRefine => 1.0 / plan.flow.refine as f64,
            Study::DemStep => p.map_or(f64::NAN, |p| p.dem.contact_step_fraction),
            Study::CouplingInterval => p.and_then(|p| p.interval).unwrap_or(f64::NAN),
            Study::FlowUpdateThreshold => p.map_or(f64::NAN, |p| p.flow_update),
        }
    }
}

/// convergence.json → levels[].
#[derive(Debug, Serialize)]
pub struct LevelRow {
    pub folder: String,
    #[serde(flatten)]
    pub level: Level,
    /// Error per quantity: permeability, retained-fraction, lambda, k-history.
    pub errors: Vec<(StudyQuantity, LevelError)>,
    /// On the Pareto front of the plotted quantity.
    pub pareto: bool,
}

/// convergence.json.
#[derive(Debug, Serialize)]
pub struct ConvergenceReport {
    pub study: Study,
    pub key: String,
    /// The key whose values are compared as separate series (`--compare`), if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub compare: Option<String>,
    pub quantity: StudyQuantity,
    pub reference: Option<Reference>,
    pub levels: Vec<LevelRow>,
    /// The plot written (plots/speed_error.svg|png), or why not.
    #[serde(serialize_with = "crate::post::convergence::value_or_reason")]
    pub plot: Result<String, String>,
}

/// What a level's run gave, from results.json and its interval table.
fn level_result(run: &SweepRun, results: &Value) -> LevelResult {
    let num = |path: &str| {
        path.split('.')
            .try_fold(results, |n, p| n.get(p))
            .and_then(Value::as_f64)
    };
    let lambda = match (
        num("filtration.lambda.effluent_per_m.value"),
        num("filtration.lambda.effluent_per_m.low"),
        num("filtration.lambda.effluent_per_m.high"),
    ) {
        (Some(v), Some(l), Some(h)) => Some((v, l, h)),
        _ => None,
    };
    let k_history = match read_records(&run.run_dir()) {
        Ok((sample, _, intervals)) if results.get("filtration").is_some() => {
            std::iter::once((0.0, 1.0))
                .chain(intervals.iter().map(|r| {
                    (
                        r.pore_volumes,
                        r.permeability_m2 / sample.clean_permeability_m2,
                    )
                }))
                .collect()
        }
        _ => Vec::new(),
    };
    LevelResult {
        k_m2: num("permeability.k_m2"),
        injected: num("filtration.injected").map(|v| v as u64),
        retained: num("filtration.retained").map(|v| v as u64),
        lambda_per_m: lambda,
        k_history,
    }
}

/// Run the levels (`variants` of `study.key()` with the fixed --set values), compute the errors
/// and write the report, table and plot into `out`. Returns the report and the printed table.
#[allow(clippy::too_many_arguments)]
pub fn run_study(
    study: Study,
    variants: &[super::export::Variant],
    sets: &[(String, Vec<String>)],
    out: &Path,
    load: LoadPlan,
    command: &[String],
    quantity: StudyQuantity,
    given_reference: Option<f64>,
    compare: Option<&str>,
) -> Result<(ConvergenceReport, String)> {
    let (runs, _) = run_sweep(variants, sets, out, load, command)?;
    let key = study.key();
    let value_of = |r: &SweepRun, key: &str| {
        r.values
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.clone())
    };
    let levels: Vec<Level> = runs
        .iter()
        .map(|r| Level {
            value: value_of(r, key).unwrap_or_default(),
            series: compare.and_then(|c| value_of(r, c)),
            fineness: study.fineness(&r.plan),
            wall_time_s: r.outcome.as_ref().ok().and(Some(r.wall_time_s)),
            cpu_time_s: r.outcome.as_ref().ok().and(Some(r.cpu_time_s)),
            result: r
                .outcome
                .as_ref()
                .map(|v| level_result(r, v))
                .map_err(Clone::clone),
        })
        .collect();
    let reference = reference(&levels, given_reference);
    let all_errors: Vec<Vec<LevelError>> = StudyQuantity::ALL
        .iter()
        .map(|&q| match &reference {
            Some(r) => errors(&levels, r, q),
            None => levels
                .iter()
                .map(|_| LevelError {
                    error: None,
                    noise: None,
                    reason: Some("no level ran: no reference".into()),
                })
                .collect(),
        })
        .collect();
    let qi = StudyQuantity::ALL
        .iter()
        .position(|&q| q == quantity)
        .unwrap_or(0);
    let title = format!("{}, error of {}", study.name(), quantity.name());
    // The plot against wall time (what a user waits) and against CPU time (steadier on a
    // shared machine); the Pareto column is the wall-time front.
    let mut plot = Err(
        "no level with a wall time and an error above 0 (the reference alone, or every run failed)"
            .to_string(),
    );
    let mut front = Vec::new();
    for (cost, name) in [(Cost::Wall, "speed_error"), (Cost::Cpu, "speed_error_cpu")] {
        let Some((chart, f)) = reference.as_ref().and_then(|r| {
            speed_error_chart(&title, key, &levels, &all_errors[qi], quantity, r, cost)
        }) else {
            continue;
        };
        let written = write_plot(&out.join("plots"), name, &chart)?;
        if cost == Cost::Wall {
            front = f;
            plot =
                written.map(|()| format!("plots/{name}.svg (CPU time: plots/speed_error_cpu.svg)"));
        }
    }
    let rows: Vec<LevelRow> = levels
        .into_iter()
        .enumerate()
        .map(|(i, level)| LevelRow {
            folder: runs[i]
                .folder
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            level,
            errors: StudyQuantity::ALL
                .iter()
                .zip(&all_errors)
                .map(|(&q, e)| (q, e[i].clone()))
                .collect(),
            pareto: front.contains(&i),
        })
        .collect();
    let report = ConvergenceReport {
        study,
        key: key.into(),
        compare: compare.map(str::to_string),
        quantity,
        reference,
        levels: rows,
        plot,
    };
    write_json(&out.join("convergence.json"), &report)?;
    write_atomic(&out.join("convergence.csv"), to_csv(&report).as_bytes())?;
    let text = render(&report);
    write_atomic(&out.join("convergence.md"), text.as_bytes())?;
    Ok((report, text))
}

fn opt(v: Option<f64>) -> String {
    v.map(|v| format!("{v:e}")).unwrap_or_default()
}

/// convergence.csv: one row per level.
fn to_csv(r: &ConvergenceReport) -> String {
    let series_column = r
        .compare
        .as_ref()
        .map(|c| format!("{c},"))
        .unwrap_or_default();
    let mut s = format!(
        "folder,{series_column}{},fineness,status,wall_time_s,cpu_time_s,k_m2,retained_fraction,lambda_effluent_per_m",
        r.key
    );
    for q in StudyQuantity::ALL {
        s += &format!(",error_{0},noise_{0}", q.name().replace('-', "_"));
    }
    s += ",pareto\n";
    for l in &r.levels {
        let res = l.level.result.as_ref().ok();
        let series = match (&r.compare, &l.level.series) {
            (Some(_), Some(v)) => format!("{v},"),
            (Some(_), None) => ",".into(),
            _ => String::new(),
        };
        s += &format!(
            "{},{series}{},{:e},{},{},{},{},{},{}",
            l.folder,
            l.level.value,
            l.level.fineness,
            if res.is_some() { "done" } else { "failed" },
            opt(l.level.wall_time_s),
            opt(l.level.cpu_time_s),
            opt(res.and_then(|x| x.k_m2)),
            opt(res.and_then(|x| x.scalar(StudyQuantity::RetainedFraction))),
            opt(res.and_then(|x| x.scalar(StudyQuantity::Lambda))),
        );
        for (_, e) in &l.errors {
            s += &format!(",{},{}", opt(e.error), opt(e.noise));
        }
        s += &format!(",{}\n", l.pareto);
    }
    s
}

/// The printed table and the reference.
fn render(r: &ConvergenceReport) -> String {
    let mut header = vec!["folder".to_string()];
    header.extend(r.compare.clone());
    header.extend([
        r.key.clone(),
        "wall time, s".into(),
        "CPU time, s".into(),
        "k, m²".into(),
        "retained / injected".into(),
        "λ effluent, 1/m".into(),
    ]);
    header.extend(
        StudyQuantity::ALL
            .iter()
            .map(|q| format!("error: {}", q.name())),
    );
    header.push("Pareto".into());
    let rows: Vec<Vec<String>> = r
        .levels
        .iter()
        .map(|l| {
            let res = l.level.result.as_ref().ok();
            let cell = |x: Option<f64>| x.map(show).unwrap_or_else(|| "—".into());
            let mut row = vec![l.folder.clone()];
            if r.compare.is_some() {
                row.push(l.level.series.clone().unwrap_or_default());
            }
            row.extend([
                l.level.value.clone(),
                cell(l.level.wall_time_s),
                cell(l.level.cpu_time_s),
                cell(res.and_then(|x| x.k_m2)),
                cell(res.and_then(|x| x.scalar(StudyQuantity::RetainedFraction))),
                cell(res.and_then(|x| x.scalar(StudyQuantity::Lambda))),
            ]);
            for (_, e) in &l.errors {
                row.push(match (e.error, e.noise) {
                    (Some(x), Some(n)) => format!("{x:.3e} (noise {n:.1e})"),
                    (Some(x), None) => format!("{x:.3e}"),
                    _ => "—".into(),
                });
            }
            row.push(if l.pareto {
                "yes".into()
            } else {
                String::new()
            });
            row
        })
        .collect();
    let mut s = format!(
        "# convergence: {} ({}), error of {}\n\n",
        r.study.name(),
        r.key,
        r.quantity.name()
    );
    s += &match &r.reference {
        Some(Reference::Finest(i)) => format!(
            "Reference: the finest level that ran{}, {} = {} ({}).\n\n",
            match (&r.compare, &r.levels[*i].level.series) {
                (Some(c), Some(v)) => format!(" of the series named last ({c} = {v})"),
                _ => String::new(),
            },
            r.key,
            r.levels[*i].level.value,
            r.levels[*i].folder
        ),
        Some(Reference::Given(v)) => format!("Reference: the given value {v:e}.\n\n"),
        None => "No reference: no level ran.\n\n".into(),
    };
    s += &aligned_table(&header, &rows);
    for l in &r.levels {
        if let Err(why) = &l.level.result {
            s += &format!("\n{} failed: {why}", l.folder);
        }
    }
    s += &match &r.plot {
        Ok(p) => format!("\nSpeed against error: {p}\n"),
        Err(why) => format!("\nNo speed-against-error plot: {why}\n"),
    };
    s
}
