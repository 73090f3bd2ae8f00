//! The straining threshold of the pore surface: the percolation diameter (`percolation`) of the
//! surface the flow is solved in and the particles' walls are built from (`smooth`), computed
//! sub-voxel on that surface's staircase [`surface_refine`] times finer than the image.
//!
//! Why refined: on the image's own voxels a sphere centre is held to voxel centres and the wall
//! to voxel faces, which puts the percolation diameter of a real rock about one voxel low. The
//! Berea 40³ sub-volume at (80,80,80) of the 200³ crop (5.345 µm) along x, on the smoothed
//! surface's staircase r times finer, 6- / 26-connected centres (µm):
//!
//! | r | 1 | 2 | 3 | 4 | 5 | 6 | 8 | 10 | 16 |
//! |---|---|---|---|---|---|---|---|---|---|
//! | 6-connected, wall ½ before the solid centre | 20.84 | 26.11 | 26.95 | 28.18 | 27.77 | 28.65 | 28.85 | 28.90 | — |
//! | 26-connected, wall ½ before the solid centre | 26.72 | 28.03 | 28.87 | 29.48 | 28.79 | 29.61 | 29.36 | 29.49 | 29.68 |
//! | 26-connected, distance to the surface (reported) | 26.73 | 29.40 | 29.91 | **30.33** | 29.68 | 30.27 | 29.97 | 29.95 | 29.90 |
//!
//! r = 16 is the image up-sampled 4× and refined 4× again. Two things make the grid's value
//! converge: sphere centres step to any of their 26 neighbours (`percolation`), and near the
//! bottleneck each centre's distance is measured to the surface itself rather than taken half a
//! fine voxel before the nearest solid fine centre (exact only for a wall along the grid: on a
//! curved or oblique wall the nearest solid centre lies closer to the surface than that, and the
//! diameter came out up to a fine voxel low). The reported value is within 1.4 % of r = 16 at
//! r = 4, the refinement the particles' walls use (`native::dem::walls`), so the threshold
//! `inspect` and `plan` report is the one the particles meet. The binary image up-sampled by
//! repetition converges to about 24.6 µm instead: the voxel staircase of a curved throat is
//! narrower than the throat.

use serde::{Deserialize, Serialize};

use crate::geom::{volume, Axis, Dims};
use crate::image::components::MaskError;
use crate::image::distance::{pore_squared_distance, Outside};
use rayon::prelude::*;

use crate::geom::unlinear;
use crate::image::percolation::{
    bottleneck_of_ranked, percolation_diameter_from, PercolationDiameter,
};
use crate::image::resample::upsample_mask;
use crate::image::smooth::{smoothed_surface_staircase, SurfaceLevel};
use crate::image::voxel::PoreMask;

/// Finest refinement of the surface's staircase used for its straining threshold and for the
/// particles' walls (see the module table: 26-connected centres converged to 2.5 % from r = 3).
pub const SURFACE_REFINE: usize = 4;

/// Largest refined grid [`surface_refine`] picks, in fine voxels: 2²⁸ (the particles' signed
/// distance is 4 bytes a fine voxel, 1 GiB; the percolation sweep about 10 bytes, 2.7 GB), so
/// that a 200³ image gets 3× (216 M fine voxels; 2× would leave the Berea threshold 5 % low).
pub const MAX_SURFACE_VOXELS: usize = 1 << 28;

/// The pore surface a straining threshold is taken on.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoreSurface {
    /// The ½-level set of the smoothed pore indicator (`smooth::smoothed_surface`, σ in image
    /// voxels), the flow's default surface.
    Smoothed { sigma_voxels: f64 },
    /// The image's voxel faces.
    Voxels,
}

impl PoreSurface {
    /// The pore space of `mask` bounded by this surface on a grid `refine` times finer.
    ///
    /// On the image's own grid (`refine` 1) with σ ≤ ½ voxel the smoothed surface's staircase is
    /// the image: at a voxel centre the unsmoothed indicator is the voxel's own 0 or 1, and the
    /// smoothed one at a solid voxel centre is at most 1 − g₀³ (a lone solid voxel; g₀ ≥ 0.80
    /// is the kernel's centre weight for σ ≤ 0.49), below ½. That case skips the smoothing (a
    /// 400³ image would hold two 8-byte fields, 1 GB, for nothing). At σ = 0.5 a lone solid
    /// voxel turns pore (1 − g₀³ = 0.513).
    pub fn staircase(self, mask: &PoreMask, refine: usize) -> PoreMask {
        match self {
            PoreSurface::Smoothed { sigma_voxels } if refine <= 1 && sigma_voxels <= 0.49 => {
                PoreMask::new(mask.dims, mask.voxel_size, mask.pore.clone())
            }
            PoreSurface::Smoothed { sigma_voxels } => {
                smoothed_surface_staircase(mask, refine, sigma_voxels)
            }
            PoreSurface::Voxels => upsample_mask(mask, refine.max(1)),
        }
    }
}

