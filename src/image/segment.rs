//! Segmentation of a grey or labelled image into a pore mask: by label, by threshold, or by Otsu.

use rayon::prelude::*;

use super::voxel::{PoreMask, Samples, VoxelImage};

/// How to decide which voxels are pore.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Segmentation {
    /// Pore where the sample equals this value (a labelled image, e.g. 0 = pore).
    Label(f64),
    /// Pore where `sample <= value` if `pore_below`, else where `sample > value`.
    Threshold { value: f64, pore_below: bool },
    /// Threshold by Otsu's method ([`otsu_threshold`]), then as `Threshold`.
    Otsu { pore_below: bool },
}

/// The pore mask of `img`; `voxel_size_m` is the voxel edge length, m. NaN samples are solid.
pub fn segment(img: &VoxelImage, seg: &Segmentation, voxel_size_m: f64) -> PoreMask {
    let pore = match *seg {
        Segmentation::Label(v) => classify(&img.samples, |x| x == v),
        Segmentation::Threshold { value, pore_below } => threshold(&img.samples, value, pore_below),
        Segmentation::Otsu { pore_below } => {
            threshold(&img.samples, otsu_threshold(img), pore_below)
        }
    };
    PoreMask::new(img.dims, voxel_size_m, pore)
}

fn threshold(samples: &Samples, t: f64, pore_below: bool) -> Vec<bool> {
    if pore_below {
        classify(samples, |x| x <= t)
    } else {
        classify(samples, |x| x > t)
    }
}

fn classify(samples: &Samples, f: impl Fn(f64) -> bool + Sync) -> Vec<bool> {
    match samples {
        Samples::U8(v) => {
            // one decision per possible value
            let table: Vec<bool> = (0..=255u8).map(|x| f(x as f64)).collect();
            v.par_iter().map(|&x| table[x as usize]).collect()
        }
        Samples::U16(v) => v.par_iter().map(|&x| f(x as f64)).collect(),
        Samples::F32(v) => v.par_iter().map(|&x| f(x as f64)).collect(),
    }
}

/// Otsu's threshold `t`: the split that maximises the between-class variance of the histogram,
/// class 0 being the samples `<= t`. For u8 and u16 the histogram is exact (one bin per value,
/// `t` is a stored value); for f32 it has 256 bins over `min..=max` (NaN ignored) and `t` is the
/// upper edge of the last bin of class 0. An image with a single value returns that value.
pub fn otsu_threshold(img: &VoxelImage) -> f64 {
    match &img.samples {
        Samples::U8(v) => {
            let hist = histogram(v.len(), 256, |n| v[n] as usize);
            otsu_bin(&hist).map_or_else(|| v.first().map_or(0.0, |&x| x as f64), |k| k as f64)
        }
        Samples::U16(v) => {
            let hist = histogram(v.len(), 65536, |n| v[n] as usize);
            otsu_bin(&hist).map_or_else(|| v.first().map_or(0.0, |&x| x as f64), |k| k as f64)
        }
        Samples::F32(v) => {
            let (lo, hi) = v
                .par_iter()
                .filter(|x| !x.is_nan())
                .fold(
                    || (f32::INFINITY, f32::NEG_INFINITY),
                    |(a, b), &x| (a.min(x), b.max(x)),
                )
                .reduce(
                    || (f32::INFINITY, f32::NEG_INFINITY),
                    |(a, b), (c, d)| (a.min(c), b.max(d)),
                );
            if lo >= hi || !(hi - lo).is_finite() {
                return if lo.is_finite() { lo as f64 } else { 0.0 };
            }
            let (lo, hi) = (lo as f64, hi as f64);
            let width = (hi - lo) / 256.0;
            let bin = |x: f32| (((x as f64 - lo) / width) as usize).min(255);
            let hist = histogram_where(v.len(), 256, |n| (!v[n].is_nan()).then(|| bin(v[n])));
            match otsu_bin(&hist) {
                Some(k) => lo + (k + 1) as f64 * width,
                None => lo,
            }
        }
    }
}

fn histogram(len: usize, bins: usize, bin_of: impl Fn(usize) -> usize + Sync) -> Vec<u64> {
    histogram_where(len, bins, |n| Some(bin_of(n)))
}

/// Parallel histogram over `0..len` of `bin_of(n)` (skipping `None`).
fn histogram_where(
    len: usize,
    bins: usize,
    bin_of: impl Fn(usize) -> Option<usize> + Sync,
) -> Vec<u64> {
    const CHUNK: usize = 1 << 20;
    let chunks = len.div_ceil(CHUNK);
    (0..chunks)
        .into_par_iter()
        .map(|c| {
            let mut h = vec![0u64; bins];
            for n in c * CHUNK..((c + 1) * CHUNK).min(len) {
                if let Some(b) = bin_of(n) {
                    h[b] += 1;
                }
            }
            h
        })
        .reduce(
            || vec![0u64; bins],
            |mut a, b| {
                a.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
                a
            },
        )
}

