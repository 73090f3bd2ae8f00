//! `poretrap generate KIND ... --out FILE.mhd`: synthetic geometries as MetaImage (0 = pore,
//! 1 = solid).

use anyhow::{bail, Context, Result};
use poretrap::image::synthetic::{
    boolean_spheres, circular_tube, plane_channel, random_sphere_pack, sphere_array, square_duct,
    Lattice, RadiusDistribution,
};
use poretrap::image::synthetic_hard::{carve_cavities, dead_end_channel, grey_image, sieve};
use poretrap::image::voxel::{PoreMask, Samples, VoxelImage};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum Kind {
    /// Simple-cubic sphere array (--solid-fraction, --cell-voxels, --cells).
    ScArray,
    /// Body-centred cubic sphere array.
    BccArray,
    /// Face-centred cubic sphere array.
    FccArray,
    /// Square duct along x (--side, --length).
    Duct,
    /// Circular tube along x (--radius, --length).
    Tube,
    /// Plane channel, walls normal to y (--gap, --length, --width).
    Channel,
    /// Random non-overlapping sphere pack, periodic (--dims, --solid-fraction, --radius or --radius-min/--radius-max, --seed).
    SpherePack,
    /// Random overlapping grains, Boolean model (--dims, --porosity, --radius..., --seed).
    Grains,
    /// Open box along x with a plate across it pierced by square holes (--dims, --plate-at,
    /// --thickness, --hole, --holes-per-side): clogs when particles wider than a hole arrive.
    Sieve,
    /// Channel under the top (z) face with dead-end pockets hanging below it (--dims,
    /// --channel, --pocket, --pockets).
    DeadEnds,
}