/// The refinement of a surface's staircase for an image of `dims`: the largest r ≤
/// [`SURFACE_REFINE`] whose grid has at most [`MAX_SURFACE_VOXELS`] voxels, at least 1.
pub fn surface_refine(dims: Dims) -> usize {
    let voxels = volume(dims);
    (1..=SURFACE_REFINE)
        .rev()
        .find(|r| voxels.saturating_mul(r * r * r) <= MAX_SURFACE_VOXELS)
        .unwrap_or(1)
}

/// Percolation diameters of a pore surface, with the grid they were computed on.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurfacePercolation {
    pub surface: PoreSurface,
    /// The staircase was this many times finer than the image.
    pub refine: usize,
    /// Along x, y, z; `None` where the surface does not percolate or the axis was not asked for.
    /// `diameter_voxels` and `bottleneck_distance_voxels` are in image voxels.
    pub diameters: [Option<PercolationDiameter>; 3],
}

/// The percolation diameter of `surface` around the pore space `mask` along each axis in `axes`,
/// on its staircase `refine` times finer (one distance transform for all axes; side walls of
/// each axis as in `percolation`). On the smoothed surface the bottleneck is then taken again
/// with each sphere centre's distance to the surface itself ([`sub_voxel_bottleneck`]).
pub fn surface_percolation(
    mask: &PoreMask,
    surface: PoreSurface,
    refine: usize,
    axes: &[Axis],
) -> Result<SurfacePercolation, MaskError> {
    let r = refine.max(1);
    let fine = surface.staircase(mask, r);
    let sq = pore_squared_distance(&fine, Outside::Open)?;
    let level = match surface {
        PoreSurface::Smoothed { sigma_voxels } => Some(SurfaceLevel::new(mask, sigma_voxels)),
        PoreSurface::Voxels => None,
    };
    let mut diameters = [None; 3];
    for &axis in axes {
        let Some(grid) = percolation_diameter_from(&fine, &sq, axis)? else {
            continue;
        };
        let bottleneck = match &level {
            Some(level) => {
                sub_voxel_bottleneck(&fine, &sq, axis, r, level, grid.bottleneck_distance_voxels)
                    .map(|b| b + 0.5)
            }
            None => None,
        }
        .unwrap_or(grid.bottleneck_distance_voxels);
        // in the grid's convention: diameter 2 (d* − ½), d* half a voxel beyond the wall
        let diameter_fine = 2.0 * (bottleneck - 0.5);
        diameters[axis.index()] = Some(PercolationDiameter {
            axis,
            bottleneck_distance_voxels: bottleneck / r as f64,
            diameter_voxels: diameter_fine / r as f64,
            diameter_m: diameter_fine * fine.voxel_size,
        });
    }
    Ok(SurfacePercolation {
        surface,
        refine: r,
        diameters,
    })
}

/// Half-width of the band of sphere centres whose distance is re-measured, fine voxels: the
/// distance to the surface lies within this of the distance to the nearest solid fine centre
/// (it is never more, and a surface point has a solid fine centre within a fine voxel's
/// half-diagonal, 0.87, in all but slivers).
const BAND: f64 = 1.5;

