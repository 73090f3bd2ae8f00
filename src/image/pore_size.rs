//! Pore-size distribution by local thickness (maximal inscribed spheres): exact or binned.
//!
//! Definition (Hildebrand & Rüegsegger, J. Microscopy 185 (1997) 67–75): the local thickness of a
//! pore point is the diameter of the largest sphere that contains the point and lies in the pore
//! space. On the voxel grid a sphere centred at pore voxel centre c has the largest radius
//! r(c) = d(c) − 0.5, d(c) the distance to the nearest solid voxel centre (the interface lies half
//! a voxel before it), and covers the voxel centres within r(c) of c. All lengths in voxel units;
//! the histogram also gives metres.
//!
//! Exact method: keep only the "ridge" balls, those not contained in the voxel ball of one of
//! their 26 neighbours (an exact discrete containment test from precomputed tables, see
//! `reach_tables`), and paint each with max(value, 2r), in parallel over z slices. Exact on the
//! grid (tested against brute force). Cost: one EDT, a 26-neighbour pass, and Σ (2r + 1)³ over
//! the ridge balls — about 1.3e9 voxel visits for the 400³ Berea, but hours for a wide
//! regular pore (a 400³ open box).
//!
//! Binned method: radii r_0 > r_1 > … > r_{K−1} = 0.5 equally spaced from the largest r(c)
//! down to 0.5. For each r_k from large to small: seeds = {c : r(c) >= r_k}; covered = voxels
//! inside the ball of some seed *with the seed's own radius*, found as the points where the power
//! distance min_c (|p − c|² − r(c)²) <= 0 — one exact separable transform of a sampled function
//! (Felzenszwalb & Huttenlocher 2012) over the seeds' bounding box grown by max r; still
//! unassigned covered voxels get diameter 2 r_k. The last bin needs no transform: every pore
//! voxel is its own seed. The result is the exact local thickness rounded down to the bin grid:
//! never above it, below it by less than one bin width 2 Δr (tested). Using the power distance
//! instead of the plain EDT of the seeds dilated by r_k (the common shortcut) avoids large
//! underestimates at the rims of the inscribed spheres. Cost: K transforms, O(K N) whatever the
//! geometry; memory three f32 fields. Equal-width bins are coarse when the largest pore is wide
//! (Berea: 8 bins give a mean 20% below the exact one).
//!
//! [`ThicknessMethod::Auto`] (the default) paints when the ridge cost is below about the cost of
//! the K transforms, and falls back to the binned method otherwise.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::geom::{linear, volume, Dims};
use crate::image::components::{check_mask, MaskError};
use crate::image::distance::{pore_distance, sampled_function_transform, Outside};
use crate::image::voxel::PoreMask;

/// How [`local_thickness`] covers the pore space with inscribed spheres.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ThicknessMethod {
    /// Exact painting of the ridge spheres when that costs less than the binned method, binned
    /// otherwise.
    Auto,
    /// Exact: paint every ridge sphere. Cost Σ (4/3)π r³ over the ridge voxels: small for rocks,
    /// large for wide regular pores (a 400³ open box would take hours).
    Exact,
    /// Binned power-distance transforms: cost `bins` transforms whatever the geometry.
    Binned,
}

/// Options of [`local_thickness`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoreSizeOptions {
    /// Number of radius bins K (>= 1) of the binned method; each costs one transform except the
    /// last.
    pub bins: usize,
    /// What lies beyond the faces for the pore distance (walls of a core holder, or open).
    pub outside: Outside,
    pub method: ThicknessMethod,
}

impl Default for PoreSizeOptions {
    fn default() -> Self {
        PoreSizeOptions {
            bins: 16,
            outside: Outside::Open,
            method: ThicknessMethod::Auto,
        }
    }
}

/// Histogram of the local thickness over the pore volume.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoreSizeDistribution {
    /// The method used (`Exact` or `Binned`; `Exact` when built by [`histogram`]).
    pub method: ThicknessMethod,
    /// Bin values, ascending, voxel units: the distinct local thickness values, which are the
    /// bin diameters 2 r_k of the binned method, or the exact values 2 (√(d²) − 0.5) (d² an
    /// integer, so typically a few hundred of them).
    pub bin_diameters_voxels: Vec<f64>,
    /// The same in m.
    pub bin_diameters_m: Vec<f64>,
    /// Fraction of the pore volume in each bin (sums to 1; empty without pore voxels).
    pub volume_fractions: Vec<f64>,
    /// Pore-volume-weighted mean local thickness, voxel units and m.
    pub mean_diameter_voxels: f64,
    pub mean_diameter_m: f64,
    /// Pore-volume-weighted median local thickness (the smallest bin value reaching half the
    /// pore volume), voxel units and m.
    pub median_diameter_voxels: f64,
    pub median_diameter_m: f64,
}

