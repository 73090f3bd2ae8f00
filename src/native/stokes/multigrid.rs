//! Geometric-aggregation multigrid for the viscous block A (one scalar Laplacian per velocity
//! component, all three cycled together).
//!
//! Coarse cells are the 2x2x2 blocks of the finer level that hold fluid (contiguous ranges in
//! Morton order). A coarse unknown aggregates the active faces of one component inside a block,
//! and the coarse operator is the Galerkin product Pᵀ A P with that piecewise-constant P: it
//! keeps every fine coupling, so thin throats and the no-slip (diagonal) terms of the walls
//! survive coarsening, which rediscretising a coarsened image would lose. The coarse correction
//! is scaled by `OMEGA_C` (piecewise-constant prolongation overweights the coarse operator),
//! smoothing is Chebyshev in D⁻¹A (symmetric, parallel, deterministic), the coarsest level is a
//! dense Cholesky solve. The cycle is a fixed symmetric positive definite linear operator, as
//! MINRES requires.

use super::grid::{active_bit, half_bit, Grid, NONE};
use super::par::{par_for, par_sum, Out};

const MIN_COARSE: usize = 150;
const MAX_LEVELS: usize = 16;

/// Smoother and cycle settings.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MgConfig {
    pub degree: usize,
    pub ratio: f64,
    pub omega_c: f32,
}

impl Default for MgConfig {
    fn default() -> Self {
        // measured on SC cells and Berea crops: degree 2 (3: fewer iterations, more time;
        // 1: many more iterations), over-correction 1.6 (1.0: ~2x the iterations)
        MgConfig {
            degree: 2,
            ratio: 6.0,
            omega_c: 1.6,
        }
    }
}

/// A level's operator as seen by the smoother and the coarsening.
pub(crate) trait Stencil<const NC: usize>: Sync {
    fn n(&self) -> usize;
    fn diag(&self, i: usize, c: usize) -> f32;
    /// Inverse diagonal, 0 where the unknown does not exist.
    fn inv_diag(&self, i: usize) -> [f32; NC];
    /// (A z)_i for the NC components (meaningless where the unknown does not exist).
    fn apply3(&self, i: usize, z: &[f32]) -> [f32; NC];
    fn offdiag(&self, i: usize, c: usize, f: &mut dyn FnMut(usize, usize, f32));
}

pub(crate) struct Fine<'a>(pub &'a Grid);

impl Stencil<3> for Fine<'_> {
    fn n(&self) -> usize {
        self.0.n
    }
    fn diag(&self, i: usize, c: usize) -> f32 {
        if self.0.mask[i] & active_bit(c) == 0 {
            0.0
        } else {
            self.0.diag32(i, c)
        }
    }
    #[inline(always)]
    fn inv_diag(&self, i: usize) -> [f32; 3] {
        let g = self.0;
        [0, 1, 2].map(|c| {
            let d = g.diag32(i, c);
            if d > 0.0 {
                1.0 / d
            } else {
                0.0
            }
        })
    }
    #[inline(always)]
    fn apply3(&self, i: usize, z: &[f32]) -> [f32; 3] {
        let g = self.0;
        let m = g.mask[i];
        let n = g.n;
        let nb = &g.nbr[i];
        let mut y = [0.0f32; 3];
        for c in 0..3 {
            let off = c * n;
            let mut along = 0.0f32;
            let mut trans = 0.0f32;
            for d in 0..6 {
                let v = z[off + nb[d] as usize];
                if d / 2 == c {
                    along += v;
                } else {
                    trans += v;
                }
            }
            let hw = if m & half_bit(c) != 0 { 0.5 } else { 1.0 };
            y[c] = g.diag32(i, c) * z[off + i] - along - hw * trans;
        }
        y
    }
    fn offdiag(&self, i: usize, c: usize, f: &mut dyn FnMut(usize, usize, f32)) {
        let g = self.0;
        let m = g.mask[i];
        let half = m & half_bit(c) != 0;
        for d in 0..6 {
            let q = g.nbr[i][d] as usize;
            if q != g.dummy() && g.mask[q] & active_bit(c) != 0 {
                f(d, q, if half && d / 2 != c { -0.5 } else { -1.0 });
            }
        }
    }
}

