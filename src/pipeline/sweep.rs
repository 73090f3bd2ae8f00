//! `poretrap sweep`: the variants of `--set key=v1,v2,...` run here, one after the other. The
//! folders are the ones `poretrap export` writes (v000, v001, ... with plan.yaml, the image,
//! run.sh, job.sbatch; the same folders could go to SLURM instead), each run goes into
//! `<variant>/run/` as `run.sh` would put it, and `poretrap collect`'s table gathers them.

use super::export::{collect, export, Variant};
use super::output::write_atomic;
use super::plan::Plan;
use super::run::{run, RunOptions};
use crate::hpc::collect::Table;
use crate::post::compare::{aligned_table, show};
use anyhow::{bail, Result};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Loads a variant folder's plan.yaml for a run: the plan, and the plan.yaml text the run
/// writes (image path made absolute). Given by the caller, which knows manifests.
pub type LoadPlan<'a> = &'a dyn Fn(&Path) -> Result<(Plan, String)>;

/// One variant after its run.
#[derive(Clone, Debug)]
pub struct SweepRun {
    pub folder: PathBuf,
    /// (key, value) per swept key.
    pub values: Vec<(String, String)>,
    /// The plan the run used.
    pub plan: Plan,
    /// Wall time of the run, s.
    pub wall_time_s: f64,
    /// CPU time of the run (user + system, every thread and finished child process), s: on a
    /// shared machine a steadier cost than the wall time.
    pub cpu_time_s: f64,
    /// results.json of the run, or the error that stopped it (also in `<variant>/error.txt`).
    pub outcome: Result<Value, String>,
}

impl SweepRun {
    /// The run's output folder.
    pub fn run_dir(&self) -> PathBuf {
        self.folder.join("run")
    }
}

/// Write the variant folders into `out` and run each; a failed variant does not stop the
/// others. Returns the runs and the collected table (`out/collected.csv`, `collected.json`).
pub fn run_sweep(
    variants: &[Variant],
    sets: &[(String, Vec<String>)],
    out: &Path,
    load: LoadPlan,
    command: &[String],
) -> Result<(Vec<SweepRun>, Table)> {
    if sets.is_empty() {
        bail!("sweep: nothing to sweep; give at least one --set key=v1,v2,...");
    }
    let folders = export(variants, sets, out)?;
    let mut runs = Vec::new();
    for (v, folder) in variants.iter().zip(folders) {
        let set: Vec<String> = v.values.iter().map(|(k, x)| format!("{k}={x}")).collect();
        eprintln!("variant {} ({}): running", folder.display(), set.join(", "));
        let start = Instant::now();
        let cpu_start = cpu_time_s();
        let plan_file = folder.join("plan.yaml");
        let error_file = folder.join("error.txt");
        let (plan, outcome) = match load(&plan_file) {
            Err(e) => (v.plan.clone(), Err(format!("{e:#}"))),
            Ok((plan, plan_yaml)) => {
                let options = RunOptions {
                    out: folder.join("run"),
                    plan_yaml,
                    command: command.to_vec(),
                    checkpoint_every_s: 300.0,
                    resume: false,
                    // the sweep wrote this variant's folder afresh: its run folder is the sweep's
                    force: true,
                };
                // The results as written (what compare and collect read back).
                let written = folder.join("run/results.json");
                let outcome = run(&plan, &options)
                    .and_then(|_| {
                        let text = std::fs::read_to_string(&written)?;
                        Ok(serde_json::from_str(&text)?)
                    })
                    .map_err(|e| format!("{e:#}"));
                (plan, outcome)
            }
        };
        match &outcome {
            Err(e) => {
                eprintln!("variant {}: failed: {e}", folder.display());
                write_atomic(&error_file, format!("{e}\n").as_bytes())?;
            }
            Ok(_) if error_file.exists() => std::fs::remove_file(&error_file)?,
            Ok(_) => {}
        }
        runs.push(SweepRun {
            folder,
            values: v.values.clone(),
            plan,
            wall_time_s: start.elapsed().as_secs_f64(),
            cpu_time_s: cpu_time_s() - cpu_start,
            outcome,
        });
    }
    let table = collect(out)?;
    Ok((runs, table))
}

/// CPU time of this process and its waited-for children so far (getrusage), s.
pub fn cpu_time_s() -> f64 {
    let seconds = |who: libc::c_int| {
        // SAFETY: getrusage fills the zeroed struct it is given; no other memory is touched.
        let mut u: libc::rusage = unsafe { std::mem::zeroed() };
        if unsafe { libc::getrusage(who, &mut u) } != 0 {
            return 0.0;
        }
        let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
        t(u.ru_utime) + t(u.ru_stime)
    };
    seconds(libc::RUSAGE_SELF) + seconds(libc::RUSAGE_CHILDREN)
}

/// The printed summary: variant, swept values, status, wall time, k, retained fraction, λ
/// from the effluent, β (a value a run does not have is "—").
pub fn summary(runs: &[SweepRun]) -> String {
    let keys: Vec<String> = runs
        .first()
        .map(|r| r.values.iter().map(|(k, _)| k.clone()).collect())
        .unwrap_or_default();
    let mut header = vec!["variant".to_string()];
    header.extend(keys.iter().cloned());
    header.extend(
        [
            "status",
            "wall time, s",
            "CPU time, s",
            "k, m²",
            "retained / injected",
            "λ effluent, 1/m",
            "β",
        ]
        .map(String::from),
    );
    let at = |v: &Value, path: &str| {
        path.split('.')
            .try_fold(v, |n, p| n.get(p))
            .and_then(Value::as_f64)
    };
    let cell = |x: Option<f64>| x.map(show).unwrap_or_else(|| "—".into());
    let rows: Vec<Vec<String>> = runs
        .iter()
        .map(|r| {
            let mut row = vec![r
                .folder
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()];
            row.extend(r.values.iter().map(|(_, v)| v.clone()));
            match &r.outcome {
                Err(_) => {
                    row.push("failed (error.txt)".into());
                    row.push(show(r.wall_time_s));
                    row.push(show(r.cpu_time_s));
                }
                Ok(v) => {
                    row.push("done".into());
                    row.push(show(r.wall_time_s));
                    row.push(show(r.cpu_time_s));
                    row.push(cell(at(v, "permeability.k_m2")));
                    let fraction =
                        match (at(v, "filtration.retained"), at(v, "filtration.injected")) {
                            (Some(r), Some(n)) if n > 0.0 => Some(r / n),
                            _ => None,
                        };
                    row.push(cell(fraction));
                    row.push(cell(at(v, "filtration.lambda.effluent_per_m.value")));
                    row.push(cell(at(v, "filtration.lambda.beta.beta")));
                }
            }
            row
        })
        .collect();
    aligned_table(&header, &rows)
}