/// Local thickness (diameter, voxel units) of every pore voxel, 0 for solid voxels, by the
/// method of `options` (see the module documentation). `options.bins == 0` is treated as 1.
pub fn local_thickness(mask: &PoreMask, options: PoreSizeOptions) -> Result<Vec<f32>, MaskError> {
    Ok(thickness_by(mask, options)?.0)
}

/// The local thickness and the method actually used (`Auto` resolved).
fn thickness_by(
    mask: &PoreMask,
    options: PoreSizeOptions,
) -> Result<(Vec<f32>, ThicknessMethod), MaskError> {
    check_mask(mask)?;
    let d = pore_distance(mask, options.outside)?;
    let finite = d.par_iter().all(|v| v.is_finite());
    let method = match options.method {
        ThicknessMethod::Auto if finite => {
            let ridge = ridge_spheres(mask, &d);
            let cost: f64 = ridge.par_iter().map(|&(_, r)| ball_cost(r)).sum();
            // One transform costs about five times what painting one voxel costs.
            if cost <= 5.0 * options.bins.max(1) as f64 * volume(mask.dims) as f64 {
                return Ok((paint(mask.dims, &ridge), ThicknessMethod::Exact));
            }
            ThicknessMethod::Binned
        }
        m => m,
    };
    if method == ThicknessMethod::Exact && finite {
        return Ok((paint(mask.dims, &ridge_spheres(mask, &d)), method));
    }
    Ok((binned(mask, &d, options.bins), ThicknessMethod::Binned))
}

/// Voxels painted for a sphere of radius r (its bounding box, a bound of the work).
fn ball_cost(r: f32) -> f64 {
    let s = 2.0 * r as f64 + 1.0;
    s * s * s
}

/// Squared radius of the voxel ball painted for radius r: the ball holds the integer offsets v
/// with |v|² <= ball_r2(r).
#[inline]
fn ball_r2(r: f32) -> u64 {
    let r = r as f64;
    // Truncation is floor here (the value is >= 0; a negative one saturates to 0), and it is
    // not a libm call on baseline x86-64.
    (r * r + 1e-9) as u64
}

/// `reach[t][R]`: the largest |v + e_t|² over integer offsets v with |v|² <= R, for the
/// neighbour offsets e_0 = (1,0,0), e_1 = (1,1,0), e_2 = (1,1,1) (every neighbour offset is one of
/// these up to the symmetries of the lattice ball). The voxel ball of squared radius R around c
/// lies inside the ball of squared radius R' around a neighbour c + e_t iff R' >= reach[t][R].
fn reach_tables(r2_max: u64) -> [Vec<u64>; 3] {
    let m = (r2_max as f64).sqrt().floor() as i64 + 1;
    let n = r2_max as usize + 1;
    // best[t][s]: max v·e_t over v >= 0 (componentwise) with |v|² = s; sign flips only lower it.
    let mut best = [vec![i64::MIN; n], vec![i64::MIN; n], vec![i64::MIN; n]];
    for x in 0..=m {
        for y in 0..=m {
            for z in 0..=m {
                let s = (x * x + y * y + z * z) as usize;
                if s < n {
                    // The largest component pairs with e_0, the two largest with e_1.
                    let mut c = [x, y, z];
                    c.sort_unstable();
                    let dots = [c[2], c[2] + c[1], c[0] + c[1] + c[2]];
                    for t in 0..3 {
                        best[t][s] = best[t][s].max(dots[t]);
                    }
                }
            }
        }
    }
    let mut reach = [vec![0u64; n], vec![0u64; n], vec![0u64; n]];
    for t in 0..3 {
        let mut running = 0u64;
        for s in 0..n {
            if best[t][s] > i64::MIN {
                running = running.max(s as u64 + 2 * best[t][s] as u64 + t as u64 + 1);
            }
            reach[t][s] = running;
        }
    }
    reach
}

