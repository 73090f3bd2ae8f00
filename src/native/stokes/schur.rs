//! Darcy-scale approximation of the pressure Schur complement S = B A⁻¹ Bᵀ.
//!
//! At the pore scale S behaves like the pressure mass matrix / μ; at the scale of the sample it
//! behaves like a Darcy operator, −div(k(x) grad), with the local pore-scale permeability k(x).
//! A pressure gradient that varies slowly across a pore drives the face velocities
//! u ≈ A⁻¹ (grad p) ≈ w ⊙ grad p with w = A⁻¹ 1, the viscous response to a unit force on every
//! face (Poiseuille-like profiles, small in throats, large in pore bodies). So
//! S ≈ B diag(w) Bᵀ =: L_w at long wavelengths, a weighted pressure Laplacian with Neumann
//! walls and Dirichlet inlet/outlet (the row-sum-lumped, "SIMPLEC"-type Schur complement).
//! The preconditioner combines both limits (as Cahouet–Chabard do for generalised Stokes):
//! S⁻¹ ≈ s·I + α·L_w⁻¹, with L_w⁻¹ one V-cycle of the same aggregation multigrid. Without the
//! second term the MINRES iteration count grows like the sample length over the pore size (on
//! the Berea crop it did not reach 10⁻⁶ in 400 iterations); with it, it stays bounded.
//!
//! w is computed once per solve by a few multigrid-preconditioned CG steps on A w = 1.

use super::grid::{Grid, GHOST};
use super::multigrid::{Fine, MgConfig, Multigrid, Stencil};
use super::operator::dot;
use super::par::{par_for, par_sum, Out};

const CG_STEPS: usize = 3;
/// s and α of S⁻¹ ≈ s·I + α·L_w⁻¹ (Berea 100³ crop: 147 iterations at (1, 1), 126 at (0.5, 1.5),
/// 825 without the Darcy term).
pub(crate) const MASS_SCALE: f32 = 0.5;
pub(crate) const DARCY_SCALE: f32 = 1.5;

/// w stored as bfloat16 (the upper half of an f32): 0.4 % precision is plenty for a
/// preconditioner, and it saves 6 bytes per voxel.
#[inline(always)]
fn bf(v: u16) -> f32 {
    f32::from_bits((v as u32) << 16)
}

/// The weighted pressure Laplacian L_w = B diag(w) Bᵀ on the fine grid.
pub(crate) struct PressureOp<'a> {
    g: &'a Grid,
    w: &'a [[u16; 3]],
}

impl PressureOp<'_> {
    #[inline(always)]
    fn diag_of(&self, i: usize) -> f32 {
        let g = self.g;
        if g.mask[i] & GHOST != 0 {
            return 0.0;
        }
        let nb = &g.nbr[i];
        let mut d = 0.0;
        for c in 0..3 {
            if g.self_wrap[c] {
                continue;
            }
            d += bf(self.w[i][c]) + bf(self.w[nb[2 * c + 1] as usize][c]);
        }
        d
    }
}

impl Stencil<1> for PressureOp<'_> {
    fn n(&self) -> usize {
        self.g.n
    }
    fn diag(&self, i: usize, _c: usize) -> f32 {
        self.diag_of(i)
    }
    #[inline(always)]
    fn inv_diag(&self, i: usize) -> [f32; 1] {
        let d = self.diag_of(i);
        [if d > 0.0 { 1.0 / d } else { 0.0 }]
    }
    #[inline(always)]
    fn apply3(&self, i: usize, z: &[f32]) -> [f32; 1] {
        let g = self.g;
        let nb = &g.nbr[i];
        let zi = z[i];
        let mut s = 0.0;
        for c in 0..3 {
            if g.self_wrap[c] {
                continue;
            }
            let lo = nb[2 * c] as usize;
            let hi = nb[2 * c + 1] as usize;
            s += bf(self.w[i][c]) * (zi - z[lo]) + bf(self.w[hi][c]) * (zi - z[hi]);
        }
        [s]
    }
    fn offdiag(&self, i: usize, _c: usize, f: &mut dyn FnMut(usize, usize, f32)) {
        let g = self.g;
        if g.mask[i] & GHOST != 0 {
            return;
        }
        let nb = &g.nbr[i];
        for c in 0..3 {
            if g.self_wrap[c] {
                continue;
            }
            let lo = nb[2 * c] as usize;
            if g.mask[lo] & GHOST == 0 && self.w[i][c] != 0 {
                f(2 * c, lo, -bf(self.w[i][c]));
            }
            let hi = nb[2 * c + 1] as usize;
            if g.mask[hi] & GHOST == 0 && self.w[hi][c] != 0 {
                f(2 * c + 1, hi, -bf(self.w[hi][c]));
            }
        }
    }
}

