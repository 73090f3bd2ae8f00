//! `poretrap sweep MANIFEST --set key=v1,v2,... [--set ...] [--out DIR]`.

use anyhow::Context;
use poretrap::pipeline::plan::Plan;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The manifest (YAML).
    manifest: PathBuf,
    /// Sweep a manifest key over values: `--set particles.diameter=8um,12um` (a dotted key
    /// path, values as in the manifest, separated by commas outside brackets). Several --set
    /// give every combination.
    #[arg(long = "set", value_name = "KEY=V1,V2,...", required = true)]
    sets: Vec<String>,
    /// Folder of the variant folders v000, v001, ... (each run in <variant>/run/).
    #[arg(long, default_value = "sweep")]
    out: PathBuf,
}

/// A variant folder's plan.yaml read for a run (the image path made absolute).
pub fn load_plan(path: &Path) -> anyhow::Result<(Plan, String)> {
    let (loaded, yaml) = poretrap::manifest::from_path_for_run(path)?;
    Ok((loaded.plan, yaml))
}

/// `--set` arguments parsed.
pub fn parse_sets(sets: &[String]) -> anyhow::Result<Vec<(String, Vec<String>)>> {
    sets.iter()
        .map(|s| poretrap::hpc::sweep::parse_set(s))
        .collect::<Result<Vec<_>, _>>()
        .map_err(anyhow::Error::msg)
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let sets = parse_sets(&args.sets)?;
    let loaded = poretrap::manifest::from_path(&args.manifest)?;
    let variants = poretrap::manifest::overrides::variants(&loaded, &args.manifest, &sets)?;
    let command: Vec<String> = std::env::args().collect();
    let (runs, _) =
        poretrap::pipeline::sweep::run_sweep(&variants, &sets, &args.out, &load_plan, &command)
            .context("sweep")?;
    print!("{}", poretrap::pipeline::sweep::summary(&runs));
    let failed = runs.iter().filter(|r| r.outcome.is_err()).count();
    println!(
        "{} variants in {} ({} failed); every result in {}",
        runs.len(),
        args.out.display(),
        failed,
        args.out.join("collected.csv").display()
    );
    Ok(if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