/// A coarse level: Galerkin 7-point stencils on coarse cells. The last cell is a dummy (no
/// unknowns, zero couplings) that missing neighbours point at.
struct Level<const NC: usize> {
    n: usize,
    nbr: Vec<[u32; 6]>,
    diag: Vec<[f32; NC]>,
    /// `offp[i][c][t]`: coupling of component c to the +t neighbour.
    offp: Vec<[[f32; 3]; NC]>,
    /// Children of coarse cell i in the finer level: `start[i]..start[i+1]`.
    start: Vec<u32>,
}

impl<const NC: usize> Stencil<NC> for Level<NC> {
    fn n(&self) -> usize {
        self.n
    }
    fn diag(&self, i: usize, c: usize) -> f32 {
        self.diag[i][c]
    }
    #[inline(always)]
    fn inv_diag(&self, i: usize) -> [f32; NC] {
        self.diag[i].map(|d| if d > 0.0 { 1.0 / d } else { 0.0 })
    }
    #[inline(always)]
    fn apply3(&self, i: usize, z: &[f32]) -> [f32; NC] {
        let n = self.n;
        let nb = &self.nbr[i];
        let op = &self.offp[i];
        let on = [
            &self.offp[nb[0] as usize],
            &self.offp[nb[2] as usize],
            &self.offp[nb[4] as usize],
        ];
        let mut y = [0.0f32; NC];
        for c in 0..NC {
            let off = c * n;
            let mut s = self.diag[i][c] * z[off + i];
            for t in 0..3 {
                s += op[c][t] * z[off + nb[2 * t + 1] as usize]
                    + on[t][c][t] * z[off + nb[2 * t] as usize];
            }
            y[c] = s;
        }
        y
    }
    fn offdiag(&self, i: usize, c: usize, f: &mut dyn FnMut(usize, usize, f32)) {
        let nb = &self.nbr[i];
        let last = (self.n - 1) as u32;
        for t in 0..3 {
            let q = nb[2 * t + 1];
            if q != last && self.offp[i][c][t] != 0.0 {
                f(2 * t + 1, q as usize, self.offp[i][c][t]);
            }
            let q = nb[2 * t];
            if q != last && self.offp[q as usize][c][t] != 0.0 {
                f(2 * t, q as usize, self.offp[q as usize][c][t]);
            }
        }
    }
}

/// Dense Cholesky factors of the coarsest level, per component.
struct Coarsest {
    /// For each component: the coarse cells with that unknown, and the factor (row-major, lower).
    idx: Vec<Vec<usize>>,
    l: Vec<Vec<f64>>,
}

struct Work {
    b: Vec<f32>,
    z: Vec<f32>,
    d: Vec<f32>,
}

/// The hierarchy and its work vectors.
pub(crate) struct Multigrid<const NC: usize> {
    cfg: MgConfig,
    levels: Vec<Level<NC>>,
    /// Upper eigenvalue bound of D⁻¹A per level (0 = fine).
    hi: Vec<f64>,
    work: Vec<Work>,
    coarsest: Coarsest,
}

pub(crate) fn keys(g: &Grid) -> Vec<u64> {
    (0..g.n).map(|i| key_of(g, i)).collect()
}

fn key_of(g: &Grid, i: usize) -> u64 {
    if i == g.dummy() {
        return u64::MAX; // stays the last cell, alone, on every level
    }
    let c = g.coord(i);
    super::grid::morton(c[0], c[1], c[2])
}

