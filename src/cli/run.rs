//! `poretrap run MANIFEST --out DIR`.

use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The manifest (YAML).
    manifest: PathBuf,
    /// Output folder (created; existing results in it are replaced).
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let mut loaded = poretrap::manifest::from_path(&args.manifest)?;
    // plan.yaml must rerun from anywhere: the image path becomes absolute.
    let image = loaded
        .plan
        .image
        .path
        .canonicalize()
        .unwrap_or_else(|_| loaded.plan.image.path.clone());
    loaded.manifest.image.path = image.display().to_string();
    let options = poretrap::pipeline::run::RunOptions {
        out: args.out.clone(),
        plan_yaml: poretrap::manifest::to_yaml(&loaded.manifest),
        command: std::env::args().collect(),
    };
    let results = poretrap::pipeline::run::run(&loaded.plan, &options)?;
    for k in &results.permeability_by_axis {
        println!("k_{} = {:.6e} m2 = {:.2} mD", k.axis, k.k_m2, k.k_md);
    }
    println!("results in {}", args.out.join("results.json").display());
    Ok(ExitCode::SUCCESS)
}
