//! `poretrap constitutive MANIFEST --concentrations C1,C2,... --velocities U1,U2,...
//! [--set key=value ...] [--windows N] [--out DIR] [--no-run]`.

use anyhow::bail;
use poretrap::pipeline::constitutive::{reanalyse, run_study, CONCENTRATION_KEY, VELOCITY_KEY};
use poretrap::units::{parse_quantity, Kind};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The manifest (YAML): one rock and one particle size (in the straining / bridging regime,
    /// `poretrap plan` gives d/d_perc); its concentration and Darcy velocity are replaced by
    /// the grid's. Not needed with --no-run.
    #[arg(required_unless_present = "no_run")]
    manifest: Option<PathBuf>,
    /// Injected volume concentrations, comma-separated, as in a manifest: 0.005,0.01 or
    /// "0.5 %,1 %" (at least two).
    #[arg(long, value_name = "C1,C2,...", required_unless_present = "no_run")]
    concentrations: Option<String>,
    /// Darcy velocities, comma-separated, with units: "0.25 mm/s,0.5 mm/s" (at least two).
    #[arg(long, value_name = "U1,U2,...", required_unless_present = "no_run")]
    velocities: Option<String>,
    /// Other manifest values fixed for every run (`--set coupling.pore_volumes=3`); one value
    /// each.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Windows of time per run, over the record up to one pore volume before its end.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=100))]
    windows: u32,
    /// Study folder: the variant folders v000, v001, ... (each run in <variant>/run/),
    /// constitutive.json / .csv / .md, windows.csv and plots/.
    #[arg(long, default_value = "constitutive")]
    out: PathBuf,
    /// Analyse the variant folders already in --out instead of running the grid (after a
    /// change of --windows, or of the analysis); the manifest and the grid options are then
    /// not used.
    #[arg(long)]
    no_run: bool,
}

/// The values of a grid option: split at commas, each parsed as `kind` and checked by `ok`
/// (`what` names the accepted range); at least two, all distinct.
pub fn grid_values(
    option: &str,
    text: &str,
    kind: Kind,
    ok: impl Fn(f64) -> bool,
    what: &str,
    example: &str,
) -> anyhow::Result<Vec<String>> {
    let items: Vec<String> = text.split(',').map(|s| s.trim().to_string()).collect();
    if items.iter().any(String::is_empty) {
        bail!("{option} '{text}': empty value in the list");
    }
    let mut si: Vec<(f64, &String)> = Vec::new();
    for item in &items {
        let v = parse_quantity(item, kind).map_err(|e| anyhow::anyhow!("{option}: {e}"))?;
        if !ok(v) {
            bail!("{option}: expected {what}, got '{item}'");
        }
        if let Some((_, same)) = si.iter().find(|(w, _)| (w - v).abs() <= 1e-12 * v.abs()) {
            bail!("{option}: '{same}' and '{item}' are the same value; the grid needs distinct values");
        }
        si.push((v, item));
    }
    if items.len() < 2 {
        bail!("{option}: expected at least two values separated by commas, such as {example}, got '{text}'");
    }
    Ok(items)
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let windows = args.windows as usize;
    if args.no_run {
        let (report, text) = reanalyse(&args.out, windows)?;
        print!("{text}");
        return Ok(if report.failed.is_empty() {
            ExitCode::SUCCESS
        } else {
            ExitCode::FAILURE
        });
    }
    // clap requires these without --no-run.
    let (Some(manifest), Some(concentrations), Some(velocities)) =
        (&args.manifest, &args.concentrations, &args.velocities)
    else {
        bail!("constitutive: give the manifest, --concentrations and --velocities (or --no-run)");
    };
    let concentrations = grid_values(
        "--concentrations",
        concentrations,
        Kind::Dimensionless,
        |c| c > 0.0 && c < 1.0,
        "volume fractions above 0 and below 1 (such as 0.005 or '0.5 %')",
        "0.005,0.01,0.02,0.04",
    )?;
    let velocities = grid_values(
        "--velocities",
        velocities,
        Kind::Velocity,
        |u| u > 0.0,
        "positive Darcy velocities (such as '0.5 mm/s')",
        "'0.25 mm/s,0.5 mm/s,1 mm/s'",
    )?;
    let mut sets = super::sweep::parse_sets(&args.sets)?;
    for (key, values) in &sets {
        if key == CONCENTRATION_KEY {
            bail!("--set {key}: that is the studied concentration; give its values with --concentrations");
        }
        if key == VELOCITY_KEY {
            bail!("--set {key}: that is the studied Darcy velocity; give its values with --velocities");
        }
        if values.len() != 1 {
            bail!(
                "--set {key}: the constitutive study fixes other keys to one value each, got {} values (sweep them with `poretrap sweep`)",
                values.len()
            );
        }
    }
    let loaded = poretrap::manifest::from_path(manifest)?;
    if loaded.plan.particles.is_none() {
        bail!(
            "{}: no particles section: the constitutive study injects particles (give particles.diameter and particles.concentration)",
            manifest.display()
        );
    }
    sets.push((CONCENTRATION_KEY.to_string(), concentrations));
    sets.push((VELOCITY_KEY.to_string(), velocities));
    let variants = poretrap::manifest::overrides::variants(&loaded, manifest, &sets)?;
    let command: Vec<String> = std::env::args().collect();
    let (report, text) = run_study(
        &variants,
        &sets,
        &args.out,
        &super::sweep::load_plan,
        &command,
        windows,
    )?;
    print!("{text}");
    println!(
        "study in {}: constitutive.md, constitutive.csv, windows.csv, constitutive.json, plots/",
        args.out.display()
    );
    Ok(if report.failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
