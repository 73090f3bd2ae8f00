//! Pore walls as the signed distance to the solid phase, interpolated trilinearly (smooth walls).
//!
//! **Resolution.** On the image's own grid the walls are the voxel staircase: ledges one voxel
//! high, and wall normals that jump by tens of degrees from voxel to voxel (against the true
//! grains of the quickstart pack: about 23° mean normal error at contact distance). A particle whose
//! radius is near the voxel size rests against such a ledge where a real grain would let it
//! roll on, and is counted as deposited. [`wall_mask`] builds the walls on a grid `refine` times
//! finer from the staircase of the flow's own pore surface (`image::surface_percolation::
//! PoreSurface`: by default the ½-level set of the smoothed pore indicator, σ =
//! `image::smooth::SURFACE_SMOOTHING_VOXELS`), and [`wall_refinement`] picks the refinement
//! `inspect` and `plan` take the straining threshold at (`image::surface_percolation::
//! surface_refine`), so that the flow, the walls and the reported threshold are one geometry.
//! Measured on the quickstart with the walls smoothed at σ = 1 voxel (1 PV, 10 µm particles in
//! 5 µm voxels): retained 46 (27 by deposition) on the image grid; with the exact grain surface
//! sampled 1×/2×/4× finer 38/20/11 (deposition 21/7/3); LIGGGHTS on a smooth mesh 10 (0). See
//! BENCHMARKS.md.
//!
//! φ(x) > 0 in the pore, < 0 in the solid, in m, stored at voxel centres. The pore/solid interface
//! lies at the voxel faces: a pore voxel centre next to a solid one has φ = +h/2, the solid one
//! −h/2. The wall normal is ∇φ/|∇φ| of the interpolant (points into the pore); the overlap of a
//! sphere of radius a with the wall is a − φ(centre).

use super::error::DemError;
use crate::geom::{linear, Axis, Dims};
use crate::image::distance::{signed_solid_distance, Outside};
use crate::image::smooth::SURFACE_SMOOTHING_VOXELS;
use crate::image::surface_percolation::{surface_refine, PoreSurface};
use crate::image::voxel::PoreMask;

/// The refinement of the wall grid of an image of `dims`: the one its straining threshold is
/// taken at (`image::surface_percolation::surface_refine`: 4, lower while the fine grid would
/// exceed 2²⁸ voxels, 1 GiB of φ). At 4 the steps left are a quarter of a voxel, under a
/// quarter of the radius of any particle a voxel across or more.
pub fn wall_refinement(dims: Dims) -> usize {
    surface_refine(dims)
}

/// The pore space the particles' walls are the surface of, on the grid `refine` times finer:
/// the staircase of `surface` around `mask` (module doc; `mask` itself for `refine` ≤ 1 on
/// either surface). Its percolation diameter (`image::percolation`, same side walls) is the
/// particles' straining threshold: a sphere whose centre stays where φ ≥ a passes when the
/// fine voxel centres where it fits connect inlet and outlet.
pub fn wall_mask(
    mask: &PoreMask,
    refine: usize,
    surface: PoreSurface,
) -> Result<PoreMask, DemError> {
    if refine <= 1 {
        return Ok(PoreMask::new(mask.dims, mask.voxel_size, mask.pore.clone()));
    }
    let fine = surface.staircase(mask, refine);
    if !fine.pore.iter().any(|&p| p) {
        return Err(DemError::BadMask(format!(
            "no pore is left on the walls' surface ({surface:?})"
        )));
    }
    Ok(fine)
}

/// Signed distance field of the solid phase on the voxel grid of a pore mask.
#[derive(Clone, Debug)]
pub struct WallField {
    pub dims: Dims,
    /// Voxel edge, m.
    pub voxel_size: f64,
    /// φ at voxel centres, m, x fastest.
    pub phi: Vec<f32>,
}

impl WallField {
    /// Signed distance from a pore mask with an exact EDT; outside the image counts as pore (no
    /// walls at the box faces). Use [`WallField::from_mask_closed`] for walled sides.
    pub fn from_mask(mask: &PoreMask) -> Result<WallField, DemError> {
        Self::build(mask, [false; 3])
    }

    /// As [`WallField::from_mask`], with solid beyond the four box faces normal to the axes other
    /// than `open_axis` (the flow axis keeps open inlet and outlet faces).
    pub fn from_mask_closed(mask: &PoreMask, open_axis: Axis) -> Result<WallField, DemError> {
        let mut closed = [true; 3];
        closed[open_axis.index()] = false;
        Self::build(mask, closed)
    }

