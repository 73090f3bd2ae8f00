//! `poretrap check MANIFEST`.

use anyhow::bail;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The manifest (YAML).
    manifest: PathBuf,
    /// Only validate the manifest; do not read the image.
    #[arg(long)]
    no_image: bool,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let loaded = poretrap::manifest::from_path(&args.manifest)?;
    let plan = &loaded.plan;
    println!(
        "manifest     {} (scene '{}')",
        args.manifest.display(),
        plan.name
    );
    if args.no_image {
        println!("ok: manifest valid (image not read)");
        return Ok(ExitCode::SUCCESS);
    }
    let mask = poretrap::pipeline::load::load_pore_mask(&plan.image)?;
    if !mask.voxel_size_known {
        bail!(
            "{}: image.voxel_size: the image file does not state a voxel size; set it in the manifest (e.g. '5.345 um')",
            args.manifest.display()
        );
    }
    if let Err(m) = poretrap::pipeline::scene_bounds::check_scene(plan, &mask.mask) {
        bail!("{}: {m}", args.manifest.display());
    }
    let axis = plan.flow.axes[0];
    let report = poretrap::pipeline::inspect::inspect(
        &mask.mask,
        plan.flow.surface.pore_surface(),
        axis,
        true,
        false,
    )?;
    print!("{}", poretrap::pipeline::inspect::render(&report));
    for a in &plan.flow.axes {
        if !report.percolating.get(*a) {
            bail!(
                "{}: flow.axis: the pore space does not percolate along {a}; no flow can cross the sample (percolating axes: {})",
                args.manifest.display(),
                percolating_list(&report)
            );
        }
    }
    println!("ok: manifest valid, image loads, pore space percolates along the flow axis");
    Ok(ExitCode::SUCCESS)
}

fn percolating_list(report: &poretrap::pipeline::inspect::InspectReport) -> String {
    let axes: Vec<&str> = poretrap::geom::Axis::ALL
        .iter()
        .filter(|a| *report.percolating.get(**a))
        .map(|a| a.name())
        .collect();
    if axes.is_empty() {
        "none".into()
    } else {
        axes.join(", ")
    }
}