impl<const NC: usize> Multigrid<NC> {
    /// `fine_scratch`: allocate the fine-level work vector (else it is lent at each cycle, see
    /// [`Multigrid::vcycle_with`]).
    pub fn build<S: Stencil<NC>>(
        fine: &S,
        keys: &[u64],
        cfg: MgConfig,
        fine_scratch: bool,
    ) -> Multigrid<NC> {
        let mut levels: Vec<Level<NC>> = Vec::new();
        let mut keys: Vec<u64> = keys.to_vec();
        let mut hi = vec![lambda_max(fine)];
        loop {
            let finer_n = if let Some(l) = levels.last() {
                l.n
            } else {
                fine.n()
            };
            if finer_n <= MIN_COARSE || levels.len() + 1 >= MAX_LEVELS {
                break;
            }
            let (lvl, ck) = match levels.last() {
                None => coarsen(fine, &keys),
                Some(l) => coarsen(l, &keys),
            };
            if lvl.n as f64 > 0.9 * finer_n as f64 {
                break;
            }
            keys = ck;
            hi.push(lambda_max(&lvl));
            levels.push(lvl);
        }
        let coarsest = match levels.last() {
            None => factor(fine),
            Some(l) => factor(l),
        };
        let mut work = vec![Work {
            b: Vec::new(),
            z: Vec::new(),
            d: if fine_scratch {
                vec![0.0; NC * fine.n()]
            } else {
                Vec::new()
            },
        }];
        for l in &levels {
            work.push(Work {
                b: vec![0.0; NC * l.n],
                z: vec![0.0; NC * l.n],
                d: vec![0.0; NC * l.n],
            });
        }
        Multigrid {
            cfg,
            levels,
            hi,
            work,
            coarsest,
        }
    }

    pub fn n_levels(&self) -> usize {
        self.levels.len() + 1
    }

    pub fn bytes(&self) -> usize {
        let mut b = self.work[0].d.len() * 4;
        for (l, w) in self.levels.iter().zip(&self.work[1..]) {
            b += l.n * (24 + 16 * NC + 4) + 4 * (w.b.len() + w.z.len() + w.d.len());
        }
        for c in 0..NC {
            b += self.coarsest.l[c].len() * 8 + self.coarsest.idx[c].len() * 8;
        }
        b
    }

    /// The fine-level work vector (to lend to another hierarchy between cycles).
    pub fn scratch(&mut self) -> &mut Vec<f32> {
        &mut self.work[0].d
    }

    /// As [`Multigrid::vcycle`] with a borrowed fine-level work vector (≥ NC·n entries).
    pub fn vcycle_with<S: Stencil<NC>>(
        &mut self,
        fine: &S,
        b: &[f32],
        z: &mut [f32],
        scratch: &mut Vec<f32>,
    ) -> f64 {
        std::mem::swap(&mut self.work[0].d, scratch);
        let r = self.vcycle(fine, b, z);
        std::mem::swap(&mut self.work[0].d, scratch);
        r
    }

    /// z ≈ A⁻¹ b (first NC·n entries of both); returns Σ z·b over them.
    pub fn vcycle<S: Stencil<NC>>(&mut self, fine: &S, b: &[f32], z: &mut [f32]) -> f64 {
        let mut work = std::mem::take(&mut self.work);
        let dot = if self.levels.is_empty() {
            solve_coarsest(&self.coarsest, fine, b, z);
            (0..NC * fine.n()).map(|j| z[j] as f64 * b[j] as f64).sum()
        } else {
            let (w0, rest) = work.split_at_mut(1);
            self.cycle(fine, 0, b, z, &mut w0[0].d, rest)
        };
        self.work = work;
        dot
    }

    fn cycle<S: Stencil<NC>>(
        &self,
        op: &S,
        l: usize,
        b: &[f32],
        z: &mut [f32],
        d: &mut [f32],
        rest: &mut [Work],
    ) -> f64 {
        let n = op.n();
        let deg = self.cfg.degree;
        chebyshev(op, b, z, d, self.hi[l], self.cfg.ratio, deg, true);
        let coarse = &self.levels[l];
        let (wc, rest2) = rest.split_at_mut(1);
        let wc = &mut wc[0];
        // restrict the residual
        {
            let nc = coarse.n;
            let ob = Out::new(&mut wc.b);
            let zr: &[f32] = z;
            par_for(nc, |rg| {
                for ci in rg {
                    let mut s = [0.0f32; NC];
                    for p in coarse.start[ci] as usize..coarse.start[ci + 1] as usize {
                        let inv = op.inv_diag(p);
                        let az = op.apply3(p, zr);
                        for c in 0..NC {
                            if inv[c] != 0.0 {
                                s[c] += b[c * n + p] - az[c];
                            }
                        }
                    }
                    for c in 0..NC {
                        unsafe { ob.set(c * nc + ci, s[c]) };
                    }
                }
            });
        }
        let Work {
            b: bc,
            z: zc,
            d: dc,
        } = wc;
        if l + 1 == self.levels.len() {
            solve_coarsest(&self.coarsest, coarse, bc, zc);
        } else {
            self.cycle(coarse, l + 1, bc, zc, dc, rest2);
        }
        // prolongate
        {
            let nc = coarse.n;
            let oz = Out::new(z);
            let zc: &[f32] = zc;
            let w = self.cfg.omega_c;
            par_for(nc, |rg| {
                for ci in rg {
                    for p in coarse.start[ci] as usize..coarse.start[ci + 1] as usize {
                        let inv = op.inv_diag(p);
                        for c in 0..NC {
                            if inv[c] != 0.0 {
                                unsafe {
                                    let j = c * n + p;
                                    oz.set(j, oz.get(j) + w * zc[c * nc + ci]);
                                }
                            }
                        }
                    }
                }
            });
        }
        chebyshev(op, b, z, d, self.hi[l], self.cfg.ratio, deg, false)
    }
}