/// Pore voxels c whose voxel ball (radius r(c) = d(c) − 0.5) is not contained in the voxel ball
/// of one of its 26 neighbours (an exact discrete test through [`reach_tables`]): the balls that
/// must be painted. A contained ball has a smaller radius, so dropping it changes nothing.
fn ridge_spheres(mask: &PoreMask, d: &[f32]) -> Vec<(u32, f32)> {
    let dims = mask.dims;
    let [nx, ny, nz] = dims;
    let radius = |n: usize| d[n] - 0.5;
    let r2_max = d
        .par_iter()
        .zip(mask.pore.par_iter())
        .filter(|(_, &p)| p)
        .map(|(&v, _)| ball_r2(v - 0.5))
        .max()
        .unwrap_or(0);
    let reach = reach_tables(r2_max);
    (0..nz)
        .into_par_iter()
        .flat_map_iter(|k| {
            let mut out = Vec::new();
            for j in 0..ny {
                for i in 0..nx {
                    let c = linear(dims, i, j, k);
                    if !mask.pore[c] {
                        continue;
                    }
                    let rc = radius(c);
                    let need = [
                        reach[0][ball_r2(rc) as usize],
                        reach[1][ball_r2(rc) as usize],
                        reach[2][ball_r2(rc) as usize],
                    ];
                    let mut contained = false;
                    'nb: for dz in -1i64..=1 {
                        for dy in -1i64..=1 {
                            for dx in -1i64..=1 {
                                let (x, y, z) = (i as i64 + dx, j as i64 + dy, k as i64 + dz);
                                if (dx, dy, dz) == (0, 0, 0)
                                    || x < 0
                                    || y < 0
                                    || z < 0
                                    || x >= nx as i64
                                    || y >= ny as i64
                                    || z >= nz as i64
                                {
                                    continue;
                                }
                                let n = linear(dims, x as usize, y as usize, z as usize);
                                if !mask.pore[n] {
                                    continue;
                                }
                                let t = (dx.abs() + dy.abs() + dz.abs()) as usize - 1;
                                if ball_r2(radius(n)) >= need[t] {
                                    contained = true;
                                    break 'nb;
                                }
                            }
                        }
                    }
                    if !contained {
                        out.push((c as u32, rc));
                    }
                }
            }
            out
        })
        .collect()
}

/// Exact local thickness: every voxel centre within r of a ridge centre takes the largest 2r.
/// Parallel over z slices; each slice paints the discs of the spheres that cross it.
fn paint(dims: Dims, ridge: &[(u32, f32)]) -> Vec<f32> {
    let [nx, ny, nz] = dims;
    let mut thick = vec![0.0f32; volume(dims)];
    let mut by_slice: Vec<Vec<u32>> = vec![Vec::new(); nz];
    for (s, &(c, r)) in ridge.iter().enumerate() {
        let k = c as usize / (nx * ny);
        let reach = (ball_r2(r) as f64).sqrt() as usize;
        for list in &mut by_slice[k.saturating_sub(reach)..=(k + reach).min(nz - 1)] {
            list.push(s as u32);
        }
    }
    thick
        .par_chunks_mut(nx * ny)
        .zip(by_slice.par_iter())
        .enumerate()
        .for_each(|(k, (slice, list))| {
            for &s in list {
                let (c, r) = ridge[s as usize];
                let [ci, cj, ck] = crate::geom::unlinear(dims, c as usize);
                let r2 = ball_r2(r) as f64;
                let dz = k as f64 - ck as f64;
                let rem_z = r2 - dz * dz;
                if rem_z < 0.0 {
                    continue;
                }
                let value = 2.0 * r;
                let ry = rem_z.sqrt() as usize;
                for j in cj.saturating_sub(ry)..=(cj + ry).min(ny - 1) {
                    let dy = j as f64 - cj as f64;
                    let rem_y = rem_z - dy * dy;
                    if rem_y < 0.0 {
                        continue;
                    }
                    let rx = rem_y.sqrt() as usize;
                    let row = &mut slice[nx * j..nx * (j + 1)];
                    for t in &mut row[ci.saturating_sub(rx)..=(ci + rx).min(nx - 1)] {
                        if *t < value {
                            *t = value;
                        }
                    }
                }
            }
        });
    thick
}

