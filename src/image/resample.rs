//! Cropping (a box of voxels), integer downsampling (blocks of `factor`³ voxels) of images and
//! pore masks, and integer upsampling of pore masks (each voxel split into `factor`³).
//!
//! Downsampling by `factor` maps fine voxels `[f*I, f*I + f)` (per axis) to coarse voxel `I`;
//! when a dim is not divisible by `factor`, the last `dim % factor` fine voxels of that axis are
//! dropped. The voxel size is multiplied by `factor`.

use rayon::prelude::*;

use super::error::{ImageError, Result};
use super::voxel::{PoreMask, Samples, VoxelImage};
use crate::geom::{linear, volume, Dims};

fn check_box(dims: Dims, origin: [usize; 3], size: [usize; 3]) -> Result<()> {
    if size.contains(&0) {
        return Err(ImageError::invalid(
            "",
            format!("crop size {size:?} must be positive on every axis"),
        ));
    }
    for a in 0..3 {
        let end = origin[a].checked_add(size[a]);
        if end.is_none_or(|e| e > dims[a]) {
            return Err(ImageError::invalid(
                "",
                format!(
                    "crop box origin {origin:?} size {size:?} leaves the image of dims {dims:?} \
                     ({}: {} + {} > {})",
                    ["x", "y", "z"][a],
                    origin[a],
                    size[a],
                    dims[a]
                ),
            ));
        }
    }
    Ok(())
}

/// Copies the box `origin .. origin + size` (voxels) out of an x-fastest array.
fn crop_vec<T: Copy + Send + Sync>(
    v: &[T],
    dims: Dims,
    origin: [usize; 3],
    size: [usize; 3],
) -> Vec<T> {
    let mut out = Vec::with_capacity(volume(size));
    for k in 0..size[2] {
        for j in 0..size[1] {
            let start = linear(dims, origin[0], origin[1] + j, origin[2] + k);
            out.extend_from_slice(&v[start..start + size[0]]);
        }
    }
    out
}

/// The sub-image `origin .. origin + size` (voxels, per axis); an error when the box leaves the
/// image or is empty. The voxel size is kept.
pub fn crop_image(img: &VoxelImage, origin: [usize; 3], size: [usize; 3]) -> Result<VoxelImage> {
    check_box(img.dims, origin, size)?;
    let samples = match &img.samples {
        Samples::U8(v) => Samples::U8(crop_vec(v, img.dims, origin, size)),
        Samples::U16(v) => Samples::U16(crop_vec(v, img.dims, origin, size)),
        Samples::F32(v) => Samples::F32(crop_vec(v, img.dims, origin, size)),
    };
    Ok(VoxelImage::new(size, img.voxel_size, samples))
}

/// The sub-mask `origin .. origin + size`; see [`crop_image`].
pub fn crop_mask(mask: &PoreMask, origin: [usize; 3], size: [usize; 3]) -> Result<PoreMask> {
    check_box(mask.dims, origin, size)?;
    Ok(PoreMask::new(
        size,
        mask.voxel_size,
        crop_vec(&mask.pore, mask.dims, origin, size),
    ))
}

/// Coarse dims for `factor` (0 is taken as 1); an axis shorter than `factor` becomes 0.
fn coarse_dims(dims: Dims, factor: usize) -> (Dims, usize) {
    let factor = factor.max(1);
    (dims.map(|n| n / factor), factor)
}

/// Applies `reduce` to every block of `factor`³ fine voxels, in parallel over coarse z slices.
/// `reduce` gets an iterator over the block's fine values.
fn downsample_vec<T, U, F>(v: &[T], dims: Dims, factor: usize, coarse: Dims, reduce: F) -> Vec<U>
where
    T: Copy + Sync,
    U: Copy + Send + Default,
    F: Fn(&mut dyn Iterator<Item = T>) -> U + Sync,
{
    let plane = coarse[0] * coarse[1];
    if volume(coarse) == 0 {
        return Vec::new();
    }
    let mut out = vec![U::default(); volume(coarse)];
    out.par_chunks_mut(plane)
        .enumerate()
        .for_each(|(kc, slab)| {
            for jc in 0..coarse[1] {
                for ic in 0..coarse[0] {
                    let mut it = (0..factor).flat_map(|dk| {
                        (0..factor).flat_map(move |dj| {
                            let start =
                                linear(dims, ic * factor, jc * factor + dj, kc * factor + dk);
                            v[start..start + factor].iter().copied()
                        })
                    });
                    slab[ic + coarse[0] * jc] = reduce(&mut it);
                }
            }
        });
    out
}

