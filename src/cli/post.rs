//! `poretrap post RUN_DIR`.

use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A run folder written by `poretrap run` (finished or interrupted).
    run_dir: PathBuf,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    // The post settings come from the run's resolved manifest, when it has one.
    let plan_yaml = args.run_dir.join("plan.yaml");
    let settings = if plan_yaml.is_file() {
        poretrap::manifest::from_path(&plan_yaml)?.plan.post
    } else {
        poretrap::post::analysis::PostSettings::default()
    };
    let f = poretrap::pipeline::post_stage::post_process(&args.run_dir, &settings)?;
    let show = |e: &poretrap::post::found::Found<poretrap::post::lambda::Estimate>| match e.value()
    {
        Some(e) => format!("{:.1} 1/m (95 %: {:.1} to {:.1})", e.value, e.low, e.high),
        None => format!("none ({})", e.reason().unwrap_or("")),
    };
    println!(
        "injected {}, exited {}, retained {}, in flight {}",
        f.injected, f.exited, f.retained, f.in_flight
    );
    println!(
        "lambda from the effluent: {}",
        show(&f.lambda.effluent_per_m)
    );
    println!(
        "lambda from the path length: {}",
        show(&f.lambda.path_length_per_m)
    );
    println!("lambda from the rates: {}", show(&f.lambda.rate_per_m));
    println!("lambda from the profile: {}", show(&f.lambda.profile_per_m));
    println!("report in {}", args.run_dir.join("report.md").display());
    Ok(ExitCode::SUCCESS)
}
