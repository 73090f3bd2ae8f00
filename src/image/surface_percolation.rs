//! The straining threshold of the pore surface: the percolation diameter (`percolation`) of the
//! surface the flow is solved in and the particles' walls are built from (`smooth`), computed
//! sub-voxel on that surface's staircase [`surface_refine`] times finer than the image.
//!
//! Why refined: on the image's own voxels a sphere centre is held to voxel centres and the wall
//! to voxel faces, which puts the percolation diameter of a real rock about one voxel low. The
//! Berea 40³ sub-volume at (80,80,80) of the 200³ crop (5.345 µm) along x, on the smoothed
//! surface's staircase r times finer, 6- / 26-connected centres (µm):
//!
//! | r | 1 | 2 | 3 | 4 | 5 | 6 | 8 | 10 |
//! |---|---|---|---|---|---|---|---|---|
//! | 6-connected | 20.84 | 26.11 | 26.95 | 28.18 | 27.77 | 28.65 | 28.85 | 28.90 |
//! | 26-connected | 26.72 | 28.03 | 28.87 | 29.48 | 28.79 | 29.61 | 29.36 | 29.49 |
//!
//! 26-connected: r = 12 / 16 (the image up-sampled 4×, refined 3× / 4×): 29.75 / 29.68 µm.
//! The 26-connected sweep (`percolation`) is within 3.1 % of its r = 16 value from r = 3 on and
//! within 0.7 % at r = 4, the refinement the particles' walls use (`native::dem::walls`), so
//! the threshold `inspect` and `plan` report is the one the particles meet. The binary image
//! up-sampled by repetition instead converges to about 24.6 µm: the voxel staircase of a curved
//! throat is narrower than the throat.
//!
//! What is left: the wall is placed half a fine voxel before the nearest solid fine voxel
//! centre, exact for a wall along the grid; on a curved or oblique wall the nearest solid centre
//! lies closer to the surface than that, and the diameter comes out up to one fine voxel low (an
//! oblique tube 5.6 voxels across: −3.9 % at r = 4 against r = 16; the test below). A distance
//! to the sub-voxel surface itself would remove it; not done.

use serde::{Deserialize, Serialize};

use crate::geom::{volume, Axis, Dims};
use crate::image::components::MaskError;
use crate::image::distance::{pore_squared_distance, Outside};
use crate::image::percolation::{percolation_diameter_from, PercolationDiameter};
use crate::image::resample::upsample_mask;
use crate::image::smooth::smoothed_surface_staircase;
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
/// each axis as in `percolation`).
pub fn surface_percolation(
    mask: &PoreMask,
    surface: PoreSurface,
    refine: usize,
    axes: &[Axis],
) -> Result<SurfacePercolation, MaskError> {
    let r = refine.max(1);
    let fine = surface.staircase(mask, r);
    let sq = pore_squared_distance(&fine, Outside::Open)?;
    let mut diameters = [None; 3];
    for &axis in axes {
        diameters[axis.index()] =
            percolation_diameter_from(&fine, &sq, axis)?.map(|p| PercolationDiameter {
                bottleneck_distance_voxels: p.bottleneck_distance_voxels / r as f64,
                diameter_voxels: p.diameter_voxels / r as f64,
                ..p
            });
    }
    Ok(SurfacePercolation {
        surface,
        refine: r,
        diameters,
    })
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
    /// diameter (4× finer) against the same surface 16× finer (the image up-sampled 4× and
    /// refined as `inspect` would). Measured, refine 1 / 2 / 3 / 4 / 6 / 8 / 12 / 16: 4.657 /
    /// 4.977 / 5.204 / 5.340 / 5.361 / 5.493 / 5.507 / 5.554 voxels: −3.9 % at 4, the residual
    /// half a fine voxel of radius (module doc). The voxelised tube's narrowest section is below
    /// 2R = 6.4: the staircase of a thin oblique tube pinches where it steps.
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
        assert!(
            reported < fine && reported / fine > 0.95,
            "{reported} vs {fine}"
        );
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
                let want = s as f64 - 0.25;
                assert!((d.diameter_voxels - want).abs() < 1e-9, "{surface:?} {d:?}");
                assert!((d.diameter_m - want * 1e-6).abs() < 1e-15);
                assert!(p.diameters[1].is_none());
            }
        }
    }
}