/// Downsamples a mask by an integer `factor`: a coarse voxel is pore when **at least half** of
/// its `factor`³ fine voxels are pore (so a tie, possible for even factors, gives pore).
/// Remainders of dims not divisible by `factor` are dropped; the voxel size becomes
/// `factor * voxel_size`. `factor` 0 is taken as 1; a factor larger than a dim gives a mask
/// with 0 voxels along that axis (callers validate the factor).
pub fn downsample_mask(mask: &PoreMask, factor: usize) -> PoreMask {
    let (coarse, factor) = coarse_dims(mask.dims, factor);
    let n = factor * factor * factor;
    let pore = downsample_vec(&mask.pore, mask.dims, factor, coarse, |it| {
        2 * it.filter(|&p| p).count() >= n
    });
    PoreMask::new(coarse, mask.voxel_size * factor as f64, pore)
}

/// Splits every voxel of `mask` into `factor`³ voxels of edge `voxel_size / factor`: fine voxel
/// `(i, j, k)` is coarse voxel `(i / factor, j / factor, k / factor)`. The pore space is the
/// same set of points (porosity, face connectivity and the pore/grain faces are unchanged);
/// only the grid that discretises it is finer. `factor` 0 is taken as 1 (callers validate it).
pub fn upsample_mask(mask: &PoreMask, factor: usize) -> PoreMask {
    let f = factor.max(1);
    if f == 1 {
        return mask.clone();
    }
    let [nx, ny, nz] = mask.dims;
    let fine = [nx * f, ny * f, nz * f];
    let plane = fine[0] * fine[1];
    let mut pore = vec![false; volume(fine)];
    if plane > 0 {
        pore.par_chunks_mut(plane)
            .enumerate()
            .for_each(|(kf, slab)| {
                for jf in 0..fine[1] {
                    let row = linear(mask.dims, 0, jf / f, kf / f);
                    let coarse = &mask.pore[row..row + nx];
                    for (i, out) in slab[jf * fine[0]..(jf + 1) * fine[0]]
                        .chunks_mut(f)
                        .enumerate()
                    {
                        out.fill(coarse[i]);
                    }
                }
            });
    }
    PoreMask::new(fine, mask.voxel_size / f as f64, pore)
}

