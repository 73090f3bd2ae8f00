//! Preconditioned MINRES on the symmetric indefinite Stokes system, in mixed precision.
//!
//! The Krylov vectors and the multigrid live in f32 (half the memory and memory traffic); the
//! solution x and every true residual b − K x are f64. MINRES is restarted from the f64
//! residual whenever its (preconditioned) residual estimate fell by `INNER_REDUCTION`: iterative
//! refinement, so the converged field is as accurate as an all-f64 solve. The preconditioner is
//! block diagonal (5 Krylov vectors), diag(V-cycle for A, s·I for the pressure), i.e. the Schur complement
//! B A⁻¹ Bᵀ is approximated by the pressure mass matrix over the viscosity (unit voxels).
//!
//! Stopping: on the flow rate. With Q_k the flow rate after iteration k, the solve has converged
//! when |Q_k − Q_{k−W}| ≤ tol·|Q_k| (W = `WINDOW` iterations, i.e. the change over W steps, which
//! is stricter than a per-step change) and the preconditioned residual has fallen below
//! `RES_GUARD_FACTOR`·tol of its zero-start value and, with a pressure drop, inlet and outlet
//! flow agree to `BALANCE_FACTOR`·tol (guards against a Q that stagnates before convergence).

use super::error::StokesError;
use super::grid::Grid;
use super::multigrid::{Fine, Multigrid};
use super::operator::{flow_rate, k_step, residual, Rhs};
use super::par::{par_for, par_sum, Out};
use super::schur::Schur;

pub(crate) const WINDOW: usize = 10;
const INNER_REDUCTION: f64 = 1e-4;
const RES_GUARD_FACTOR: f64 = 1e3;
const BALANCE_FACTOR: f64 = 10.0;

pub(crate) struct KrylovConfig {
    pub tol: f64,
    pub max_iter: usize,
}

pub(crate) struct Outcome {
    pub iterations: usize,
    pub converged: bool,
    /// Preconditioned residual estimate relative to that of a zero start, per iteration.
    pub history: Vec<f64>,
    /// Flow rate (voxel units) per iteration.
    pub q_history: Vec<f64>,
    /// True residual ‖b − Kx‖/‖b‖ at the end.
    pub final_residual: f64,
    pub restarts: usize,
}

/// Progress callback arguments: iteration, flow rate (voxel units), relative change over the
/// window, relative residual estimate.
pub(crate) type Report<'a> = &'a mut dyn FnMut(usize, f64, f64, f64);

/// z = M⁻¹ v; returns ⟨z, v⟩.
fn precond(g: &Grid, mg: &mut Multigrid<3>, schur: &mut Schur, v: &[f32], z: &mut [f32]) -> f64 {
    let n = g.n;
    let du = mg.vcycle(&Fine(g), v, z);
    let (zu, zp) = z.split_at_mut(3 * n);
    let _ = zu;
    let dp = schur.apply(g, &v[3 * n..], zp, mg.scratch());
    du + dp
}

/// With a pressure drop: inlet and outlet flow agree to `BALANCE_FACTOR`·tol (mass balance of
/// the whole sample, a check the flow-rate plateau alone can miss).
fn balanced(g: &Grid, x: &[f64], q: f64, tol: f64) -> bool {
    if !g.pressure_drive {
        return true;
    }
    let [a, b] = super::operator::inlet_outlet(g, x);
    (a - b).abs() <= BALANCE_FACTOR * tol * q.abs()
}

