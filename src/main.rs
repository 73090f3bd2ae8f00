//! The `poretrap` command line: argument definitions and one call into the library each.

mod cli;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Pore-scale simulation of particle filtration in rocks from microCT images.
#[derive(Parser, Debug)]
#[command(name = "poretrap", version, about, long_about = None)]
struct Cli {
    /// No progress bars.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run the pipeline of a manifest and write its results into --out.
    Run(cli::run::Args),
    /// Recompute λ, λ(σ), β, plots, report.md and the core prediction from a run folder's records.
    Post(cli::post::Args),
    /// Compare run folders side by side: one table, compare.json and overlay plots.
    Compare(cli::compare::Args),
    /// Run the variants of --set sweeps here, one folder each, and print their summary.
    Sweep(cli::sweep::Args),
    /// Whether T = λ(σ) u c: a grid of concentrations × Darcy velocities, λ of each, the fit of
    /// T against u c, plots, tables and a verdict.
    Constitutive(cli::constitutive::Args),
    /// Error against the finest level and wall time of a numerical setting's levels.
    Convergence(cli::convergence::Args),
    /// Write self-contained case folders and SLURM jobs (one per variant of a --set sweep).
    Export(cli::export::Args),
    /// Gather the results of an exported sweep into one table (CSV + JSON).
    Collect(cli::collect::Args),
    /// Print the physics a particle scene needs, each choice with the number behind it.
    Plan(cli::plan::Args),
    /// Validate a manifest and the image it names; print the resolved plan's summary.
    Check(cli::check::Args),
    /// Porosity, connectivity, percolation and percolation diameters of an image.
    Inspect(cli::inspect::Args),
    /// Write a synthetic geometry (sphere arrays, ducts, tubes, packs) as a MetaImage.
    Generate(cli::generate::Args),
    /// Which external solvers are installed, with versions.
    Doctor(cli::doctor::Args),
    /// Print the JSON Schema of the manifest (for editors).
    Schema,
    /// Internal: serve LIGGGHTS to a poretrap run over stdin/stdout (started by poretrap itself).
    #[command(hide = true)]
    LiggghtsWorker,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    poretrap::progress::set_quiet(cli.quiet);
    let result = match cli.command {
        Command::Run(a) => cli::run::run(a),
        Command::Check(a) => cli::check::run(a),
        Command::Post(a) => cli::post::run(a),
        Command::Compare(a) => cli::compare::run(a),
        Command::Sweep(a) => cli::sweep::run(a),
        Command::Convergence(a) => cli::convergence::run(a),
        Command::Constitutive(a) => cli::constitutive::run(a),
        Command::Export(a) => cli::export::run(a),
        Command::Collect(a) => cli::collect::run(a),
        Command::Plan(a) => cli::plan::run(a),
        Command::Inspect(a) => cli::inspect::run(a),
        Command::Generate(a) => cli::generate::run(a),
        Command::Doctor(a) => cli::doctor::run(a),
        Command::LiggghtsWorker => {
            let code = poretrap::liggghts::worker::serve();
            poretrap::liggghts::worker::flush_c_stdio();
            Ok(ExitCode::from(code as u8))
        }
        Command::Schema => {
            println!("{}", poretrap::manifest::json_schema());
            Ok(ExitCode::SUCCESS)
        }
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", error_chain(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes joined by ": ", each cause once: an error whose message already
/// quotes its source (thiserror's `{source}`) does not print that source again.
fn error_chain(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let cause = cause.to_string();
        if !text.contains(&cause) {
            text.push_str(": ");
            text.push_str(&cause);
        }
    }
    text
}