/// The last bin `k` of class 0 maximising the between-class variance; `None` when all counts
/// are in one bin (nothing to split). The variance is flat across empty bins between the modes:
/// then the middle of that run of equal maxima is taken (not its first bin), so the threshold
/// sits midway in the gap.
fn otsu_bin(hist: &[u64]) -> Option<usize> {
    let total: u64 = hist.iter().sum();
    let occupied = hist.iter().filter(|&&c| c > 0).count();
    if total == 0 || occupied < 2 {
        return None;
    }
    let sum_all: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, &c)| i as f64 * c as f64)
        .sum();
    let (mut w0, mut sum0) = (0.0f64, 0.0f64);
    let (mut best, mut start, mut end) = (f64::NEG_INFINITY, 0usize, 0usize);
    let last = hist.iter().rposition(|&c| c > 0).unwrap_or(0);
    for (k, &c) in hist.iter().enumerate().take(last) {
        w0 += c as f64;
        sum0 += k as f64 * c as f64;
        if w0 == 0.0 {
            continue;
        }
        let w1 = total as f64 - w0;
        let m0 = sum0 / w0;
        let m1 = (sum_all - sum0) / w1;
        let between = w0 * w1 * (m0 - m1) * (m0 - m1);
        if between > best {
            (best, start, end) = (between, k, k);
        } else if between == best && k == end + 1 {
            end = k;
        }
    }
    Some((start + end) / 2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn bimodal_u8(n: usize, seed: u64) -> VoxelImage {
        // pore grey ~ 60 +- 15, solid grey ~ 180 +- 15, 30 % pore
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let v: Vec<u8> = (0..n)
            .map(|_| {
                let centre = if rng.gen_bool(0.3) { 60.0 } else { 180.0 };
                let noise: f64 = (0..4).map(|_| rng.gen_range(-15.0..15.0)).sum::<f64>() / 2.0;
                (centre + noise).clamp(0.0, 255.0) as u8
            })
            .collect();
        VoxelImage::new([n, 1, 1], None, Samples::U8(v))
    }

    #[test]
    fn otsu_splits_a_bimodal_image_between_its_modes() {
        let img = bimodal_u8(200_000, 7);
        let t = otsu_threshold(&img);
        assert!((110.0..=130.0).contains(&t), "threshold {t}");
        let mask = segment(&img, &Segmentation::Otsu { pore_below: true }, 1e-6);
        assert!((mask.porosity() - 0.3).abs() < 0.01, "{}", mask.porosity());
        assert_eq!(mask.voxel_size, 1e-6);
    }

    #[test]
    fn otsu_of_two_values_splits_them() {
        let mut v = vec![10u16; 700];
        v.extend(vec![1000u16; 300]);
        let img = VoxelImage::new([10, 10, 10], None, Samples::U16(v));
        let t = otsu_threshold(&img);
        assert!((10.0..1000.0).contains(&t), "{t}");
        let m = segment(&img, &Segmentation::Otsu { pore_below: false }, 1.0);
        assert!((m.porosity() - 0.3).abs() < 1e-12);
    }

    #[test]
    fn otsu_on_floats_uses_bins_over_the_range() {
        let u8img = bimodal_u8(100_000, 3);
        let Samples::U8(v) = &u8img.samples else {
            unreachable!()
        };
        let f: Vec<f32> = v
            .iter()
            .map(|&x| x as f32 / 255.0)
            .chain([f32::NAN])
            .collect();
        let img = VoxelImage::new([f.len(), 1, 1], None, Samples::F32(f));
        let t = otsu_threshold(&img);
        assert!((100.0 / 255.0..=140.0 / 255.0).contains(&t), "{t}");
        let m = segment(&img, &Segmentation::Otsu { pore_below: true }, 1.0);
        assert!(
            (m.porosity() - 0.3).abs() < 0.01,
            "t {t} porosity {}",
            m.porosity()
        );
    }

    #[test]
    fn constant_image_threshold_is_its_value() {
        let img = VoxelImage::new([2, 2, 1], None, Samples::F32(vec![0.5; 4]));
        assert_eq!(otsu_threshold(&img), 0.5);
        let img = VoxelImage::new([2, 2, 1], None, Samples::U8(vec![9; 4]));
        assert_eq!(otsu_threshold(&img), 9.0);
    }

    #[test]
    fn label_and_threshold() {
        let img = VoxelImage::new([5, 1, 1], None, Samples::U8(vec![0, 1, 2, 255, 0]));
        let m = segment(&img, &Segmentation::Label(0.0), 2e-6);
        assert_eq!(m.pore, vec![true, false, false, false, true]);
        let m = segment(
            &img,
            &Segmentation::Threshold {
                value: 1.0,
                pore_below: true,
            },
            2e-6,
        );
        assert_eq!(m.pore, vec![true, true, false, false, true]);
        let m = segment(
            &img,
            &Segmentation::Threshold {
                value: 1.0,
                pore_below: false,
            },
            2e-6,
        );
        assert_eq!(m.pore, vec![false, false, true, true, false]);
    }
}
