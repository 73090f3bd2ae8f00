//! `poretrap collect DIR`: the results of an exported sweep as one table.

use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The folder `poretrap export --to` wrote.
    dir: PathBuf,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let table = poretrap::pipeline::export::collect(&args.dir)?;
    let done = table
        .rows
        .iter()
        .filter(|r| r.contains(&"done".to_string()))
        .count();
    println!(
        "{} of {} variants have results; table in {} and {}",
        done,
        table.rows.len(),
        args.dir.join("collected.csv").display(),
        args.dir.join("collected.json").display()
    );
    Ok(ExitCode::SUCCESS)
}
