//! `poretrap compare RUN_A RUN_B [...] [--out DIR]`.

use poretrap::pipeline::compare::{compare, CompareOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Run folders written by `poretrap run` (any flow and particle solvers); the first is the
    /// reference the differences are taken from.
    #[arg(required = true, num_args = 2..)]
    runs: Vec<PathBuf>,
    /// Folder for compare.json, compare.md and plots/ (created).
    #[arg(long, default_value = "compare")]
    out: PathBuf,
    /// Slices of the common retention profile σ(x).
    #[arg(long, default_value_t = 10)]
    slices: usize,
    /// Bins of the overlaid effluent histories.
    #[arg(long, default_value_t = 20)]
    effluent_bins: usize,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let options = CompareOptions {
        slices: args.slices,
        effluent_bins: args.effluent_bins,
    };
    let (_, text) = compare(&args.runs, &args.out, &options)?;
    print!("{text}");
    println!(
        "comparison in {} and {}",
        args.out.join("compare.json").display(),
        args.out.join("compare.md").display()
    );
    Ok(ExitCode::SUCCESS)
}
