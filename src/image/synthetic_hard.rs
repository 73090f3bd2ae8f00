//! Synthetic geometries of the hard-case suite (`cases/hard`, issue 8): a sieve that clogs, a
//! channel with dead-end pockets, isolated cavities carved into the solid, and a grey image of a
//! pore mask that needs a threshold (Otsu). Pure functions; lengths in voxels.

use crate::geom::linear;
use crate::image::voxel::{PoreMask, Samples, VoxelImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Open box `dims` along x with a solid plate across it at x ∈ [`plate_x`, `plate_x` +
/// `thickness`), pierced by `holes_per_side`² square holes of `hole` voxels, each centred in
/// its cell of an even grid over the y–z cross-section. Particles wider than a hole are held
/// at the plate (straining); painted in, they seal it: the sample clogs.
pub fn sieve(
    dims: [usize; 3],
    voxel_size: f64,
    plate_x: usize,
    thickness: usize,
    hole: usize,
    holes_per_side: usize,
) -> PoreMask {
    let mut pore = vec![true; dims[0] * dims[1] * dims[2]];
    let n = holes_per_side.max(1);
    let in_hole = |v: usize, extent: usize| {
        let cell = extent as f64 / n as f64;
        (0..n).any(|c| {
            let centre = (c as f64 + 0.5) * cell;
            let lo = centre - hole as f64 / 2.0;
            (v as f64 + 0.5) >= lo && (v as f64 + 0.5) < lo + hole as f64
        })
    };
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            let open = in_hole(j, dims[1]) && in_hole(k, dims[2]);
            for i in plate_x..(plate_x + thickness).min(dims[0]) {
                pore[linear(dims, i, j, k)] = open;
            }
        }
    }
    PoreMask {
        dims,
        voxel_size,
        pore,
        surface: None,
    }
}

/// A channel of `channel` voxels under the top (z) face of `dims`, along x, over the whole y
/// width, with `pockets` cubic dead-end pockets of side `pocket` hanging below its floor,
/// evenly spaced along x (none in the first and last pocket-width): pores connected to the flow
/// on one side only, where the fluid is stagnant and particles settle.
pub fn dead_end_channel(
    dims: [usize; 3],
    voxel_size: f64,
    channel: usize,
    pocket: usize,
    pockets: usize,
) -> PoreMask {
    let mut pore = vec![false; dims[0] * dims[1] * dims[2]];
    let floor = dims[2].saturating_sub(channel);
    let spacing = dims[0] as f64 / (pockets + 1) as f64;
    let in_pocket = |i: usize| {
        (1..=pockets).any(|p| {
            let lo = p as f64 * spacing - pocket as f64 / 2.0;
            (i as f64 + 0.5) >= lo && (i as f64 + 0.5) < lo + pocket as f64
        })
    };
    let y0 = dims[1].saturating_sub(pocket) / 2;
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let in_channel = k >= floor;
                let pocket_here =
                    k + pocket >= floor && k < floor && j >= y0 && j < y0 + pocket && in_pocket(i);
                pore[linear(dims, i, j, k)] = in_channel || pocket_here;
            }
        }
    }
    PoreMask {
        dims,
        voxel_size,
        pore,
        surface: None,
    }
}

