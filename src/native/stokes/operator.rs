//! The discrete Stokes operator K = [A Bᵀ; B 0] on the sparse MAC grid, in voxel units
//! (h = 1, μ = 1), matrix-free.
//!
//! A: viscous operator of each face velocity (7-point, ghost-value no-slip on staircase walls,
//! half control volumes at inlet/outlet faces). Bᵀ: pressure gradient p_P − p_W across the face.
//! B = −div. Vectors are flat, structure of arrays: `[u_x (n) | u_y (n) | u_z (n) | p (n)]`,
//! zero at every entry that is not an unknown (inactive faces, ghost pressures).

use super::grid::{active_bit, half_bit, Grid, GHOST};
use super::par::{par_sum, par_sum_n, Out};

/// What drives the flow, in voxel units.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Rhs {
    /// Inlet pressure (outlet is 0); 0 for a body force.
    pub p_in: f64,
    /// Body force per unit volume along the axis; 0 for a pressure drop.
    pub force: f64,
}

/// Read access to a vector of f32 or f64.
pub(crate) trait Src: Sync {
    fn at(&self, i: usize) -> f64;
}
impl Src for [f32] {
    #[inline(always)]
    fn at(&self, i: usize) -> f64 {
        unsafe { *self.get_unchecked(i) as f64 }
    }
}
impl Src for [f64] {
    #[inline(always)]
    fn at(&self, i: usize) -> f64 {
        unsafe { *self.get_unchecked(i) }
    }
}

/// Right-hand side entry of face `c` of cell `i` (continuity rows have none).
#[inline(always)]
pub(crate) fn rhs(g: &Grid, rhs: &Rhs, i: usize, c: usize) -> f64 {
    if c != g.axis {
        return 0.0;
    }
    let m = g.mask[i];
    if m & active_bit(c) == 0 {
        return 0.0;
    }
    if g.pressure_drive {
        if m & GHOST != 0 {
            0.0 // -p_out with p_out = 0
        } else if m & half_bit(c) != 0 {
            rhs.p_in
        } else {
            0.0
        }
    } else {
        rhs.force * if m & half_bit(c) != 0 { 0.5 } else { 1.0 }
    }
}

/// Full row (K x)_i for the four unknowns of cell i. Branch-free on the geometry: missing
/// neighbours point at the dummy cell and inactive entries are zero.
#[inline(always)]
pub(crate) fn k_row<S: Src + ?Sized>(g: &Grid, i: usize, x: &S) -> [f64; 4] {
    let n = g.n;
    let m = g.mask[i];
    let nb = &g.nbr[i];
    let pi = x.at(3 * n + i);
    let mut y = [0.0; 4];
    let mut div = 0.0;
    for c in 0..3 {
        let off = c * n;
        let xi = x.at(off + i);
        let mut along = 0.0;
        let mut trans = 0.0;
        for d in 0..6 {
            let v = x.at(off + nb[d] as usize);
            if d / 2 == c {
                along += v;
            } else {
                trans += v;
            }
        }
        let hw = if m & half_bit(c) != 0 { 0.5 } else { 1.0 };
        let grad = if g.self_wrap[c] {
            0.0
        } else {
            pi - x.at(3 * n + nb[2 * c] as usize)
        };
        let s = g.diag(i, c) * xi - along - hw * trans + grad;
        y[c] = if m & active_bit(c) != 0 { s } else { 0.0 };
        if !g.self_wrap[c] {
            div += xi - x.at(off + nb[2 * c + 1] as usize);
        }
    }
    y[3] = if m & GHOST != 0 { 0.0 } else { div };
    y
}

/// out = b − K x (f64 arithmetic, stored as f32); returns ‖b − K x‖².
pub(crate) fn residual<S: Src + ?Sized>(g: &Grid, r: &Rhs, x: &S, out: &mut [f32]) -> f64 {
    let n = g.n;
    let o = Out::new(out);
    par_sum(n, |rg| {
        let mut s = 0.0;
        for i in rg {
            let y = k_row(g, i, x);
            for c in 0..4 {
                let b = if c < 3 { rhs(g, r, i, c) } else { 0.0 };
                let v = b - y[c];
                s += v * v;
                unsafe { o.set(c * n + i, v as f32) };
            }
        }
        s
    })
}

/// ‖b‖² (for relative residuals).
pub(crate) fn rhs_norm2(g: &Grid, r: &Rhs) -> f64 {
    par_sum(g.n, |rg| {
        let mut s = 0.0;
        for i in rg {
            let b = rhs(g, r, i, g.axis);
            s += b * b;
        }
        s
    })
}

