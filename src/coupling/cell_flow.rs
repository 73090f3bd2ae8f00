//! A flow given as velocities at voxel centres (OpenFOAM's cell values mapped onto the image),
//! as the particles see it: trilinear interpolation between voxel centres, with the velocity of
//! a solid voxel taken as the mirror image (−u) of the mean of its fluid neighbours in the
//! interpolation cell, so that it vanishes on the pore/solid faces (no slip at the voxel face,
//! as the native MAC sampler does); zero inside solid voxels.

use super::SolvedFlow;
use crate::geom::{linear, Dims, Vec3};
use crate::image::voxel::PoreMask;
use crate::native::dem::FluidVelocity;

/// Velocities at voxel centres, scaled to the injection's Darcy velocity.
pub struct CellCentredFlow {
    dims: Dims,
    h: f64,
    pore: Vec<bool>,
    u: Vec<[f64; 3]>,
    permeability: f64,
    pressure_drop: f64,
}

impl CellCentredFlow {
    /// `u`: velocity at each voxel centre, m/s, x fastest (zero in solid), multiplied by
    /// `scale`; `permeability` m², `pressure_drop` Pa of the scaled flow.
    pub fn new(
        mask: &PoreMask,
        u: &[Vec3],
        scale: f64,
        permeability: f64,
        pressure_drop: f64,
    ) -> Self {
        CellCentredFlow {
            dims: mask.dims,
            h: mask.voxel_size,
            pore: mask.pore.clone(),
            u: u.iter().map(|v| v.map(|c| c * scale)).collect(),
            permeability,
            pressure_drop,
        }
    }
}

impl FluidVelocity for CellCentredFlow {
    fn velocity(&self, x: [f64; 3]) -> [f64; 3] {
        let d = self.dims;
        // the voxel holding x must be pore
        let own: [usize; 3] =
            std::array::from_fn(|k| ((x[k] / self.h).floor().max(0.0) as usize).min(d[k] - 1));
        if !self.pore[linear(d, own[0], own[1], own[2])] {
            return [0.0; 3];
        }
        let mut i0 = [0usize; 3];
        let mut f = [0.0; 3];
        for k in 0..3 {
            let g = (x[k] / self.h - 0.5).clamp(0.0, (d[k] - 1) as f64);
            let lo = (g.floor() as usize).min(d[k].saturating_sub(2));
            i0[k] = lo;
            f[k] = if d[k] < 2 { 0.0 } else { g - lo as f64 };
        }
        let corner = |c: usize| -> [usize; 3] {
            std::array::from_fn(|k| (i0[k] + ((c >> k) & 1)).min(d[k] - 1))
        };
        let mut vals = [[0.0; 3]; 8];
        let mut fluid = [false; 8];
        let mut mean = [0.0; 3];
        let mut nf = 0.0;
        for c in 0..8 {
            let q = corner(c);
            let l = linear(d, q[0], q[1], q[2]);
            fluid[c] = self.pore[l];
            if fluid[c] {
                vals[c] = self.u[l];
                for k in 0..3 {
                    mean[k] += vals[c][k];
                }
                nf += 1.0;
            }
        }
        for c in 0..8 {
            if !fluid[c] {
                vals[c] = [-mean[0] / nf, -mean[1] / nf, -mean[2] / nf];
            }
        }
        let mut out = [0.0; 3];
        for c in 0..8 {
            let w: f64 = (0..3)
                .map(|k| if (c >> k) & 1 == 1 { f[k] } else { 1.0 - f[k] })
                .product();
            for k in 0..3 {
                out[k] += w * vals[c][k];
            }
        }
        out
    }
}

impl SolvedFlow for CellCentredFlow {
    fn permeability(&self) -> f64 {
        self.permeability
    }
    fn pressure_drop(&self) -> f64 {
        self.pressure_drop
    }
    fn max_speed(&self) -> Option<f64> {
        Some(super::speed_bound_of(self.u.iter().copied()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A channel of 4 fluid voxels between solid layers, uniform u at the fluid centres: the
    /// interpolant reproduces the centre values and vanishes on the solid faces.
    #[test]
    fn reproduces_centres_and_vanishes_at_the_wall_faces() {
        let dims = [3, 1, 6];
        let h = 1e-6;
        let pore: Vec<bool> = (0..18).map(|l| (1..5).contains(&(l / 3))).collect();
        let mask = PoreMask::new(dims, h, pore.clone());
        let u: Vec<Vec3> = pore
            .iter()
            .map(|&p| if p { [1.0, 0.0, 0.0] } else { [0.0; 3] })
            .collect();
        let f = CellCentredFlow::new(&mask, &u, 2.0, 1.0, 1.0);
        let at = |z: f64| f.velocity([1.5 * h, 0.5 * h, z * h])[0];
        assert!((at(2.5) - 2.0).abs() < 1e-12);
        assert!(at(1.0).abs() < 1e-12, "{}", at(1.0));
        assert!(at(5.0).abs() < 1e-12);
        assert_eq!(at(0.5), 0.0);
    }
}
