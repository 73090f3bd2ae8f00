//! Tests of the native DEM: analytic flows, generated geometries, physics checks, hard cases.

mod capture;
mod geometry;
mod hard;
mod near_wall;
mod physics;
mod rolling;
mod walls;

use super::*;
use crate::image::voxel::PoreMask;

/// Still fluid.
pub struct Still;
impl FluidVelocity for Still {
    fn velocity(&self, _: [f64; 3]) -> [f64; 3] {
        [0.0; 3]
    }
}

/// Uniform flow.
pub struct Uniform(pub [f64; 3]);
impl FluidVelocity for Uniform {
    fn velocity(&self, _: [f64; 3]) -> [f64; 3] {
        self.0
    }
}

/// Plane Poiseuille flow along x between z = 0 and z = gap: u = 4 U z (gap − z) / gap².
pub struct PlaneChannel {
    pub gap: f64,
    pub u_max: f64,
}
impl FluidVelocity for PlaneChannel {
    fn velocity(&self, x: [f64; 3]) -> [f64; 3] {
        let z = x[2].clamp(0.0, self.gap);
        [
            4.0 * self.u_max * z * (self.gap - z) / (self.gap * self.gap),
            0.0,
            0.0,
        ]
    }
}

/// Square-duct-like flow along x in [0, s]² (y, z): u = U·16 η(1−η) ζ(1−ζ) (divergence-free).
pub struct Duct {
    pub side: f64,
    pub u_max: f64,
}
impl FluidVelocity for Duct {
    fn velocity(&self, x: [f64; 3]) -> [f64; 3] {
        let e = (x[1] / self.side).clamp(0.0, 1.0);
        let z = (x[2] / self.side).clamp(0.0, 1.0);
        [self.u_max * 16.0 * e * (1.0 - e) * z * (1.0 - z), 0.0, 0.0]
    }
}

/// Axisymmetric tube along x with radius R(x) linear from `r_in` at both ends to `r_throat` at
/// the middle; centre line at (c, c) in y, z. Lubrication Poiseuille profile with flow rate q,
/// streamlines r/R = const, so u_r = u_x (r/R) R'(x): exactly divergence-free.
#[derive(Clone)]
pub struct Constriction {
    pub length: f64,
    pub centre: f64,
    pub r_in: f64,
    pub r_throat: f64,
    pub q: f64,
}
impl Constriction {
    pub fn radius(&self, x: f64) -> (f64, f64) {
        let m = 0.5 * self.length;
        let s = ((x - m) / m).clamp(-1.0, 1.0);
        let r = self.r_throat + (self.r_in - self.r_throat) * s.abs();
        let dr = if x > 0.0 && x < self.length {
            (self.r_in - self.r_throat) * s.signum() / m
        } else {
            0.0
        };
        (r, dr)
    }
    /// Pore mask: voxel pore when its centre is inside R(x).
    pub fn mask(&self, dims: [usize; 3], h: f64) -> PoreMask {
        let mut pore = Vec::with_capacity(dims[0] * dims[1] * dims[2]);
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let x = (i as f64 + 0.5) * h;
                    let y = (j as f64 + 0.5) * h - self.centre;
                    let z = (k as f64 + 0.5) * h - self.centre;
                    pore.push((y * y + z * z).sqrt() < self.radius(x).0);
                }
            }
        }
        PoreMask::new(dims, h, pore)
    }
}
impl FluidVelocity for Constriction {
    fn velocity(&self, x: [f64; 3]) -> [f64; 3] {
        let (r_wall, dr) = self.radius(x[0]);
        let y = x[1] - self.centre;
        let z = x[2] - self.centre;
        let r = (y * y + z * z).sqrt();
        if r >= r_wall {
            return [0.0; 3];
        }
        let zeta = r / r_wall;
        let ux = 2.0 * self.q / (std::f64::consts::PI * r_wall * r_wall) * (1.0 - zeta * zeta);
        let ur = ux * zeta * dr;
        let (cy, cz) = if r > 0.0 { (y / r, z / r) } else { (0.0, 0.0) };
        [ux, ur * cy, ur * cz]
    }
}

/// All-pore box.
pub fn open_box(dims: [usize; 3], h: f64) -> PoreMask {
    PoreMask::new(dims, h, vec![true; dims[0] * dims[1] * dims[2]])
}

/// Box with solid for voxel layers k < `floor` (z).
pub fn floor_box(dims: [usize; 3], h: f64, floor: usize) -> PoreMask {
    let mut pore = Vec::new();
    for k in 0..dims[2] {
        for _ in 0..dims[1] * dims[0] {
            pore.push(k >= floor);
        }
    }
    PoreMask::new(dims, h, pore)
}

/// Quiet parameters: no gravity, no capture, tiny viscosity (drag negligible in contacts).
pub fn ballistic() -> DemParams {
    DemParams {
        gravity: [0.0; 3],
        fluid_viscosity: 1e-9,
        capture: CaptureParams {
            enabled: false,
            ..Default::default()
        },
        ..Default::default()
    }
}
