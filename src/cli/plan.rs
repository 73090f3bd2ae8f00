//! `poretrap plan MANIFEST`.

use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The manifest (YAML); with a particles section, the particle physics choices too.
    manifest: PathBuf,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let loaded = poretrap::manifest::from_path(&args.manifest)?;
    let plan = poretrap::pipeline::scene_plan::scene_plan(&loaded.plan)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&plan)?);
    } else {
        print!("{}", poretrap::pipeline::scene_plan::render(&plan));
    }
    Ok(ExitCode::SUCCESS)
}