/// Chebyshev smoothing of A z = b in D⁻¹A on [hi/ratio, hi], `deg` steps of the three-term
/// recurrence x_{k+1} = x_k + ρ_k ρ_{k−1} (x_k − x_{k−1}) + (2ρ_k/δ) D⁻¹(b − A x_k), one
/// stencil pass per step, ping-ponging between `z` and `d`. `zero`: z starts at 0. Returns
/// Σ z·b of the result (used by MINRES).
#[allow(clippy::too_many_arguments)]
fn chebyshev<const NC: usize, S: Stencil<NC>>(
    op: &S,
    b: &[f32],
    z: &mut [f32],
    d: &mut [f32],
    hi: f64,
    ratio: f64,
    deg: usize,
    zero: bool,
) -> f64 {
    let n = op.n();
    let lo = hi / ratio;
    let theta = 0.5 * (hi + lo);
    let delta = 0.5 * (hi - lo);
    let sigma = theta / delta;
    let mut rho_old = 1.0 / sigma;
    let last = deg.max(1) - 1;
    // step 1: d = x_1 = x_0 + D⁻¹ (b − A x_0) / θ
    let mut dotv = {
        let od = Out::new(d);
        let zr: &[f32] = z;
        let it = (1.0 / theta) as f32;
        par_sum(n, |rg| {
            let mut s = 0.0f64;
            for i in rg {
                let inv = op.inv_diag(i);
                if zero {
                    for c in 0..NC {
                        let j = c * n + i;
                        let v = b[j] * inv[c] * it;
                        unsafe { od.set(j, v) };
                        s += (v * b[j]) as f64;
                    }
                } else {
                    let az = op.apply3(i, zr);
                    for c in 0..NC {
                        let j = c * n + i;
                        let v = zr[j] + (b[j] - az[c]) * inv[c] * it;
                        unsafe { od.set(j, v) };
                        s += (v * b[j]) as f64;
                    }
                }
            }
            s
        })
    };
    // x_k lives in `cur`, x_{k−1} in `prev`; x_0 = 0 if `zero`
    let mut in_d = true;
    for k in 1..=last {
        let rho = 1.0 / (2.0 * sigma - rho_old);
        let a = (rho * rho_old) as f32;
        let bb = (2.0 * rho / delta) as f32;
        rho_old = rho;
        let prev_zero = zero && k == 1;
        let (cur, prev): (&[f32], Out<f32>) = if in_d {
            (&*d, Out::new(z))
        } else {
            (&*z, Out::new(d))
        };
        // SAFETY: cur and prev are different buffers
        let cur: &[f32] = unsafe { std::slice::from_raw_parts(cur.as_ptr(), cur.len()) };
        dotv = par_sum(n, |rg| {
            let mut s = 0.0f64;
            for i in rg {
                let inv = op.inv_diag(i);
                let ax = op.apply3(i, cur);
                for c in 0..NC {
                    let j = c * n + i;
                    let xk = cur[j];
                    let xp = if prev_zero {
                        0.0
                    } else {
                        unsafe { prev.get(j) }
                    };
                    let v = xk + a * (xk - xp) + bb * (b[j] - ax[c]) * inv[c];
                    unsafe { prev.set(j, v) };
                    s += (v * b[j]) as f64;
                }
            }
            s
        });
        in_d = !in_d;
    }
    if in_d {
        z[..NC * n].copy_from_slice(&d[..NC * n]);
    }
    dotv
}

