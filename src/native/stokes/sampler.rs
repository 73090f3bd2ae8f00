//! Fluid velocity at any point, interpolated from the MAC face velocities.
//!
//! Each component is interpolated on its own staggered grid: linearly along its own direction
//! between the two faces of the voxel that holds the point, and bilinearly across, between the
//! face-centre lines of that voxel and of its neighbours. Where a neighbour voxel is solid (or
//! the sample wall, or the inlet/outlet plane) its face values are replaced by the mirror image
//! of the own voxel's values with a minus sign (plus for a symmetry plane), exactly the ghost
//! values of the discretisation, so the interpolant
//! - reproduces every face velocity at its face centre (hence the face fluxes of the solution,
//!   whose discrete divergence is zero),
//! - vanishes on every wall face of the voxel that holds the point (normal component: the solid
//!   face value is 0; tangential: the mirrored ghost), and in solid voxels,
//! - is continuous inside the pore space and second-order accurate.
//!
//! Cost: 3 x 8 face look-ups through a dense index of the image (4 bytes per voxel).

use super::field::FluidField;
use super::{Drive, Sides};
use crate::geom::{linear, Dims};

const NONE: u32 = u32::MAX;

/// Point velocity queries on a solved field. Positions in metres, origin at the image corner
/// (of the solved grid, i.e. including buffer slices if any).
#[derive(Clone, Debug)]
pub struct VelocitySampler {
    dims: Dims,
    h: f64,
    axis: usize,
    periodic: [bool; 3],
    pressure_drive: bool,
    symmetry: bool,
    map: Vec<u32>,
    u: [Vec<f64>; 3],
    /// Outlet face velocity per cross-section position of the last slice (pressure drop).
    outlet: Vec<f64>,
}

impl VelocitySampler {
    pub(crate) fn new(f: &FluidField) -> Self {
        let dims = f.dims;
        let nv = dims[0] * dims[1] * dims[2];
        let mut map = vec![NONE; nv];
        for (n, &l) in f.cells.iter().enumerate() {
            map[l as usize] = n as u32;
        }
        let axis = f.axis.index();
        let mut outlet = Vec::new();
        let pressure_drive = matches!(f.drive, Drive::PressureDrop { .. });
        if pressure_drive {
            outlet = vec![0.0; nv / dims[axis]];
            for (&l, &v) in f.outlet_cells.iter().zip(&f.outlet_velocity) {
                outlet[slice_index(dims, axis, l as usize)] = v;
            }
        }
        VelocitySampler {
            dims,
            h: f.voxel_size,
            axis,
            periodic: f.periodic(),
            pressure_drive,
            symmetry: matches!(f.sides, Sides::Symmetry),
            map,
            u: f.face_velocity.clone(),
            outlet,
        }
    }

