//! `poretrap convergence MANIFEST --study STUDY [--levels v1,v2,...] [--set key=value ...]`.

use anyhow::bail;
use poretrap::pipeline::convergence::{run_study, Study};
use poretrap::post::convergence::StudyQuantity;
use std::path::PathBuf;
use std::process::ExitCode;

/// The studies, as named on the command line.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum StudyArg {
    /// image.downsample (default levels 1,2,3,4); error of k.
    FlowResolution,
    /// flow.refine (default levels 1,2,3): each voxel split into refine³ flow cells, the
    /// image's geometry kept; error of k. Flow-only manifests.
    FlowRefine,
    /// particles.contact_step_fraction (default 0.6,0.3,0.15,0.075).
    DemStep,
    /// coupling.interval (levels required, e.g. "4 ms,2 ms,1 ms").
    CouplingInterval,
    /// coupling.flow_update (default 0.008,0.004,0.002,0.001).
    FlowUpdateThreshold,
}

/// The quantity whose error is plotted.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum QuantityArg {
    Permeability,
    RetainedFraction,
    Lambda,
    KHistory,
}

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The manifest (YAML).
    manifest: PathBuf,
    /// Which setting to refine.
    #[arg(long, value_enum)]
    study: StudyArg,
    /// The setting's values, comma-separated, as written in a manifest; the finest (the
    /// smallest, or for flow-refine the largest) is the reference.
    #[arg(long, value_name = "V1,V2,...")]
    levels: Option<String>,
    /// Other manifest values fixed for every level (`--set coupling.pore_volumes=0.5`); one
    /// value each.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// A second key whose values run as separate series on the same levels and the same chart
    /// (`--compare flow.wall_closure=linear,local_duct`: both schemes refined side by side);
    /// without --reference, the finest level of the series named last is the reference.
    #[arg(long, value_name = "KEY=V1,V2,...")]
    compare: Option<String>,
    /// The quantity whose error the plot shows: permeability (default of flow-resolution and flow-refine) or
    /// retained-fraction (default of the particle studies), lambda, k-history.
    #[arg(long, value_enum)]
    quantity: Option<QuantityArg>,
    /// A reference value of that quantity (an analytic solution, SI units) instead of the
    /// finest level.
    #[arg(long)]
    reference: Option<f64>,
    /// Folder of the level folders, convergence.csv / .json / .md and plots/.
    #[arg(long, default_value = "convergence")]
    out: PathBuf,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let study = match args.study {
        StudyArg::FlowResolution => Study::FlowResolution,
        StudyArg::FlowRefine => Study::FlowRefine,
        StudyArg::DemStep => Study::DemStep,
        StudyArg::CouplingInterval => Study::CouplingInterval,
        StudyArg::FlowUpdateThreshold => Study::FlowUpdateThreshold,
    };
    let quantity = match args.quantity {
        None => study.default_quantity(),
        Some(QuantityArg::Permeability) => StudyQuantity::Permeability,
        Some(QuantityArg::RetainedFraction) => StudyQuantity::RetainedFraction,
        Some(QuantityArg::Lambda) => StudyQuantity::Lambda,
        Some(QuantityArg::KHistory) => StudyQuantity::KHistory,
    };
    let mut sets = super::sweep::parse_sets(&args.sets)?;
    for (key, values) in &sets {
        if values.len() != 1 {
            bail!(
                "--set {key}: a convergence study fixes other keys to one value each, got {} values (sweep them with `poretrap sweep`)",
                values.len()
            );
        }
        if key == study.key() {
            bail!("--set {key}: that is the studied key; give its values with --levels");
        }
    }
    let levels = match (&args.levels, study.default_levels()) {
        (Some(l), _) => poretrap::hpc::sweep::parse_set(&format!("{}={l}", study.key()))
            .map_err(|e| anyhow::anyhow!("--levels {l}: {}", e.split(": ").last().unwrap_or(&e)))?
            .1,
        (None, Some(d)) => d.iter().map(|s| s.to_string()).collect(),
        (None, None) => bail!(
            "--levels: the {} study has no default levels (its scale is the scene's: the default coupling interval is 1/50 of the time to inject one pore volume); give them, e.g. --levels \"4 ms,2 ms,1 ms\"",
            study.name()
        ),
    };
    if levels.len() < 2 {
        bail!(
            "--levels: a convergence study needs at least two levels, got {}",
            levels.len()
        );
    }
    let compare = match &args.compare {
        None => None,
        Some(c) => {
            let (key, values) = poretrap::hpc::sweep::parse_set(c).map_err(|e| {
                anyhow::anyhow!("--compare {c}: {}", e.split(": ").last().unwrap_or(&e))
            })?;
            if key == study.key() {
                bail!("--compare {key}: that is the studied key; give its values with --levels");
            }
            if sets.iter().any(|(k, _)| *k == key) {
                bail!("--compare {key}: the key is also fixed with --set; give it in one place");
            }
            if values.len() < 2 {
                bail!(
                    "--compare {key}: expected at least two values to compare, got {}",
                    values.len()
                );
            }
            sets.push((key.clone(), values));
            Some(key)
        }
    };
    sets.push((study.key().to_string(), levels));
    let loaded = poretrap::manifest::from_path(&args.manifest)?;
    let variants = poretrap::manifest::overrides::variants(&loaded, &args.manifest, &sets)?;
    let command: Vec<String> = std::env::args().collect();
    let (report, text) = run_study(
        study,
        &variants,
        &sets,
        &args.out,
        &super::sweep::load_plan,
        &command,
        quantity,
        args.reference,
        compare.as_deref(),
    )?;
    print!("{text}");
    println!(
        "tables in {} and {}",
        args.out.join("convergence.csv").display(),
        args.out.join("convergence.json").display()
    );
    let failed = report
        .levels
        .iter()
        .filter(|l| l.level.result.is_err())
        .count();
    Ok(if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
