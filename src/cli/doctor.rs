//! `poretrap doctor`.

use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let reports = poretrap::doctor::survey();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&reports)?);
    } else {
        print!("{}", poretrap::doctor::render(&reports));
    }
    Ok(ExitCode::SUCCESS)
}