/// Upper bound of the spectrum of D⁻¹A: a few power iterations, times a safety factor, capped
/// by the Gershgorin bound 2 (A is weakly diagonally dominant).
fn lambda_max<const NC: usize, S: Stencil<NC>>(op: &S) -> f64 {
    let n = op.n();
    let mut x: Vec<f32> = (0..NC * n)
        .map(|j| ((j * 7919 % 1009) as f32 / 1009.0) - 0.3)
        .collect();
    let mut y = vec![0.0f32; NC * n];
    let mut lam = 2.0;
    for _ in 0..12 {
        let oy = Out::new(&mut y);
        let xr: &[f32] = &x;
        par_for(n, |rg| {
            for i in rg {
                let inv = op.inv_diag(i);
                let ax = op.apply3(i, xr);
                for c in 0..NC {
                    unsafe { oy.set(c * n + i, ax[c] * inv[c]) };
                }
            }
        });
        let ny: f64 = y
            .iter()
            .map(|v| (*v as f64) * (*v as f64))
            .sum::<f64>()
            .sqrt();
        let nx: f64 = x
            .iter()
            .map(|v| (*v as f64) * (*v as f64))
            .sum::<f64>()
            .sqrt();
        if nx == 0.0 || ny == 0.0 {
            break;
        }
        lam = ny / nx;
        let s = (1.0 / ny) as f32;
        for (a, b) in x.iter_mut().zip(&y) {
            *a = b * s;
        }
    }
    (lam * 1.1).min(2.0)
}

/// Galerkin coarsening by 2x2x2 blocks (keys >> 3 in Morton order).
fn coarsen<const NC: usize, S: Stencil<NC>>(op: &S, keys: &[u64]) -> (Level<NC>, Vec<u64>) {
    let n = op.n();
    let mut start: Vec<u32> = Vec::new();
    let mut ckeys: Vec<u64> = Vec::new();
    let mut agg = vec![0u32; n];
    for i in 0..n {
        let k = keys[i] >> 3;
        if ckeys.last() != Some(&k) {
            ckeys.push(k);
            start.push(i as u32);
        }
        agg[i] = (ckeys.len() - 1) as u32;
    }
    start.push(n as u32);
    let nc = ckeys.len();
    let last = (nc - 1) as u32;
    let mut nbr = vec![[NONE; 6]; nc];
    let mut diag = vec![[0.0f32; NC]; nc];
    let mut offp = vec![[[0.0f32; 3]; NC]; nc];
    for ci in 0..nc {
        for p in start[ci] as usize..start[ci + 1] as usize {
            for c in 0..NC {
                let dg = op.diag(p, c);
                if dg == 0.0 {
                    continue;
                }
                diag[ci][c] += dg;
                op.offdiag(p, c, &mut |d, q, a| {
                    let cq = agg[q] as usize;
                    if cq == ci {
                        diag[ci][c] += a;
                    } else {
                        nbr[ci][d] = cq as u32;
                        if d % 2 == 1 {
                            offp[ci][c][d / 2] += a;
                        }
                    }
                });
            }
        }
    }
    for nb in nbr.iter_mut() {
        for q in nb.iter_mut() {
            if *q == NONE {
                *q = last;
            }
        }
    }
    (
        Level {
            n: nc,
            nbr,
            diag,
            offp,
            start,
        },
        ckeys,
    )
}