/// `mask` with up to `count` spherical cavities of `radius` voxels carved into the solid,
/// each at least `radius` + 2 voxels from any pore voxel and from the other cavities (so they
/// stay isolated, face-connected to nothing), at random centres (`seed`). Returns the mask and
/// the number of cavity voxels carved.
pub fn carve_cavities(mask: &PoreMask, count: usize, radius: f64, seed: u64) -> (PoreMask, usize) {
    let dims = mask.dims;
    let clearance = (radius + 2.0).powi(2);
    let pores: Vec<[f64; 3]> = (0..dims[2])
        .flat_map(|k| (0..dims[1]).flat_map(move |j| (0..dims[0]).map(move |i| [i, j, k])))
        .filter(|&[i, j, k]| mask.pore[linear(dims, i, j, k)])
        .map(|p| p.map(|v| v as f64))
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut centres: Vec<[f64; 3]> = Vec::new();
    let r = radius.ceil();
    for _ in 0..count * 200 {
        if centres.len() == count {
            break;
        }
        let c: [f64; 3] =
            std::array::from_fn(|a| r + 1.0 + rng.gen::<f64>() * (dims[a] as f64 - 2.0 * r - 2.0));
        let d2 = |p: &[f64; 3]| (0..3).map(|a| (p[a] - c[a]).powi(2)).sum::<f64>();
        if pores.iter().any(|p| d2(p) < clearance)
            || centres.iter().any(|q| d2(q) < 4.0 * clearance)
        {
            continue;
        }
        centres.push(c);
    }
    let mut out = mask.clone();
    let mut carved = 0;
    for c in &centres {
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let d2 = (i as f64 - c[0]).powi(2)
                        + (j as f64 - c[1]).powi(2)
                        + (k as f64 - c[2]).powi(2);
                    let l = linear(dims, i, j, k);
                    if d2 <= radius * radius && !out.pore[l] {
                        out.pore[l] = true;
                        carved += 1;
                    }
                }
            }
        }
    }
    (out, carved)
}

/// A u8 grey image of `mask` as a scanner would see it: pore voxels `pore_grey`, solid
/// `solid_grey`, plus Gaussian noise of standard deviation `sigma` grey levels (Box–Muller,
/// `seed`), clamped to 0–255. With well separated levels Otsu's threshold falls near their
/// mean and misclassifies a fraction Q(|solid − pore| / (2σ)) of each phase.
pub fn grey_image(
    mask: &PoreMask,
    pore_grey: f64,
    solid_grey: f64,
    sigma: f64,
    seed: u64,
) -> VoxelImage {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let values = mask
        .pore
        .iter()
        .map(|&p| {
            let u1: f64 = rng.gen::<f64>().max(1e-300);
            let u2: f64 = rng.gen();
            let z = (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos();
            let base = if p { pore_grey } else { solid_grey };
            (base + sigma * z).round().clamp(0.0, 255.0) as u8
        })
        .collect();
    VoxelImage::new(mask.dims, Some(mask.voxel_size), Samples::U8(values))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Axis;
    use crate::image::pore_space::PoreSpace;

    #[test]
    fn sieve_holes_and_plate() {
        let m = sieve([20, 16, 16], 1e-6, 8, 2, 3, 2);
        // plate voxels 2 × 16 × 16, holes 4 × 3 × 3 per plate layer
        let solid = m.pore.iter().filter(|&&p| !p).count();
        assert_eq!(solid, 2 * (16 * 16 - 4 * 9));
        assert!(PoreSpace::analyse(&m, Axis::X).is_ok());
        let closed = sieve([20, 16, 16], 1e-6, 8, 2, 0, 2);
        assert!(PoreSpace::analyse(&closed, Axis::X).is_err());
    }

    #[test]
    fn pockets_hang_below_the_channel() {
        let m = dead_end_channel([30, 6, 12], 1e-6, 4, 4, 2);
        let pore = m.pore.iter().filter(|&&p| p).count();
        assert_eq!(pore, 30 * 6 * 4 + 2 * 4 * 4 * 4);
        let space = PoreSpace::analyse(&m, Axis::X).unwrap();
        assert_eq!(space.fluid.pore.iter().filter(|&&p| p).count(), pore);
    }

    #[test]
    fn cavities_are_isolated() {
        let m = sieve([30, 30, 30], 1e-6, 0, 30, 6, 1);
        let (c, carved) = carve_cavities(&m, 3, 2.5, 1);
        assert!(carved >= 3 * 57, "{carved}");
        let space = PoreSpace::analyse(&c, Axis::X).unwrap();
        let fluid = space.fluid.pore.iter().filter(|&&p| p).count();
        assert_eq!(fluid, m.pore.iter().filter(|&&p| p).count());
    }
}