/// The binned method of the module documentation.
fn binned(mask: &PoreMask, d: &[f32], bins: usize) -> Vec<f32> {
    let dims = mask.dims;
    let mut thick = vec![0.0f32; volume(dims)];
    let r_max = d
        .par_iter()
        .zip(mask.pore.par_iter())
        .filter(|(_, &p)| p)
        .map(|(&v, _)| v as f64 - 0.5)
        .reduce(|| f64::NEG_INFINITY, f64::max);
    if !r_max.is_finite() {
        // No pore voxels (−∞) or an all-pore image without walls (+∞): nothing to measure.
        return thick;
    }
    let radii = bin_radii(r_max, bins);
    let last = radii.len() - 1;
    for (b, &r) in radii.iter().enumerate() {
        let value = (2.0 * r) as f32;
        if b == last {
            thick
                .par_iter_mut()
                .zip(mask.pore.par_iter())
                .for_each(|(t, &p)| {
                    if p && *t == 0.0 {
                        *t = value;
                    }
                });
            break;
        }
        let seed = |n: usize| mask.pore[n] && d[n] as f64 - 0.5 >= r - 1e-9;
        let Some((lo, hi)) = bounding_box(dims, &seed) else {
            continue;
        };
        let grow = r_max.ceil() as usize;
        let lo: [usize; 3] = std::array::from_fn(|t| lo[t].saturating_sub(grow));
        let hi: [usize; 3] = std::array::from_fn(|t| (hi[t] + grow).min(dims[t] - 1));
        let sub: Dims = std::array::from_fn(|t| hi[t] - lo[t] + 1);
        let to_global = |n: usize| {
            let i = n % sub[0];
            let rest = n / sub[0];
            linear(
                dims,
                lo[0] + i,
                lo[1] + rest % sub[1],
                lo[2] + rest / sub[1],
            )
        };
        let power = sampled_function_transform(
            sub,
            |n| {
                let g = to_global(n);
                if seed(g) {
                    let rc = d[g] as f64 - 0.5;
                    -(rc * rc) as f32
                } else {
                    f32::INFINITY
                }
            },
            Outside::Open,
        );
        // Write back slice by slice of the sub-box (disjoint rows of `thick`).
        let [nx, ny, _] = dims;
        thick
            .par_chunks_mut(nx * ny)
            .enumerate()
            .filter(|(k, _)| *k >= lo[2] && *k <= hi[2])
            .for_each(|(k, slice)| {
                for j in lo[1]..=hi[1] {
                    for i in lo[0]..=hi[0] {
                        let s = (i - lo[0]) + sub[0] * ((j - lo[1]) + sub[1] * (k - lo[2]));
                        let t = &mut slice[i + nx * j];
                        if *t == 0.0 && power[s] <= 1e-4 {
                            *t = value;
                        }
                    }
                }
            });
    }
    thick
}

/// Local-thickness histogram of `mask` (see [`local_thickness`]).
pub fn pore_size_distribution(
    mask: &PoreMask,
    options: PoreSizeOptions,
) -> Result<PoreSizeDistribution, MaskError> {
    let (thick, method) = thickness_by(mask, options)?;
    let mut h = histogram(&thick, &mask.pore, mask.voxel_size);
    h.method = method;
    Ok(h)
}

/// Histogram of a local-thickness field over the `pore` voxels (bins = the distinct values).
pub fn histogram(thickness: &[f32], pore: &[bool], voxel_size: f64) -> PoreSizeDistribution {
    let mut values: Vec<f32> = thickness
        .iter()
        .zip(pore)
        .filter(|(t, &p)| p && **t > 0.0)
        .map(|(t, _)| *t)
        .collect();
    values.par_sort_unstable_by(f32::total_cmp);
    let total = values.len();
    let mut bins: Vec<f64> = Vec::new();
    let mut counts: Vec<usize> = Vec::new();
    for v in &values {
        if bins.last() == Some(&(*v as f64)) {
            if let Some(c) = counts.last_mut() {
                *c += 1;
            }
        } else {
            bins.push(*v as f64);
            counts.push(1);
        }
    }
    let n = total.max(1) as f64;
    let fractions: Vec<f64> = counts.iter().map(|&c| c as f64 / n).collect();
    let mean = values.iter().map(|&v| v as f64).sum::<f64>() / n;
    let median = if total == 0 {
        0.0
    } else {
        values[(total - 1) / 2] as f64
    };
    PoreSizeDistribution {
        method: ThicknessMethod::Exact,
        bin_diameters_m: bins.iter().map(|b| b * voxel_size).collect(),
        bin_diameters_voxels: bins,
        volume_fractions: fractions,
        mean_diameter_voxels: mean,
        mean_diameter_m: mean * voxel_size,
        median_diameter_voxels: median,
        median_diameter_m: median * voxel_size,
    }
}

