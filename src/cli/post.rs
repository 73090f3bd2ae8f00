//! `poretrap post RUN_DIR`.

use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A run folder written by `poretrap run` (finished or interrupted).
    run_dir: PathBuf,
}

/// `v` as printed with one decimal, without the "-0.0" of a value that rounds to zero.
fn tenths(v: f64) -> f64 {
    if v.abs() < 0.05 {
        0.0
    } else {
        v
    }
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
        Some(e) => format!(
            "{:.1} 1/m (95 %: {:.1} to {:.1})",
            tenths(e.value),
            tenths(e.low),
            tenths(e.high)
        ),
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

#[cfg(test)]
mod tests {
    #[test]
    fn a_lambda_that_rounds_to_zero_prints_without_a_sign() {
        assert_eq!(format!("{:.1}", super::tenths(-0.0)), "0.0");
        assert_eq!(format!("{:.1}", super::tenths(-0.04)), "0.0");
        assert_eq!(format!("{:.1}", super::tenths(-0.06)), "-0.1");
        assert_eq!(format!("{:.1}", super::tenths(294.04)), "294.0");
    }
}