pub(crate) fn minres(
    g: &Grid,
    rhs: &Rhs,
    mg: &mut Multigrid<3>,
    schur: &mut Schur,
    x: &mut [f64],
    cfg: &KrylovConfig,
    report: Report,
) -> Result<Outcome, StokesError> {
    let n = g.n;
    let len = 4 * n;
    let na = g.dims[g.axis] as f64;
    let axis = g.axis;
    let mut v_prev = vec![0.0f32; len];
    let mut v = vec![0.0f32; len];
    let mut z = vec![0.0f32; len];
    let mut w_prev = vec![0.0f32; len];
    let mut w = vec![0.0f32; len];
    let bnorm = super::operator::rhs_norm2(g, rhs).sqrt();
    let mut out = Outcome {
        iterations: 0,
        converged: false,
        history: Vec::new(),
        q_history: Vec::new(),
        final_residual: 0.0,
        restarts: 0,
    };
    if bnorm == 0.0 {
        x.iter_mut().for_each(|v| *v = 0.0);
        out.converged = true;
        return Ok(out);
    }
    // reference: preconditioned norm of b (residual of a zero start)
    residual(g, rhs, &w[..], &mut v);
    let gamma_b = precond(g, mg, schur, &v, &mut z).sqrt();
    if !(gamma_b.is_finite() && gamma_b > 0.0) {
        return Err(StokesError::Breakdown {
            iterations: 0,
            reason: "preconditioner is not positive definite on the right-hand side".into(),
        });
    }
    let guard = (RES_GUARD_FACTOR * cfg.tol).min(1e-2);
    let mut q;
    let mut it = 0usize;
    'outer: loop {
        let r2 = residual(g, rhs, &x[..], &mut v);
        if !r2.is_finite() {
            return Err(StokesError::Breakdown {
                iterations: it,
                reason: "non-finite residual".into(),
            });
        }
        q = flow_rate(g, &x[..]);
        v_prev.iter_mut().for_each(|a| *a = 0.0);
        w.iter_mut().for_each(|a| *a = 0.0);
        w_prev.iter_mut().for_each(|a| *a = 0.0);
        let g2 = precond(g, mg, schur, &v, &mut z);
        if g2.is_nan() || g2 <= 0.0 {
            if g2 == 0.0 {
                out.converged = true;
                break 'outer;
            }
            return Err(StokesError::Breakdown {
                iterations: it,
                reason: format!("indefinite preconditioner (γ² = {g2:e})"),
            });
        }
        let mut gamma = g2.sqrt();
        let eta0 = gamma;
        let mut eta = gamma;
        let mut gamma_prev = 1.0f64;
        let (mut c_prev, mut c, mut s_prev, mut s) = (1.0f64, 1.0f64, 0.0f64, 0.0f64);
        loop {
            if it >= cfg.max_iter {
                break 'outer;
            }
            let kz = k_step(g, &z, 1.0 / gamma, gamma / gamma_prev, &mut v_prev);
            let delta = kz / (gamma * gamma);
            let a2 = s * delta + c_prev * c * gamma;
            let a3 = s_prev * gamma;
            // v_{j+1} = t − (δ/γ) v_j (over v_prev); w̃ = z_j/γ − a3 w_{j−1} − a2 w_j (over w_prev)
            {
                let f = (delta / gamma) as f32;
                let ov = Out::new(&mut v_prev);
                let ow = Out::new(&mut w_prev);
                let vr: &[f32] = &v;
                let wr: &[f32] = &w;
                let zr: &[f32] = &z;
                let (ig, f3, f2) = ((1.0 / gamma) as f32, a3 as f32, a2 as f32);
                par_for(len, |rg| {
                    for j in rg {
                        unsafe {
                            ov.set(j, ov.get(j) - f * vr[j]);
                            ow.set(j, zr[j] * ig - f3 * ow.get(j) - f2 * wr[j]);
                        }
                    }
                });
            }
            // z_{j+1} over z_j
            let gn2 = precond(g, mg, schur, &v_prev, &mut z);
            if !gn2.is_finite() || gn2 < 0.0 {
                if gn2 < 0.0 && gn2.abs() < 1e-12 * eta0 * eta0 {
                    // round-off at convergence
                } else {
                    return Err(StokesError::Breakdown {
                        iterations: it,
                        reason: format!("indefinite or non-finite preconditioned norm ({gn2:e})"),
                    });
                }
            }
            let gamma_new = gn2.max(0.0).sqrt();
            let a0 = c * delta - c_prev * s * gamma;
            let a1 = (a0 * a0 + gamma_new * gamma_new).sqrt();
            if a1 == 0.0 || !a1.is_finite() {
                return Err(StokesError::Breakdown {
                    iterations: it,
                    reason: "MINRES rotation broke down".into(),
                });
            }
            let c_new = a0 / a1;
            let s_new = gamma_new / a1;
            let step = c_new * eta;
            // w_{j+1} = w̃ / a1; x += c η w_{j+1}
            let dq = {
                let ow = Out::new(&mut w_prev);
                let ox = Out::new(x);
                let i1 = (1.0 / a1) as f32;
                par_sum(n, |rg| {
                    let mut sq = 0.0;
                    for i in rg.clone() {
                        for cc in 0..4 {
                            let j = cc * n + i;
                            let wn = unsafe { ow.get(j) * i1 };
                            unsafe {
                                ow.set(j, wn);
                                ox.set(j, ox.get(j) + step * wn as f64);
                            }
                            if cc == axis {
                                sq += g.axis_weight(i) * wn as f64;
                            }
                        }
                    }
                    sq
                })
            };
            q += step * dq / na;
            eta *= -s_new;
            std::mem::swap(&mut v_prev, &mut v);
            std::mem::swap(&mut w_prev, &mut w);
            gamma_prev = gamma;
            gamma = gamma_new;
            c_prev = c;
            c = c_new;
            s_prev = s;
            s = s_new;
            it += 1;
            if !q.is_finite() {
                return Err(StokesError::Breakdown {
                    iterations: it,
                    reason: "non-finite flow rate".into(),
                });
            }
            let rel = eta.abs() / gamma_b;
            out.history.push(rel);
            out.q_history.push(q);
            let k = out.q_history.len();
            let change = if k > WINDOW {
                (q - out.q_history[k - 1 - WINDOW]).abs() / q.abs().max(1e-300)
            } else {
                f64::INFINITY
            };
            report(it, q, change, rel);
            if (change <= cfg.tol && rel <= guard && balanced(g, x, q, cfg.tol))
                || gamma_new == 0.0
                || rel < 1e-13
            {
                out.converged = true;
                break 'outer;
            }
            if eta.abs() <= INNER_REDUCTION * eta0 {
                out.restarts += 1;
                continue 'outer;
            }
        }
    }
    let r2 = residual(g, rhs, &x[..], &mut v);
    out.final_residual = r2.sqrt() / bnorm;
    out.iterations = it;
    Ok(out)
}
