//! `poretrap inspect IMAGE`.

use super::image_args::ImageArgs;
use poretrap::geom::Axis;
use poretrap::pipeline::plan::FlowSurface;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    image: ImageArgs,
    /// Axis the connected / dead-end / isolated split refers to.
    #[arg(long, default_value = "x", value_parser = ["x", "y", "z"])]
    axis: String,
    /// Also compute the pore-size distribution (local thickness).
    #[arg(long)]
    psd: bool,
    /// The pore surface the percolation diameters are taken on: the flow's default `smoothed`
    /// surface, or the voxel `staircase` (as `flow.surface`).
    #[arg(long, default_value = "smoothed", value_parser = ["smoothed", "staircase"])]
    surface: String,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let plan = args.image.plan()?;
    let loaded = poretrap::pipeline::load::load_pore_mask(&plan)?;
    let axis = match args.axis.as_str() {
        "y" => Axis::Y,
        "z" => Axis::Z,
        _ => Axis::X,
    };
    let surface = match args.surface.as_str() {
        "staircase" => FlowSurface::Staircase,
        _ => FlowSurface::Smoothed,
    };
    let report = poretrap::pipeline::inspect::inspect(
        &loaded.mask,
        surface.pore_surface(),
        axis,
        loaded.voxel_size_known,
        args.psd,
    )?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", poretrap::pipeline::inspect::render(&report));
    }
    Ok(ExitCode::SUCCESS)
}