#[derive(clap::Args, Debug)]
pub struct Args {
    kind: Kind,
    /// Output MetaImage (.mhd, with .raw beside it), or .vti.
    #[arg(long)]
    out: PathBuf,
    /// Voxel edge with units.
    #[arg(long, default_value = "1 um")]
    voxel_size: String,
    #[arg(long)]
    solid_fraction: Option<f64>,
    #[arg(long)]
    porosity: Option<f64>,
    /// Voxels per lattice cell.
    #[arg(long, default_value_t = 40)]
    cell_voxels: usize,
    /// Lattice cells per axis.
    #[arg(long, default_value_t = 1)]
    cells: usize,
    /// Duct side, pore voxels.
    #[arg(long, default_value_t = 20)]
    side: usize,
    /// Tube radius, or constant grain radius, voxels.
    #[arg(long)]
    radius: Option<f64>,
    #[arg(long)]
    radius_min: Option<f64>,
    #[arg(long)]
    radius_max: Option<f64>,
    /// Channel gap, pore voxels.
    #[arg(long, default_value_t = 20)]
    gap: usize,
    /// Length along x, voxels.
    #[arg(long, default_value_t = 40)]
    length: usize,
    /// Channel extent along z, voxels.
    #[arg(long, default_value_t = 8)]
    width: usize,
    /// Dims x,y,z of random media.
    #[arg(long, value_parser = super::parse_dims)]
    dims: Option<[usize; 3]>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Sieve: first x slice of the plate.
    #[arg(long, default_value_t = 0)]
    plate_at: usize,
    /// Sieve: plate thickness, voxels.
    #[arg(long, default_value_t = 2)]
    thickness: usize,
    /// Sieve: side of a square hole, voxels.
    #[arg(long, default_value_t = 2)]
    hole: usize,
    /// Sieve: holes along y and along z.
    #[arg(long, default_value_t = 2)]
    holes_per_side: usize,
    /// Dead ends: channel height, voxels.
    #[arg(long, default_value_t = 6)]
    channel: usize,
    /// Dead ends: pocket side, voxels.
    #[arg(long, default_value_t = 6)]
    pocket: usize,
    /// Dead ends: number of pockets.
    #[arg(long, default_value_t = 3)]
    pockets: usize,
    /// Carve this many isolated spherical cavities into the solid (any kind), --cavity-radius
    /// voxels each, at least radius + 2 voxels from any pore.
    #[arg(long, default_value_t = 0)]
    cavities: usize,
    #[arg(long, default_value_t = 3.0)]
    cavity_radius: f64,
    /// Write a grey u8 image instead of labels: PORE,SOLID,SIGMA grey levels (pore level,
    /// solid level, standard deviation of Gaussian noise), e.g. 60,180,20; --seed seeds it.
    #[arg(long, value_name = "PORE,SOLID,SIGMA")]
    grey: Option<String>,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let voxel = poretrap::units::parse_quantity(&args.voxel_size, poretrap::units::Kind::Length)
        .context("--voxel-size")?;
    let (mut mask, mut note) = build(&args, voxel)?;
    if args.cavities > 0 {
        let (carved, n) = carve_cavities(&mask, args.cavities, args.cavity_radius, args.seed);
        mask = carved;
        note.push_str(&format!("; {n} isolated cavity voxels carved"));
    }
    let image = match &args.grey {
        None => VoxelImage::new(
            mask.dims,
            Some(mask.voxel_size),
            Samples::U8(mask.pore.iter().map(|&p| u8::from(!p)).collect()),
        ),
        Some(spec) => {
            let v: Vec<f64> = spec
                .split(',')
                .map(|s| s.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .ok()
                .filter(|v: &Vec<f64>| v.len() == 3 && v.iter().all(|x| x.is_finite()))
                .with_context(|| {
                    format!(
                        "--grey {spec}: expected PORE,SOLID,SIGMA grey levels such as 60,180,20"
                    )
                })?;
            note.push_str(&format!(
                "; grey: pore {}, solid {}, noise σ {} (segment with a threshold, e.g. otsu)",
                v[0], v[1], v[2]
            ));
            grey_image(&mask, v[0], v[1], v[2], args.seed)
        }
    };
    poretrap::image::read::write_image(&args.out, &image)
        .with_context(|| format!("writing {}", args.out.display()))?;
    let d = mask.dims;
    println!(
        "wrote {} ({} x {} x {} voxels, porosity {:.5}; 0 = pore, 1 = solid){}",
        args.out.display(),
        d[0],
        d[1],
        d[2],
        mask.porosity(),
        note
    );
    Ok(ExitCode::SUCCESS)
}

fn radii(args: &Args) -> Result<RadiusDistribution> {
    match (args.radius, args.radius_min, args.radius_max) {
        (Some(r), None, None) => Ok(RadiusDistribution::Constant(r)),
        (None, Some(min), Some(max)) => Ok(RadiusDistribution::Uniform { min, max }),
        _ => bail!("give either --radius R or both --radius-min and --radius-max (voxels)"),
    }
}

fn dims(args: &Args) -> Result<[usize; 3]> {
    match &args.dims {
        Some(d) => Ok(*d),
        None => bail!("--dims X,Y,Z is required for random media"),
    }
}

fn build(args: &Args, voxel: f64) -> Result<(PoreMask, String)> {
    let lattice = match args.kind {
        Kind::ScArray => Some(Lattice::SimpleCubic),
        Kind::BccArray => Some(Lattice::BodyCentredCubic),
        Kind::FccArray => Some(Lattice::FaceCentredCubic),
        _ => None,
    };
    if let Some(lattice) = lattice {
        let c = args
            .solid_fraction
            .context("--solid-fraction is required for sphere arrays")?;
        let a = sphere_array(lattice, c, args.cell_voxels, args.cells, voxel)?;
        let note = format!(
            "; sphere radius {:.4} voxels, solid fraction {c} (voxelised {:.5})",
            a.radius_voxels, a.voxelised_solid_fraction
        );
        return Ok((a.mask, note));
    }
    Ok(match args.kind {
        Kind::Duct => (square_duct(args.side, args.length, voxel)?, String::new()),
        Kind::Tube => {
            let r = args.radius.context("--radius is required for a tube")?;
            (circular_tube(r, args.length, voxel)?, String::new())
        }
        Kind::Channel => (
            plane_channel(args.gap, args.length, args.width, voxel)?,
            String::new(),
        ),
        Kind::SpherePack => {
            let c = args
                .solid_fraction
                .context("--solid-fraction is required for a sphere pack")?;
            let p = random_sphere_pack(dims(args)?, voxel, c, radii(args)?, args.seed)?;
            let note = format!(
                "; {} spheres, voxelised solid fraction {:.5}",
                p.spheres.len(),
                p.voxelised_solid_fraction
            );
            (p.mask, note)
        }
        Kind::Grains => {
            let phi = args.porosity.context("--porosity is required for grains")?;
            let p = boolean_spheres(dims(args)?, voxel, phi, radii(args)?, args.seed)?;
            let note = format!("; {} grains", p.spheres.len());
            (p.mask, note)
        }
        Kind::Sieve => (
            sieve(
                dims(args)?,
                voxel,
                args.plate_at,
                args.thickness,
                args.hole,
                args.holes_per_side,
            ),
            String::new(),
        ),
        Kind::DeadEnds => (
            dead_end_channel(dims(args)?, voxel, args.channel, args.pocket, args.pockets),
            String::new(),
        ),
        _ => unreachable!("lattices handled above"),
    })
}