    /// Upper bound of the speed of [`Self::velocity`] anywhere, m/s: each component is
    /// interpolated from face values with weights of magnitude summing to at most one, so
    /// |u| ≤ √(Σ_c max |u_c|²) over the faces (outlet faces included).
    pub fn speed_bound(&self) -> f64 {
        let mut m = [0.0f64; 3];
        for (c, m) in m.iter_mut().enumerate() {
            *m = self.u[c].iter().fold(0.0, |a, v| a.max(v.abs()));
            if c == self.axis {
                *m = self.outlet.iter().fold(*m, |a, v| a.max(v.abs()));
            }
        }
        (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt()
    }

    #[inline(always)]
    fn cell(&self, p: [usize; 3]) -> u32 {
        self.map[linear(self.dims, p[0], p[1], p[2])]
    }

    /// Velocity component `c` on the low `c`-face of voxel `p` (`p[c]` may equal `dims[c]`: the
    /// high face of the last slice). Zero on solid faces.
    #[inline]
    pub(crate) fn face(&self, c: usize, p: [usize; 3]) -> f64 {
        let mut q = p;
        if q[c] == self.dims[c] {
            if self.periodic[c] {
                q[c] = 0;
            } else if self.pressure_drive && c == self.axis {
                q[c] -= 1;
                if self.cell(q) == NONE {
                    return 0.0;
                }
                return self.outlet[slice_index(self.dims, c, linear(self.dims, q[0], q[1], q[2]))];
            } else {
                return 0.0;
            }
        }
        let n = self.cell(q);
        if n == NONE {
            0.0
        } else {
            self.u[c][n as usize]
        }
    }

    /// Neighbour of voxel `p` in direction `t` (`up`): `Ok(Some(q))` a fluid voxel,
    /// `Ok(None)` a solid voxel or a wall/inlet/outlet plane (mirror −1), `Err(())` a symmetry
    /// plane (mirror +1).
    #[inline]
    fn side(&self, p: [usize; 3], t: usize, up: bool) -> Result<Option<[usize; 3]>, ()> {
        let mut q = p;
        if up {
            if p[t] + 1 < self.dims[t] {
                q[t] += 1;
            } else if self.periodic[t] {
                q[t] = 0;
            } else if t != self.axis && self.symmetry {
                return Err(());
            } else {
                return Ok(None);
            }
        } else if p[t] > 0 {
            q[t] -= 1;
        } else if self.periodic[t] {
            q[t] = self.dims[t] - 1;
        } else if t != self.axis && self.symmetry {
            return Err(());
        } else {
            return Ok(None);
        }
        Ok(if self.cell(q) == NONE { None } else { Some(q) })
    }

    /// Fluid velocity (m/s) at point `p` (m). Zero in solid voxels and outside the image.
    pub fn velocity(&self, p: [f64; 3]) -> [f64; 3] {
        let mut x = [0.0; 3];
        let mut cell = [0usize; 3];
        for t in 0..3 {
            x[t] = p[t] / self.h;
            if !(x[t] >= 0.0 && x[t] <= self.dims[t] as f64) {
                return [0.0; 3];
            }
            cell[t] = (x[t].floor() as usize).min(self.dims[t] - 1);
        }
        if self.cell(cell) == NONE {
            return [0.0; 3];
        }
        let mut out = [0.0; 3];
        for c in 0..3 {
            let t1 = (c + 1) % 3;
            let t2 = (c + 2) % 3;
            let s = x[c] - cell[c] as f64;
            let mut sides = [(0.0f64, Ok(None)); 2];
            for (k, &t) in [t1, t2].iter().enumerate() {
                let off = x[t] - (cell[t] as f64 + 0.5);
                let up = off >= 0.0;
                sides[k] = (off.abs(), self.side(cell, t, up));
            }
            let (b1, k1) = sides[0];
            let (b2, k2) = sides[1];
            let mut acc = 0.0;
            for (face_off, wf) in [(0usize, 1.0 - s), (1usize, s)] {
                if wf == 0.0 {
                    continue;
                }
                let mut f = cell;
                f[c] += face_off;
                let v00 = self.face(c, f);
                let other = |kind: &Result<Option<[usize; 3]>, ()>,
                             t: usize,
                             base: [usize; 3],
                             own: f64|
                 -> f64 {
                    match kind {
                        Ok(Some(q)) => {
                            let mut g = base;
                            g[t] = q[t];
                            self.face(c, g)
                        }
                        Ok(None) => -own,
                        Err(()) => own,
                    }
                };
                let v10 = other(&k1, t1, f, v00);
                let v01 = other(&k2, t2, f, v00);
                let v11 = match (&k1, &k2) {
                    (Ok(Some(_)), Ok(Some(_))) => {
                        let mut g = f;
                        if let Ok(Some(q)) = &k1 {
                            g[t1] = q[t1];
                        }
                        if let Ok(Some(q)) = &k2 {
                            g[t2] = q[t2];
                        }
                        self.face(c, g)
                    }
                    (Ok(Some(_)), _) => match &k2 {
                        Ok(None) => -v10,
                        _ => v10,
                    },
                    (_, Ok(Some(_))) => match &k1 {
                        Ok(None) => -v01,
                        _ => v01,
                    },
                    _ => {
                        let m1 = if matches!(k1, Ok(None)) { -1.0 } else { 1.0 };
                        let m2 = if matches!(k2, Ok(None)) { -1.0 } else { 1.0 };
                        m1 * m2 * v00
                    }
                };
                let v = (1.0 - b1) * (1.0 - b2) * v00
                    + b1 * (1.0 - b2) * v10
                    + (1.0 - b1) * b2 * v01
                    + b1 * b2 * v11;
                acc += wf * v;
            }
            out[c] = acc;
        }
        out
    }
}

fn slice_index(dims: Dims, axis: usize, l: usize) -> usize {
    let p = crate::geom::unlinear(dims, l);
    let (t0, t1) = match axis {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    p[t0] + dims[t0] * p[t1]
}