/// MINRES step: t = (K z)/γ − β v_prev, written over `v_prev`; returns ⟨K z, z⟩.
pub(crate) fn k_step(g: &Grid, z: &[f32], inv_gamma: f64, beta: f64, v_prev: &mut [f32]) -> f64 {
    let n = g.n;
    let o = Out::new(v_prev);
    par_sum(n, |rg| {
        let mut s = 0.0;
        for i in rg {
            let y = k_row(g, i, z);
            for (c, yc) in y.iter().enumerate() {
                let j = c * n + i;
                let zj = z[j] as f64;
                s += yc * zj;
                let t = yc * inv_gamma - beta * unsafe { o.get(j) } as f64;
                unsafe { o.set(j, t as f32) };
            }
        }
        s
    })
}

/// Flow rate along the axis in voxel units: Σ w_f u_f over axis faces / n_axis.
pub(crate) fn flow_rate<S: Src + ?Sized>(g: &Grid, x: &S) -> f64 {
    let off = g.axis * g.n;
    par_sum(g.n, |rg| {
        let mut s = 0.0;
        for i in rg {
            s += g.axis_weight(i) * x.at(off + i);
        }
        s
    }) / g.dims[g.axis] as f64
}

/// Σ_i a_i b_i over all entries.
pub(crate) fn dot(a: &[f32], b: &[f32]) -> f64 {
    par_sum(a.len(), |rg| {
        let mut s = 0.0f64;
        for i in rg {
            s += a[i] as f64 * b[i] as f64;
        }
        s
    })
}

/// Sums of `[Σ w u_axis over inlet faces, Σ over outlet faces]` (pressure drive only).
pub(crate) fn inlet_outlet(g: &Grid, x: &[f64]) -> [f64; 2] {
    let off = g.axis * g.n;
    par_sum_n(g.n, |rg| {
        let mut s = [0.0; 2];
        for i in rg {
            let m = g.mask[i];
            if m & half_bit(g.axis) != 0 {
                if m & GHOST != 0 {
                    s[1] += x[off + i];
                } else {
                    s[0] += x[off + i];
                }
            }
        }
        s
    })
}

#[cfg(test)]
mod unit {
    use super::*;
    use crate::native::stokes::tests::random_spheres;
    use crate::native::stokes::{Drive, Sides, StokesParams};

    /// K is symmetric on every kind of boundary (half control volumes, ghosts, wraps).
    #[test]
    fn k_is_symmetric() {
        let mask = random_spheres(10, 4, 2.5, 3);
        for (drive, sides) in [
            (Drive::PressureDrop { pa: 1.0 }, Sides::Wall),
            (Drive::PressureDrop { pa: 1.0 }, Sides::Symmetry),
            (Drive::PressureDrop { pa: 1.0 }, Sides::Periodic),
            (Drive::BodyForce { pa_per_m: 1.0 }, Sides::Wall),
        ] {
            let p = StokesParams {
                drive,
                sides,
                ..Default::default()
            };
            let g = Grid::build(&mask, &p).unwrap();
            let n = g.n;
            let mk = |seed: usize| -> Vec<f64> {
                let mut v = vec![0.0; 4 * n];
                for i in 0..n {
                    for c in 0..4 {
                        let on = if c < 3 {
                            g.mask[i] & active_bit(c) != 0
                        } else {
                            !g.is_ghost(i)
                        };
                        if on {
                            v[c * n + i] = (((i * 31 + c * 7 + seed * 13) % 17) as f64) - 8.0;
                        }
                    }
                }
                v
            };
            let (a, b) = (mk(1), mk(2));
            let ka: Vec<f64> = (0..n)
                .flat_map(|i| k_row(&g, i, &a[..]))
                .collect::<Vec<_>>();
            let kb: Vec<f64> = (0..n)
                .flat_map(|i| k_row(&g, i, &b[..]))
                .collect::<Vec<_>>();
            // k_row returns cell-major [4] blocks: reorder to block layout
            let at = |v: &Vec<f64>, c: usize, i: usize| v[i * 4 + c];
            let mut s1 = 0.0;
            let mut s2 = 0.0;
            for i in 0..n {
                for c in 0..4 {
                    s1 += at(&ka, c, i) * b[c * n + i];
                    s2 += a[c * n + i] * at(&kb, c, i);
                }
            }
            assert!(
                (s1 - s2).abs() < 1e-9 * s1.abs().max(1.0),
                "{drive:?} {sides:?}: {s1} vs {s2}"
            );
        }
    }
}
