//! `poretrap export MANIFEST --to DIR [--scheduler slurm] [--set key=v1,v2 ...]`.

use std::path::PathBuf;
use std::process::ExitCode;

/// Batch schedulers export can write jobs for.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default)]
pub enum Scheduler {
    #[default]
    Slurm,
}

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The manifest (YAML).
    manifest: PathBuf,
    /// Folder to write: the case folder, or for a sweep one folder per variant plus the job array.
    #[arg(long)]
    to: PathBuf,
    /// Batch scheduler of the job scripts.
    #[arg(long, value_enum, default_value_t = Scheduler::Slurm)]
    scheduler: Scheduler,
    /// Sweep a manifest key over values: `--set particles.diameter=8um,12um` (a dotted key
    /// path, values as in the manifest, comma-separated). Several --set give every combination.
    #[arg(long = "set", value_name = "KEY=V1,V2,...")]
    sets: Vec<String>,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let Scheduler::Slurm = args.scheduler;
    let sets = args
        .sets
        .iter()
        .map(|s| poretrap::hpc::sweep::parse_set(s))
        .collect::<Result<Vec<_>, _>>()
        .map_err(anyhow::Error::msg)?;
    let loaded = poretrap::manifest::from_path(&args.manifest)?;
    let variants = poretrap::manifest::overrides::variants(&loaded, &args.manifest, &sets)?;
    let folders = poretrap::pipeline::export::export(&variants, &sets, &args.to)?;
    if sets.is_empty() {
        println!(
            "case folder {}: run it with `sbatch job.sbatch` (or ./run.sh) from there",
            args.to.display()
        );
    } else {
        println!(
            "{} variants in {}: submit the job array with `sbatch sweep.sbatch` from there, then `poretrap collect {}`",
            folders.len(),
            args.to.display(),
            args.to.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