fn factor<const NC: usize, S: Stencil<NC>>(op: &S) -> Coarsest {
    let n = op.n();
    let mut idx: Vec<Vec<usize>> = vec![Vec::new(); NC];
    let mut lf: Vec<Vec<f64>> = vec![Vec::new(); NC];
    for c in 0..NC {
        let cells: Vec<usize> = (0..n).filter(|&i| op.diag(i, c) != 0.0).collect();
        let m = cells.len();
        let mut pos = vec![usize::MAX; n];
        for (k, &i) in cells.iter().enumerate() {
            pos[i] = k;
        }
        let mut a = vec![0.0f64; m * m];
        for (k, &i) in cells.iter().enumerate() {
            a[k * m + k] += op.diag(i, c) as f64;
            op.offdiag(i, c, &mut |_, q, v| {
                if pos[q] != usize::MAX {
                    a[k * m + pos[q]] += v as f64;
                }
            });
        }
        // Cholesky, lower triangle in place; a vanishing pivot (singular mode) is dropped
        let scale = (0..m).map(|k| a[k * m + k]).fold(0.0, f64::max).max(1e-300);
        for j in 0..m {
            let mut s = a[j * m + j];
            for k in 0..j {
                s -= a[j * m + k] * a[j * m + k];
            }
            let piv = if s > 1e-10 * scale { s.sqrt() } else { 0.0 };
            a[j * m + j] = piv;
            for i in j + 1..m {
                let mut t = a[i * m + j];
                for k in 0..j {
                    t -= a[i * m + k] * a[j * m + k];
                }
                a[i * m + j] = if piv > 0.0 { t / piv } else { 0.0 };
            }
        }
        idx[c] = cells;
        lf[c] = a;
    }
    Coarsest { idx, l: lf }
}

fn solve_coarsest<const NC: usize, S: Stencil<NC>>(
    cs: &Coarsest,
    op: &S,
    b: &[f32],
    z: &mut [f32],
) {
    let n = op.n();
    z[..NC * n].iter_mut().for_each(|v| *v = 0.0);
    for c in 0..NC {
        let cells = &cs.idx[c];
        let m = cells.len();
        let a = &cs.l[c];
        let mut y: Vec<f64> = cells.iter().map(|&i| b[c * n + i] as f64).collect();
        for i in 0..m {
            let mut s = y[i];
            for k in 0..i {
                s -= a[i * m + k] * y[k];
            }
            y[i] = if a[i * m + i] > 0.0 {
                s / a[i * m + i]
            } else {
                0.0
            };
        }
        for i in (0..m).rev() {
            let mut s = y[i];
            for k in i + 1..m {
                s -= a[k * m + i] * y[k];
            }
            y[i] = if a[i * m + i] > 0.0 {
                s / a[i * m + i]
            } else {
                0.0
            };
        }
        for (k, &i) in cells.iter().enumerate() {
            z[c * n + i] = y[k] as f32;
        }
    }
}

#[cfg(test)]
mod unit {
    use super::*;
    use crate::native::stokes::tests::random_spheres;
    use crate::native::stokes::StokesParams;

    /// The V-cycle is a symmetric positive definite operator (MINRES needs that).
    #[test]
    fn vcycle_is_spd() {
        let mask = random_spheres(24, 20, 3.0, 5);
        let g = Grid::build(&mask, &StokesParams::default()).unwrap();
        let n = g.n;
        let keys = keys(&g);
        let mut mg = Multigrid::<3>::build(&Fine(&g), &keys, MgConfig::default(), true);
        assert!(mg.n_levels() >= 3);
        let fine = Fine(&g);
        let mk = |seed: usize| -> Vec<f32> {
            (0..3 * n)
                .map(|j| {
                    if fine.inv_diag(j % n)[j / n] != 0.0 {
                        (((j * 29 + seed * 11) % 23) as f32) - 11.0
                    } else {
                        0.0
                    }
                })
                .collect()
        };
        let (a, b) = (mk(1), mk(2));
        let mut va = vec![0.0; 3 * n];
        let mut vb = vec![0.0; 3 * n];
        let paa = mg.vcycle(&fine, &a, &mut va);
        mg.vcycle(&fine, &b, &mut vb);
        let s1: f64 = (0..3 * n).map(|j| va[j] as f64 * b[j] as f64).sum();
        let s2: f64 = (0..3 * n).map(|j| a[j] as f64 * vb[j] as f64).sum();
        assert!((s1 - s2).abs() < 1e-4 * s1.abs(), "{s1} vs {s2}");
        assert!(paa > 0.0);
    }
}