    /// As [`WallField::from_mask_closed`], on a grid `refine` times finer per axis built from the
    /// smoothed pore space (module doc); `refine = 1` is `from_mask_closed` itself, unsmoothed.
    pub fn from_mask_refined(
        mask: &PoreMask,
        open_axis: Axis,
        refine: usize,
    ) -> Result<WallField, DemError> {
        if refine <= 1 {
            return Self::from_mask_closed(mask, open_axis);
        }
        let surface = PoreSurface::Smoothed {
            sigma_voxels: SURFACE_SMOOTHING_VOXELS,
        };
        let fine = wall_mask(mask, refine, surface)?;
        let mut closed = [true; 3];
        closed[open_axis.index()] = false;
        Self::build(&fine, closed)
    }

    /// φ from the project's exact EDT (`image::distance::signed_solid_distance`), in m. A
    /// region with no solid at all (infinite distance) is capped at the box's size.
    fn build(mask: &PoreMask, closed: [bool; 3]) -> Result<WallField, DemError> {
        let d = mask.dims;
        let faces: [[bool; 2]; 3] = std::array::from_fn(|a| [closed[a]; 2]);
        let h = mask.voxel_size;
        let cap = (d[0] + d[1] + d[2]) as f32;
        let phi = signed_solid_distance(mask, Outside::Faces(faces))
            .map_err(|e| DemError::BadMask(e.to_string()))?
            .into_iter()
            .map(|s| (s.clamp(-cap, cap) as f64 * h) as f32)
            .collect();
        Ok(WallField {
            dims: d,
            voxel_size: h,
            phi,
        })
    }

    /// Box size, m.
    pub fn extent(&self) -> [f64; 3] {
        std::array::from_fn(|k| self.dims[k] as f64 * self.voxel_size)
    }

    /// Value at the centre of voxel (i, j, k), m.
    pub fn at_voxel(&self, i: usize, j: usize, k: usize) -> f64 {
        self.phi[linear(self.dims, i, j, k)] as f64
    }

    /// Interpolated signed distance φ(x), m, and the unit wall normal ∇φ/|∇φ| (zero where the
    /// gradient vanishes, e.g. on a symmetric ridge). Outside the voxel centres the field is
    /// extended constantly along each axis.
    #[inline]
    pub fn distance_and_normal(&self, x: [f64; 3]) -> (f64, [f64; 3]) {
        let inv = 1.0 / self.voxel_size;
        let mut i0 = [0usize; 3];
        let mut f = [0.0f64; 3];
        let mut st = [0usize; 3];
        let strides = [1, self.dims[0], self.dims[0] * self.dims[1]];
        for k in 0..3 {
            let n = self.dims[k];
            let g = x[k] * inv - 0.5;
            if n < 2 {
                continue;
            }
            // floor without a libm call
            let mut ii = g as isize;
            if (ii as f64) > g {
                ii -= 1;
            }
            let mut fr = g - ii as f64;
            if ii < 0 {
                ii = 0;
                fr = 0.0;
            } else if ii as usize >= n - 1 {
                ii = n as isize - 2;
                fr = 1.0;
            }
            i0[k] = ii as usize;
            f[k] = fr;
            st[k] = strides[k];
        }
        let b = i0[0] + strides[1] * i0[1] + strides[2] * i0[2];
        let p = &self.phi;
        let c = |o: usize| p[b + o] as f64;
        let (sx, sy, sz) = (st[0], st[1], st[2]);
        let c000 = c(0);
        let c100 = c(sx);
        let c010 = c(sy);
        let c110 = c(sx + sy);
        let c001 = c(sz);
        let c101 = c(sx + sz);
        let c011 = c(sy + sz);
        let c111 = c(sx + sy + sz);
        let (fx, fy, fz) = (f[0], f[1], f[2]);
        // Bilinear in (y, z) at x = 0 and x = 1 faces, then along x.
        let c00 = c000 + (c100 - c000) * fx;
        let c10 = c010 + (c110 - c010) * fx;
        let c01 = c001 + (c101 - c001) * fx;
        let c11 = c011 + (c111 - c011) * fx;
        let c0 = c00 + (c10 - c00) * fy;
        let c1 = c01 + (c11 - c01) * fy;
        let val = c0 + (c1 - c0) * fz;
        let gz = c1 - c0;
        let gy = (c10 - c00) * (1.0 - fz) + (c11 - c01) * fz;
        let dx0 = (c100 - c000) * (1.0 - fy) + (c110 - c010) * fy;
        let dx1 = (c101 - c001) * (1.0 - fy) + (c111 - c011) * fy;
        let gx = dx0 * (1.0 - fz) + dx1 * fz;
        let g = [
            if sx == 0 { 0.0 } else { gx },
            if sy == 0 { 0.0 } else { gy },
            if sz == 0 { 0.0 } else { gz },
        ];
        let norm = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        if norm > 1e-12 * self.voxel_size {
            (val, [g[0] / norm, g[1] / norm, g[2] / norm])
        } else {
            (val, [0.0; 3])
        }
    }
}