/// Downsamples a grey image by an integer `factor`: each coarse voxel is the mean of its
/// `factor`³ fine voxels (rounded to nearest, halves up, for u8 and u16). Remainders are
/// dropped; the voxel size (if known) becomes `factor * voxel_size`. `factor` is handled as in
/// [`downsample_mask`].
pub fn downsample_image(img: &VoxelImage, factor: usize) -> VoxelImage {
    let (coarse, factor) = coarse_dims(img.dims, factor);
    let n = (factor * factor * factor) as f64;
    let samples = match &img.samples {
        Samples::U8(v) => Samples::U8(downsample_vec(v, img.dims, factor, coarse, |it| {
            let s: u64 = it.map(u64::from).sum();
            (s as f64 / n + 0.5).floor() as u8
        })),
        Samples::U16(v) => Samples::U16(downsample_vec(v, img.dims, factor, coarse, |it| {
            let s: u64 = it.map(u64::from).sum();
            (s as f64 / n + 0.5).floor() as u16
        })),
        Samples::F32(v) => Samples::F32(downsample_vec(v, img.dims, factor, coarse, |it| {
            let s: f64 = it.map(f64::from).sum();
            (s / n) as f32
        })),
    };
    VoxelImage::new(coarse, img.voxel_size.map(|v| v * factor as f64), samples)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::unlinear;

    fn ramp(dims: Dims) -> VoxelImage {
        let v: Vec<u16> = (0..volume(dims))
            .map(|n| {
                let [i, j, k] = unlinear(dims, n);
                (i + 10 * j + 100 * k) as u16
            })
            .collect();
        VoxelImage::new(dims, Some(1e-6), Samples::U16(v))
    }

    #[test]
    fn crop_takes_the_box() {
        let img = ramp([5, 6, 7]);
        let c = crop_image(&img, [1, 2, 3], [3, 2, 4]).unwrap();
        assert_eq!(c.dims, [3, 2, 4]);
        assert_eq!(c.voxel_size, Some(1e-6));
        assert_eq!(c.samples.get_f64(0), 321.0);
        assert_eq!(
            c.samples.get_f64(linear([3, 2, 4], 2, 1, 3)),
            3.0 + 30.0 + 600.0
        );
        let whole = crop_image(&img, [0, 0, 0], [5, 6, 7]).unwrap();
        assert_eq!(whole, img);
    }

    #[test]
    fn crop_outside_is_a_clear_error() {
        let img = ramp([100, 100, 100]);
        let e = crop_image(&img, [10, 0, 0], [100, 100, 100]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "crop box origin [10, 0, 0] size [100, 100, 100] leaves the image of dims \
             [100, 100, 100] (x: 10 + 100 > 100)"
        );
        let m = PoreMask::new([2, 2, 2], 1.0, vec![true; 8]);
        assert!(crop_mask(&m, [0, 0, 0], [2, 2, 0]).is_err());
        assert!(crop_mask(&m, [0, 0, usize::MAX], [1, 1, 1]).is_err());
    }

    #[test]
    fn crop_mask_matches_crop_image() {
        let img = ramp([6, 5, 4]);
        let mask = PoreMask::new(
            img.dims,
            2e-6,
            (0..volume(img.dims))
                .map(|n| img.samples.get_f64(n) as usize % 3 == 0)
                .collect(),
        );
        let ci = crop_image(&img, [1, 1, 1], [4, 3, 2]).unwrap();
        let cm = crop_mask(&mask, [1, 1, 1], [4, 3, 2]).unwrap();
        for n in 0..volume(cm.dims) {
            assert_eq!(cm.pore[n], ci.samples.get_f64(n) as usize % 3 == 0);
        }
    }

    #[test]
    fn downsample_mask_half_rule_and_remainder() {
        // 5 x 4 x 2 with factor 2 -> 2 x 2 x 1 (x remainder of 1 dropped)
        let dims = [5, 4, 2];
        let mut pore = vec![false; volume(dims)];
        // block (0,0,0): 4 of 8 pore -> tie -> pore
        for &(i, j, k) in &[(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0)] {
            pore[linear(dims, i, j, k)] = true;
        }
        // block (1,0,0): 3 of 8 -> solid
        for &(i, j, k) in &[(2, 0, 0), (3, 0, 1), (2, 1, 1)] {
            pore[linear(dims, i, j, k)] = true;
        }
        // the dropped column x = 4 is all pore: must not matter
        for j in 0..4 {
            for k in 0..2 {
                pore[linear(dims, 4, j, k)] = true;
            }
        }
        let m = PoreMask::new(dims, 1e-6, pore);
        let d = downsample_mask(&m, 2);
        assert_eq!(d.dims, [2, 2, 1]);
        assert!((d.voxel_size - 2e-6).abs() < 1e-18);
        assert_eq!(d.pore, vec![true, false, false, false]);
        assert_eq!(downsample_mask(&m, 1), m);
        assert_eq!(downsample_mask(&m, 0), m);
        let tiny = downsample_mask(&m, 3);
        assert_eq!(tiny.dims, [1, 1, 0]);
        assert!(tiny.pore.is_empty());
        assert_eq!(downsample_mask(&m, 6).dims, [0, 0, 0]);
    }

    #[test]
    fn upsample_splits_every_voxel_and_downsample_undoes_it() {
        let dims = [5, 3, 4];
        let pore: Vec<bool> = (0..volume(dims)).map(|n| (n * 7919) % 5 < 2).collect();
        let m = PoreMask::new(dims, 3e-6, pore);
        for f in [2, 3] {
            let u = upsample_mask(&m, f);
            assert_eq!(u.dims, [5 * f, 3 * f, 4 * f]);
            assert_eq!(u.voxel_size, 3e-6 / f as f64);
            // the same pore volume: f³ fine voxels per coarse pore voxel, porosity identical
            let count = |m: &PoreMask| m.pore.iter().filter(|&&p| p).count();
            assert_eq!(count(&u), f * f * f * count(&m));
            assert_eq!(u.porosity(), m.porosity());
            for (n, &p) in u.pore.iter().enumerate() {
                let [i, j, k] = unlinear(u.dims, n);
                assert_eq!(p, m.is_pore(i / f, j / f, k / f), "fine voxel {i} {j} {k}");
            }
            assert_eq!(downsample_mask(&u, f).pore, m.pore);
        }
        assert_eq!(upsample_mask(&m, 1), m);
        assert_eq!(upsample_mask(&m, 0), m);
    }

    #[test]
    fn downsample_image_means() {
        let img = ramp([4, 4, 4]);
        let d = downsample_image(&img, 2);
        assert_eq!(d.dims, [2, 2, 2]);
        assert_eq!(d.voxel_size, Some(2e-6));
        // block (0,0,0): mean of i + 10 j + 100 k over {0,1}^3 = 0.5 + 5 + 50 = 55.5 -> 56
        assert_eq!(d.samples.get_f64(0), 56.0);
        let f = VoxelImage::new(
            [2, 2, 2],
            None,
            Samples::F32((0..8).map(|x| x as f32).collect()),
        );
        let d = downsample_image(&f, 2);
        assert_eq!(d.samples, Samples::F32(vec![3.5]));
        assert_eq!(d.voxel_size, None);
        let u = VoxelImage::new([3, 3, 3], None, Samples::U8(vec![255; 27]));
        assert_eq!(downsample_image(&u, 3).samples, Samples::U8(vec![255]));
    }
}