pub(crate) struct Schur {
    w: Vec<[u16; 3]>,
    mg: Multigrid<1>,
    pub scale: f32,
    pub alpha: f32,
}

impl Schur {
    pub fn build(
        g: &Grid,
        vmg: &mut Multigrid<3>,
        keys: &[u64],
        cfg: MgConfig,
        scale: f32,
        alpha: f32,
    ) -> Schur {
        let w = viscous_response(g, vmg);
        let mg = Multigrid::<1>::build(&PressureOp { g, w: &w }, keys, cfg, false);
        Schur {
            w,
            mg,
            scale,
            alpha,
        }
    }

    pub fn bytes(&self) -> usize {
        self.w.len() * 6 + self.mg.bytes()
    }

    /// z_p = s·v_p + α·L_w⁻¹ v_p on the pressure block; returns ⟨z_p, v_p⟩.
    /// `scratch`: a work vector of at least n entries (lent by the velocity hierarchy).
    pub fn apply(&mut self, g: &Grid, vp: &[f32], zp: &mut [f32], scratch: &mut Vec<f32>) -> f64 {
        let n = g.n;
        let op = PressureOp { g, w: &self.w };
        self.mg.vcycle_with(&op, vp, zp, scratch);
        let (s, a) = (self.scale, self.alpha);
        let oz = Out::new(zp);
        par_sum(n, |rg| {
            let mut acc = 0.0f64;
            for i in rg {
                let vi = vp[i];
                let val = if g.mask[i] & GHOST != 0 {
                    0.0
                } else {
                    s * vi + a * unsafe { oz.get(i) }
                };
                unsafe { oz.set(i, val) };
                acc += (val * vi) as f64;
            }
            acc
        })
    }
}

/// w ≈ A⁻¹ 1 on every active face: CG preconditioned by the velocity V-cycle.
fn viscous_response(g: &Grid, vmg: &mut Multigrid<3>) -> Vec<[u16; 3]> {
    let n = g.n;
    let fine = Fine(g);
    let len = 3 * n;
    let mut b = vec![0.0f32; len];
    for i in 0..n {
        let inv = fine.inv_diag(i);
        for c in 0..3 {
            if inv[c] != 0.0 {
                b[c * n + i] = 1.0;
            }
        }
    }
    let mut x = vec![0.0f32; len];
    let mut r = b;
    let mut z = vec![0.0f32; len];
    let mut q = vec![0.0f32; len];
    vmg.vcycle(&fine, &r, &mut z);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    for _ in 0..CG_STEPS {
        {
            let oq = Out::new(&mut q);
            let pr: &[f32] = &p;
            par_for(n, |rg| {
                for i in rg {
                    let inv = fine.inv_diag(i);
                    let ap = fine.apply3(i, pr);
                    for c in 0..3 {
                        unsafe { oq.set(c * n + i, if inv[c] != 0.0 { ap[c] } else { 0.0 }) };
                    }
                }
            });
        }
        let pq = dot(&p, &q);
        if pq.is_nan() || pq <= 0.0 || rz.is_nan() || rz <= 0.0 {
            break;
        }
        let alpha = (rz / pq) as f32;
        for j in 0..len {
            x[j] += alpha * p[j];
            r[j] -= alpha * q[j];
        }
        vmg.vcycle(&fine, &r, &mut z);
        let rz_new = dot(&r, &z);
        let beta = (rz_new / rz) as f32;
        rz = rz_new;
        for j in 0..len {
            p[j] = z[j] + beta * p[j];
        }
    }
    let to_bf = |v: f32| (v.max(0.0).to_bits().wrapping_add(0x8000) >> 16) as u16;
    (0..n)
        .map(|i| [to_bf(x[i]), to_bf(x[n + i]), to_bf(x[2 * n + i])])
        .collect()
}