/// K radii equally spaced from `r_max` down to 0.5 (just `[0.5]` when r_max <= 0.5).
fn bin_radii(r_max: f64, bins: usize) -> Vec<f64> {
    let k = bins.max(1);
    if r_max <= 0.5 || k == 1 {
        return vec![0.5];
    }
    let step = (r_max - 0.5) / (k - 1) as f64;
    (0..k).map(|b| r_max - step * b as f64).collect()
}

/// Inclusive bounding box of the voxels where `f` holds.
fn bounding_box(
    dims: Dims,
    f: &(impl Fn(usize) -> bool + Sync),
) -> Option<([usize; 3], [usize; 3])> {
    let [nx, ny, nz] = dims;
    (0..nz)
        .into_par_iter()
        .filter_map(|k| {
            let mut lo = [usize::MAX; 3];
            let mut hi = [0usize; 3];
            let mut any = false;
            for j in 0..ny {
                for i in 0..nx {
                    if f(linear(dims, i, j, k)) {
                        any = true;
                        let c = [i, j, k];
                        for t in 0..3 {
                            lo[t] = lo[t].min(c[t]);
                            hi[t] = hi[t].max(c[t]);
                        }
                    }
                }
            }
            any.then_some((lo, hi))
        })
        .reduce_with(|a, b| {
            (
                std::array::from_fn(|t| a.0[t].min(b.0[t])),
                std::array::from_fn(|t| a.1[t].max(b.1[t])),
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::unlinear;
    use crate::image::synthetic::{circular_tube, plane_channel};

    /// Exact local thickness on the voxel grid by brute force.
    fn brute(mask: &PoreMask) -> Vec<f32> {
        let d = pore_distance(mask, Outside::Open).unwrap();
        let dims = mask.dims;
        let n = volume(dims);
        (0..n)
            .map(|p| {
                if !mask.pore[p] {
                    return 0.0;
                }
                let a = unlinear(dims, p);
                let mut best = 0.0f64;
                for (c, &dc) in d.iter().enumerate() {
                    if mask.pore[c] {
                        let r = dc as f64 - 0.5;
                        let b = unlinear(dims, c);
                        let s: f64 = (0..3).map(|t| (a[t] as f64 - b[t] as f64).powi(2)).sum();
                        if s <= r * r + 1e-9 {
                            best = best.max(2.0 * r);
                        }
                    }
                }
                best as f32
            })
            .collect()
    }

    #[test]
    fn plane_channel_thickness_is_the_gap() {
        for gap in [3usize, 5, 8, 11] {
            let m = plane_channel(gap, 6, 6, 2e-6).unwrap();
            let psd = pore_size_distribution(&m, PoreSizeOptions::default()).unwrap();
            println!(
                "gap {gap}: median {} mean {:.3}",
                psd.median_diameter_voxels, psd.mean_diameter_voxels
            );
            assert!((psd.median_diameter_voxels - gap as f64).abs() <= 1.0);
            assert!((psd.mean_diameter_voxels - gap as f64).abs() <= 1.0);
            let sum: f64 = psd.volume_fractions.iter().sum();
            assert!((sum - 1.0).abs() < 1e-12);
            assert!((psd.median_diameter_m - psd.median_diameter_voxels * 2e-6).abs() < 1e-15);
        }
    }

    #[test]
    fn reach_tables_match_brute_force() {
        let reach = reach_tables(60);
        let es = [[1i64, 0, 0], [1, 1, 0], [1, 1, 1]];
        for r2 in 0..=60i64 {
            for (t, e) in es.iter().enumerate() {
                let mut best = 0;
                for x in -8i64..=8 {
                    for y in -8i64..=8 {
                        for z in -8i64..=8 {
                            if x * x + y * y + z * z <= r2 {
                                let w = [x + e[0], y + e[1], z + e[2]];
                                best = best.max(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
                            }
                        }
                    }
                }
                assert_eq!(reach[t][r2 as usize], best as u64, "R {r2} type {t}");
            }
        }
    }

    #[test]
    fn exact_matches_brute_force() {
        use crate::image::synthetic::{boolean_spheres, RadiusDistribution};
        let t = circular_tube(6.3, 5, 1.0).unwrap();
        let b = boolean_spheres([24, 20, 22], 1.0, 0.5, RadiusDistribution::Constant(3.0), 5)
            .unwrap()
            .mask;
        for m in [t, b] {
            let want = brute(&m);
            let opts = |method| PoreSizeOptions {
                method,
                ..Default::default()
            };
            let got = local_thickness(&m, opts(ThicknessMethod::Exact)).unwrap();
            for n in 0..want.len() {
                assert!(
                    (got[n] - want[n]).abs() < 1e-5,
                    "{n}: {} vs {}",
                    got[n],
                    want[n]
                );
            }
            let auto = local_thickness(&m, opts(ThicknessMethod::Auto)).unwrap();
            let binned = local_thickness(&m, opts(ThicknessMethod::Binned)).unwrap();
            assert!(auto == got || auto == binned);
        }
    }

    #[test]
    fn binned_is_a_lower_bound_within_one_bin() {
        let t = circular_tube(6.3, 5, 1.0).unwrap();
        let exact = brute(&t);
        let bins = 12;
        let opts = PoreSizeOptions {
            bins,
            outside: Outside::Open,
            method: ThicknessMethod::Binned,
        };
        let got = local_thickness(&t, opts).unwrap();
        let d = pore_distance(&t, Outside::Open).unwrap();
        let r_max = d.iter().fold(0.0f32, |a, &b| a.max(b)) as f64 - 0.5;
        let width = 2.0 * (r_max - 0.5) / (bins - 1) as f64;
        let mut worst = 0.0f64;
        for n in 0..exact.len() {
            assert!(got[n] as f64 <= exact[n] as f64 + 1e-6);
            worst = worst.max(exact[n] as f64 - got[n] as f64);
            assert_eq!(got[n] > 0.0, t.pore[n]);
        }
        println!("bin width {width:.3}, worst deficit {worst:.3}");
        assert!(worst < width + 1e-5);
        // Many bins: exact up to the rounding to the bin grid.
        let fine = local_thickness(&t, PoreSizeOptions { bins: 400, ..opts }).unwrap();
        let mut worst = 0.0f32;
        for n in 0..exact.len() {
            assert!(fine[n] <= exact[n] + 1e-6);
            worst = worst.max(exact[n] - fine[n]);
        }
        println!("400 bins: worst deficit {worst:.4}");
        assert!(worst < (2.0 * (r_max - 0.5) / 399.0) as f32 + 1e-5);
    }

    #[test]
    fn degenerate_inputs() {
        let m = PoreMask::new([3, 3, 3], 1.0, vec![false; 27]);
        let p = pore_size_distribution(&m, PoreSizeOptions::default()).unwrap();
        assert!(p.volume_fractions.is_empty());
        assert_eq!(p.median_diameter_voxels, 0.0);
        let m = PoreMask::new([3, 3, 3], 1.0, vec![true; 27]);
        let p = pore_size_distribution(
            &m,
            PoreSizeOptions {
                bins: 0,
                ..Default::default()
            },
        );
        assert!(p.unwrap().volume_fractions.is_empty());
        let walled = PoreSizeOptions {
            bins: 4,
            outside: Outside::Faces([[true; 2]; 3]),
            method: ThicknessMethod::Binned,
        };
        let p = pore_size_distribution(&m, walled).unwrap();
        assert_eq!(p.bin_diameters_voxels.last(), Some(&3.0));
        let exact = PoreSizeOptions {
            method: ThicknessMethod::Exact,
            ..walled
        };
        let p = pore_size_distribution(&m, exact).unwrap();
        // Corner voxels lie outside the centre sphere (√3 > 1.5): their own spheres count.
        assert_eq!(p.bin_diameters_voxels, vec![1.0, 3.0]);
        let bad = PoreMask {
            dims: [3, 3, 3],
            voxel_size: 1.0,
            pore: vec![],
            surface: None,
        };
        assert!(local_thickness(&bad, PoreSizeOptions::default()).is_err());
    }
}