/// The bottleneck (the largest r for which the sphere centres with distance ≥ r to the surface
/// connect inlet and outlet, 26-connected), fine voxels, with every fine pore centre's distance
/// to the smoothed surface itself instead of half a voxel before the nearest solid fine centre
/// (exact only for walls along the grid). `grid_bottleneck` is the sweep's bottleneck of the
/// distance to the nearest solid centre (d*, fine voxels); only centres within [`BAND`] of it
/// can change the answer, and only theirs are re-measured: along the segment to each nearest
/// solid fine centre, where the level ([`SurfaceLevel`]) crosses ½ (steps of a quarter fine
/// voxel from the solid centre, up to two, then 20 bisections). The side walls of `axis` are planes on the box faces.
/// `None` when the band holds no path (the caller keeps the grid's value).
fn sub_voxel_bottleneck(
    fine: &PoreMask,
    sq: &[f32],
    axis: Axis,
    refine: usize,
    level: &SurfaceLevel<'_>,
    grid_bottleneck: f64,
) -> Option<f64> {
    let dims = fine.dims;
    let a = axis.index();
    let (lo, hi) = ((grid_bottleneck - BAND).max(0.0), grid_bottleneck + BAND);
    // Offsets v with |v|² = s for the squared distances of the band.
    let (s_lo, s_hi) = ((lo * lo).floor() as usize, (hi * hi).ceil() as usize);
    let m = hi.ceil() as i64;
    let mut shells: Vec<Vec<[i64; 3]>> = vec![Vec::new(); s_hi - s_lo + 1];
    for i in -m..=m {
        for j in -m..=m {
            for k in -m..=m {
                let s2 = (i * i + j * j + k * k) as usize;
                if (s_lo..=s_hi).contains(&s2) {
                    shells[s2 - s_lo].push([i, j, k]);
                }
            }
        }
    }
    let r = refine as f64;
    // Side-wall distance of a fine centre (plane on the box face), fine voxels.
    let wall = |c: [usize; 3]| -> f64 {
        (0..3)
            .filter(|&t| t != a)
            .map(|t| (c[t].min(dims[t] - 1 - c[t])) as f64 + 0.5)
            .fold(f64::INFINITY, f64::min)
    };
    // Distance from fine centre p to the surface along the segment to solid fine centre q.
    let crossing = |p: [f64; 3], q: [f64; 3]| -> Option<f64> {
        let d: [f64; 3] = std::array::from_fn(|t| p[t] - q[t]);
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let u = d.map(|x| x / len);
        let at = |t: f64| level.at(std::array::from_fn(|k| (q[k] + t * u[k]) / r));
        if at(0.0) > 0.5 {
            return Some(len);
        }
        let step = 0.25;
        let mut t = step;
        while t <= 2.0_f64.min(len) {
            if at(t) > 0.5 {
                let (mut a0, mut a1) = (t - step, t);
                for _ in 0..20 {
                    let mid = 0.5 * (a0 + a1);
                    if at(mid) > 0.5 {
                        a1 = mid;
                    } else {
                        a0 = mid;
                    }
                }
                return Some(len - 0.5 * (a0 + a1));
            }
            t += step;
        }
        None
    };
    let pore = &fine.pore;
    let classified: Vec<(usize, Option<f32>)> = (0..pore.len())
        .into_par_iter()
        .filter(|&n| pore[n])
        .filter_map(|n| {
            let c = unlinear(dims, n);
            let w = wall(c);
            let dc = (f64::from(sq[n])).sqrt().min(w + 0.5);
            if dc > hi {
                return Some((n, None));
            }
            if dc < lo {
                return None;
            }
            let p = c.map(|v| v as f64 + 0.5);
            let mut best = w;
            let s2 = sq[n];
            if s2.is_finite() && (s_lo..=s_hi).contains(&(s2 as usize)) {
                let mut found = false;
                for v in &shells[s2 as usize - s_lo] {
                    let qi: [i64; 3] = std::array::from_fn(|t| c[t] as i64 + v[t]);
                    if (0..3).any(|t| qi[t] < 0 || qi[t] >= dims[t] as i64) {
                        continue;
                    }
                    let q =
                        crate::geom::linear(dims, qi[0] as usize, qi[1] as usize, qi[2] as usize);
                    if pore[q] {
                        continue;
                    }
                    if let Some(dist) = crossing(p, qi.map(|x| x as f64 + 0.5)) {
                        best = best.min(dist);
                        found = true;
                    }
                }
                if !found {
                    best = best.min(f64::from(s2).sqrt() - 0.5);
                }
            } else if s2.is_finite() {
                best = best.min(f64::from(s2).sqrt() - 0.5);
            }
            Some((n, Some(best as f32)))
        })
        .collect();
    let always_on: Vec<usize> = classified
        .iter()
        .filter(|(_, k)| k.is_none())
        .map(|(n, _)| *n)
        .collect();
    let mut ranked: Vec<(usize, f32)> = classified
        .into_iter()
        .filter_map(|(n, k)| k.map(|k| (n, k)))
        .collect();
    ranked.par_sort_unstable_by(|x, y| y.1.total_cmp(&x.1).then(x.0.cmp(&y.0)));
    bottleneck_of_ranked(dims, axis, always_on.into_iter(), &ranked).map(f64::from)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::synthetic::square_duct;

    #[test]
    fn refinement_stays_within_the_voxel_cap() {
        assert_eq!(surface_refine([40, 40, 40]), 4);
        assert_eq!(surface_refine([100, 100, 100]), 4);
        assert_eq!(surface_refine([200, 200, 200]), 3);
        assert_eq!(surface_refine([256, 256, 256]), 2);
        assert_eq!(surface_refine([400, 400, 400]), 1);
    }

    /// A voxelised circular tube of radius R = 3.2 voxels, oblique to every axis: the reported
    /// diameter (4× finer) within 2 % of the same surface 16× finer (the image up-sampled 4× and
    /// refined as `inspect` would). Measured, refine 1 / 2 / 3 / 4 / 6 / 8 / 12 / 16: 4.926 /
    /// 5.305 / 5.395 / 5.557 / 5.516 / 5.576 / 5.581 / 5.609 voxels (−0.9 % at 4); with the
    /// wall half a fine voxel before the nearest solid centre instead of at the surface, 4.657 /
    /// 4.977 / 5.204 / 5.340 / 5.361 / 5.493 / 5.507 / 5.554 (−3.9 % at 4). The voxelised
    /// tube's narrowest section is below 2R = 6.4: its voxels pinch where they step.
    #[test]
    fn an_oblique_tube_is_converged_at_the_reported_refinement() {
        let dims = [20, 18, 18];
        let r = 3.2;
        let pore: Vec<bool> = (0..volume(dims))
            .map(|n| {
                let p = crate::geom::unlinear(dims, n).map(|v| v as f64 + 0.5);
                // axis through (0, 6, 7) along (20, 6, 3)
                let d = [20.0, 6.0, 3.0];
                let l = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                let q = [p[0], p[1] - 6.0, p[2] - 7.0];
                let t = (q[0] * d[0] + q[1] * d[1] + q[2] * d[2]) / l;
                let off: f64 = (0..3).map(|a| (q[a] - t * d[a]).powi(2)).sum();
                off < r * r
            })
            .collect();
        let m = PoreMask::new(dims, 1e-6, pore);
        let surface = PoreSurface::Smoothed { sigma_voxels: 0.45 };
        let at = |refine| {
            surface_percolation(&m, surface, refine, &[Axis::X])
                .unwrap()
                .diameters[0]
                .unwrap()
                .diameter_voxels
        };
        let (reported, fine) = (at(surface_refine(dims)), at(16));
        println!(
            "oblique tube 2R = {}: refine 4 {reported:.3}, 16 {fine:.3}",
            2.0 * r
        );
        assert!((reported / fine - 1.0).abs() < 0.02, "{reported} vs {fine}");
    }

    #[test]
    fn on_the_image_grid_the_smoothed_staircase_is_the_image() {
        // Lone solid voxels, rods and plates one voxel thick, in pore: all stay solid.
        let dims = [9, 9, 9];
        let pore: Vec<bool> = (0..volume(dims))
            .map(|n| {
                let [i, j, k] = crate::geom::unlinear(dims, n);
                !((i, j, k) == (2, 2, 2) || (i == 6 && j == 6) || k == 4 && i < 4 && j > 5)
            })
            .collect();
        let m = PoreMask::new(dims, 1e-6, pore);
        for sigma in [0.3, 0.45, 0.49] {
            let full = smoothed_surface_staircase(&m, 1, sigma);
            assert_eq!(full.pore, m.pore, "sigma {sigma}");
            let fast = PoreSurface::Smoothed {
                sigma_voxels: sigma,
            }
            .staircase(&m, 1);
            assert_eq!(fast.pore, m.pore);
        }
        let lone = crate::geom::linear(dims, 2, 2, 2);
        assert!(smoothed_surface_staircase(&m, 1, 0.5).pore[lone]);
    }

    #[test]
    fn a_duct_keeps_its_side_on_either_surface() {
        // A straight square duct of side s: its walls are flat, so both surfaces are the voxel
        // faces; 4s fine voxels across (even), the centres nearest the axis are half a fine
        // voxel off it: diameter 4s − 1 fine voxels, s − 1/4 image voxels.
        for s in [3usize, 5] {
            let m = square_duct(s, 10, 1e-6).unwrap();
            for surface in [
                PoreSurface::Voxels,
                PoreSurface::Smoothed { sigma_voxels: 0.45 },
            ] {
                let p = surface_percolation(&m, surface, 4, &[Axis::X]).unwrap();
                let d = p.diameters[0].unwrap();
                // (the smoothed surface's crossings are bisected to 2.4e-7 fine voxel)
                let want = s as f64 - 0.25;
                assert!((d.diameter_voxels - want).abs() < 1e-4, "{surface:?} {d:?}");
                assert!((d.diameter_m - want * 1e-6).abs() < 1e-10);
                assert!(p.diameters[1].is_none());
            }
        }
    }
}
