//! Wall closure for narrow gaps: the no-slip term of each wall-adjacent face velocity taken from
//! the exact Poiseuille flow of the local rectangular cross-section.
//!
//! # The problem
//!
//! The MAC scheme's standard no-slip term (ghost value −u mirrored across a wall half a voxel
//! away, coefficient 2 per wall, `WallClosure::Linear`) assumes a *linear* velocity profile
//! between the wall and the first face centre. That is exact for a well-resolved boundary layer,
//! but in a throat 1–4 voxels across the profile is a parabola over the whole gap and the
//! closure is far too conductive: a plane channel of n voxels gets k·(1 + 2/n²) (n = 2: +50 %),
//! square ducts of 1 / 2 / 3 / 4 voxels +256 / +78 / +38 / +22 % against the exact duct
//! (C = 0.0351443, Shah & London 1978). Berea at 5.345 µm has many throats that size, so its k
//! at one cell per voxel is about 40 % above the converged k of the same voxels.
//!
//! # The closure (`WallClosure::LocalDuct`)
//!
//! The unknowns are read as *face averages* of the velocity (so the flow rate Σ u_f h² is the
//! exact flux), and the wall coefficient of each face is chosen so that the discrete momentum
//! balance is exact for the fully developed flow of the local cross-section. For a face of
//! component c, the runs of faces of the same component along each transverse direction give a
//! rectangle a × b (cells) and the face's position in it: the local duct. In that duct the
//! unidirectional Stokes flow −μ Δ₂u = G has the series solution (Boussinesq; Shah & London
//! 1978, eq. 336)
//!
//!     u(y, z) = Σ_{n odd} 4 a² G / (μ n³ π³) · [1 − cosh(nπ(z − b/2)/a) / cosh(nπb/(2a))] · sin(nπy/a),
//!
//! integrated exactly over each cell to give the cell averages ū. The finite-volume balance of a
//! cell, Σ_nb (ū_nb − ū_c) − C ū_c = −G h²/μ, then fixes the total wall coefficient C of that
//! cell; the closure multiplies the face's wall terms by C / C_linear (`duct_factor`). The
//! operator changes only on its diagonal, so it stays symmetric and positive definite: MINRES,
//! the Galerkin multigrid and the Schur preconditioner are unchanged. This is flow-based upscaling
//! of the wall transmissibility from a local fine-scale problem solved exactly (the idea of
//! transmissibility upscaling in reservoir simulation, Durlofsky 1991), with the local problem
//! being the duct of the gap.
//!
//! What is exact and what is not:
//! - Plane channels and rectangular ducts aligned with the grid: the per-cell balance is exact,
//!   so every wall cell is exact; cells with no wall keep the standard flux differences, exact
//!   for a quadratic profile (a plane channel is exact at any gap, a duct to a small residual of
//!   its interior cells).
//! - Elsewhere the rectangle is the local model of the gap (the runs through the face), not the
//!   true cross-section; where the flow is not locally unidirectional (pore bodies, steps) the
//!   correction is the one of the gap it sees. In wide pores the factor tends to 1 (the standard
//!   closure, which is right for a resolved boundary layer), so the correction acts only in
//!   narrow gaps.
//! - The geometry is the voxel staircase: refining the flow grid converges to the same k with
//!   either closure (`flow.refine`, OpenFOAM's voxel route).
//!
//! # On a sub-voxel surface
//!
//! When the mask carries its surface (`PoreMask::surface`: the smoothed pore indicator whose
//! ½-level set is the pore wall, `image::smooth::smoothed_surface`), the wall of each link lies
//! θ ∈ (0, 1] cells from the face (`surface.rs`), and each wall link gets the exact coefficient of
//! the plane gap along its direction with its two walls where the surface puts them
//! ([`plane_wall_coefficient`]; the ghost-fluid wall of Shortley & Weller's unequal-arm
//! Laplacian, with the thin-gap correction of the parabola). The converged answer is then that
//! of the smooth surface, not of the staircase: Zick & Homsy within 1 % at 24 and 40 voxels per
//! cell and circular tubes of radius 2–6 voxels within 3 % at one cell per voxel (tests).
//!
//! Adding one plane gap per transverse direction is exact for slits but not for a throat closed
//! in both: there every *section* (the faces of one slice a wall closes within a few cells)
//! has its wall coefficients scaled by one factor that gives it the flux of its own
//! cross-section, solved on a fine 2D grid (`section.rs`). Image throats of 1–4 voxels then
//! come within about 1 % of their refined surface at one cell per voxel (they were +4.8 to
//! +188 %).
//!
//! Ends of a run on a symmetry side (or the inlet/outlet planes, where the tangential velocity is
//! odd) are mirrors: the rectangle continues across them. Runs longer than `MAX_RUN` are taken as
//! `MAX_RUN` long, with the face at its distance from the nearer end (the factor of a gap that
//! wide is within 1e-3 of the infinite one).

use std::collections::HashMap;

/// Longest run (cells) the rectangle model resolves; longer runs are this long.
pub(crate) const MAX_RUN: usize = 48;
/// Odd terms of the series (n = 1, 3, …, 2·TERMS − 1): truncation below 1e-8 of the cell average.
const TERMS: usize = 240;

/// One direction of a face's local duct: the run length (cells) and the face's distance from
/// the nearer end of the run (0 = next to a wall).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) struct Run {
    pub len: u16,
    pub dist: u16,
}

impl Run {
    /// The run of `len` cells with the face at `pos` (0-based), both ends walls.
    pub fn walls(len: usize, pos: usize) -> Run {
        Run::canonical(len, pos.min(len - 1 - pos))
    }

    /// No wall in this direction (a full periodic ring, or mirrors at both ends).
    pub fn open() -> Run {
        Run::canonical(MAX_RUN, MAX_RUN)
    }

    fn canonical(len: usize, dist: usize) -> Run {
        let len = len.clamp(1, MAX_RUN);
        let dist = dist.min((len - 1) / 2);
        Run {
            len: len as u16,
            dist: dist as u16,
        }
    }

    /// Number of walls of the face in this direction (0, 1 or 2).
    fn walls_touching(&self) -> usize {
        if self.dist != 0 {
            0
        } else if self.len == 1 {
            2
        } else {
            1
        }
    }
}

/// Cell averages of the duct flow −Δ₂u = 1 (voxel units) on an a × b rectangle of unit cells,
/// `avg[i * b + j]` for cell (i, j), i along a.
pub(crate) fn duct_cell_averages(a: usize, b: usize) -> Vec<f64> {
    use std::f64::consts::PI;
    let (af, bf) = (a as f64, b as f64);
    let mut avg = vec![0.0; a * b];
    let mut y = vec![0.0; a];
    let mut z = vec![0.0; b];
    for t in 0..TERMS {
        let n = (2 * t + 1) as f64;
        let kk = n * PI / af;
        let amp = 4.0 * af * af / (n * n * n * PI * PI * PI);
        for (i, yi) in y.iter_mut().enumerate() {
            *yi = ((kk * i as f64).cos() - (kk * (i + 1) as f64).cos()) / kk;
        }
        // ∫_j^{j+1} [1 − cosh(k(ζ − b/2)) / cosh(k b/2)] dζ, overflow-free
        let half = 0.5 * bf;
        let sinh_over_cosh = |x: f64| -> f64 {
            // sinh(k x) / cosh(k b/2) for |x| ≤ b/2
            let ax = x.abs();
            let e = (kk * (ax - half)).exp();
            let s = e * (1.0 - (-2.0 * kk * ax).exp()) / (1.0 + (-2.0 * kk * half).exp());
            s.copysign(x)
        };
        for (j, zj) in z.iter_mut().enumerate() {
            let (lo, hi) = (j as f64 - half, (j + 1) as f64 - half);
            *zj = 1.0 - (sinh_over_cosh(hi) - sinh_over_cosh(lo)) / kk;
        }
        for i in 0..a {
            let yi = amp * y[i];
            let row = &mut avg[i * b..(i + 1) * b];
            for j in 0..b {
                row[j] += yi * z[j];
            }
        }
    }
    avg
}

/// Factors C / C_linear of the wall cells of one s × l rectangle (s ≤ l: the series converges
/// fastest along the short side), keyed by (distance from a wall along s, along l).
fn rectangle_factors(s: usize, l: usize) -> HashMap<(u16, u16), f32> {
    let avg = duct_cell_averages(s, l);
    let at = |i: usize, j: usize| avg[i * l + j];
    let mut out = HashMap::new();
    for i in 0..s {
        for j in 0..l {
            let di = i.min(s - 1 - i);
            let dj = j.min(l - 1 - j);
            if di != 0 && dj != 0 {
                continue;
            }
            let (ri, rj) = (Run::walls(s, i), Run::walls(l, j));
            let key = (ri.dist, rj.dist);
            if out.contains_key(&key) {
                continue;
            }
            let u = at(i, j);
            let mut flux = 1.0;
            let mut walls = 0usize;
            if i > 0 {
                flux += at(i - 1, j) - u;
            } else {
                walls += 1;
            }
            if i + 1 < s {
                flux += at(i + 1, j) - u;
            } else {
                walls += 1;
            }
            if j > 0 {
                flux += at(i, j - 1) - u;
            } else {
                walls += 1;
            }
            if j + 1 < l {
                flux += at(i, j + 1) - u;
            } else {
                walls += 1;
            }
            let c = flux / u;
            let g = c / (2.0 * walls as f64);
            out.insert(key, g.clamp(0.25, 16.0) as f32);
        }
    }
    out
}

/// The duct-closure factors, computed per rectangle on first use and kept for the process: they
/// depend only on the rectangle, and a coupled run rebuilds the grid at every flow re-solve (the
/// probes of `resolution` four times per cube), so recomputing the series there was repeated
/// work of up to 48 × 48 × 240 terms per rectangle.
#[derive(Default)]
pub(crate) struct DuctFactors {
    rects: HashMap<(u16, u16), HashMap<(u16, u16), f32>>,
}

/// The process-wide table behind [`DuctFactors::shared`].
static SHARED: std::sync::Mutex<Option<DuctFactors>> = std::sync::Mutex::new(None);

impl DuctFactors {
    /// Runs `f` with the process-wide table (deterministic: each entry is a pure function of
    /// its rectangle, whoever computed it first).
    pub fn with_shared<T>(f: impl FnOnce(&mut DuctFactors) -> T) -> T {
        let mut guard = SHARED.lock().unwrap_or_else(|e| e.into_inner());
        f(guard.get_or_insert_with(DuctFactors::default))
    }

    /// C / C_linear for a face whose local duct is `ra` × `rb` (1 when the face has no wall).
    pub fn factor(&mut self, ra: Run, rb: Run) -> f32 {
        if ra.walls_touching() + rb.walls_touching() == 0 {
            return 1.0;
        }
        let (ra, rb) = if ra.len <= rb.len { (ra, rb) } else { (rb, ra) };
        let table = self
            .rects
            .entry((ra.len, rb.len))
            .or_insert_with(|| rectangle_factors(ra.len as usize, rb.len as usize));
        table.get(&(ra.dist, rb.dist)).copied().unwrap_or(1.0)
    }
}

/// Wall coefficient (units μ/h², per unit face area) of the first face of a plane channel whose
/// faces sit at cell centres 0 … n − 1 and whose walls are `theta` below face 0 and
/// `theta_other` above face n − 1 (cell edges; the voxel staircase has both ½), such that the
/// discrete momentum balance with standard second differences inside carries the exact
/// Poiseuille flux of the gap w = n − 1 + θ + θ_other.
///
/// The discrete solution is a parabola u_i = G/(2μ) (i + α)(β − i) with zeros at −α and β:
/// interior second differences are exact for any α, β, and the two wall equations then fix
/// C₁ = (β − α + 1)/(αβ) (and C₂ by symmetry). Both walls are shifted by the same ε
/// (α = θ + ε, β = n − 1 + θ_other + ε) so that Σ u_i = G w³/(12 μ):
/// nαβ + (β − α) n(n−1)/2 − (n−1)n(2n−1)/6 = w³/6, a quadratic in ε. For θ = θ_other = ½ this
/// is the face-average closure of [`rectangle_factors`] (C = 6n/(3n − 2) per wall: exact
/// cell averages); as n grows it tends to the ghost-fluid value 1/θ (Shortley & Weller 1938,
/// linear profile to the wall).
pub(crate) fn plane_wall_coefficient(theta: f64, theta_other: f64, n: usize) -> f64 {
    let nf = n as f64;
    let (a, b) = (theta, nf - 1.0 + theta_other);
    let w = a + b;
    let s1 = nf * (nf - 1.0) / 2.0;
    let s2 = (nf - 1.0) * nf * (2.0 * nf - 1.0) / 6.0;
    let r = w * w * w / 6.0 - (b - a) * s1 + s2;
    if r <= 0.0 {
        return 1.0 / theta;
    }
    let alpha = 0.5 * (a - b + ((b - a) * (b - a) + 4.0 * r / nf).sqrt());
    let beta = r / (nf * alpha);
    (beta - alpha + 1.0) / (alpha * beta)
}

#[cfg(test)]
mod unit {
    use super::*;

    /// Mean velocity of the square duct: Σ ū / s⁴ = 0.0351443 (Shah & London).
    #[test]
    fn series_gives_the_square_duct_constant() {
        for s in [1usize, 2, 5, 12] {
            let avg = duct_cell_averages(s, s);
            let q: f64 = avg.iter().sum();
            let c = q / (s as f64).powi(4);
            assert!((c - 0.0351443).abs() < 2e-7, "s = {s}: {c}");
        }
        // a slot 1 × 48 is nearly a plane channel: mean 1/12 less the end effect
        let avg = duct_cell_averages(1, 48);
        let mid = avg[24];
        assert!((mid - 1.0 / 12.0).abs() < 1e-9, "{mid}");
    }

    /// A plane channel of gap w (the other side open): C = 6w/(3w − 2) per wall, i.e.
    /// factor 3w/(3w − 2).
    #[test]
    fn open_side_gives_the_plane_channel_factor() {
        let mut f = DuctFactors::default();
        for w in [1usize, 2, 3, 4, 8] {
            let g = f.factor(Run::walls(w, 0), Run::open()) as f64;
            let exact = 3.0 * w as f64 / (3.0 * w as f64 - 2.0);
            assert!((g - exact).abs() < 2e-4 * exact, "w = {w}: {g} vs {exact}");
        }
        assert_eq!(f.factor(Run::walls(6, 2), Run::open()), 1.0);
    }

    /// The sub-voxel plane channel: with staircase walls it is the face-average closure; with
    /// walls anywhere, the 1D discrete problem carries the exact flux w³/12; wide gaps tend to
    /// the ghost-fluid 1/θ.
    #[test]
    fn plane_wall_coefficient_gives_the_exact_flux_of_any_gap() {
        for n in [1usize, 2, 3, 5, 12] {
            let c = plane_wall_coefficient(0.5, 0.5, n);
            let exact = 6.0 * n as f64 / (3.0 * n as f64 - 2.0);
            assert!((c - exact).abs() < 1e-12 * exact, "n = {n}: {c} vs {exact}");
            for (t1, t2) in [(0.2, 0.9), (0.05, 0.5), (1.0, 1.0), (0.7, 0.3)] {
                let c1 = plane_wall_coefficient(t1, t2, n);
                let c2 = plane_wall_coefficient(t2, t1, n);
                // solve the tridiagonal 1D balance: (u_{i+1} - 2u_i + u_{i-1}) - walls = -1
                let mut a = vec![vec![0.0f64; n]; n];
                for i in 0..n {
                    if i > 0 {
                        a[i][i - 1] = 1.0;
                        a[i][i] -= 1.0;
                    }
                    if i + 1 < n {
                        a[i][i + 1] = 1.0;
                        a[i][i] -= 1.0;
                    }
                }
                a[0][0] -= c1;
                a[n - 1][n - 1] -= c2;
                let mut rhs = vec![-1.0f64; n];
                for k in 0..n {
                    for i in k + 1..n {
                        let f = a[i][k] / a[k][k];
                        for j in k..n {
                            a[i][j] -= f * a[k][j];
                        }
                        rhs[i] -= f * rhs[k];
                    }
                }
                let mut u = vec![0.0f64; n];
                for i in (0..n).rev() {
                    let s: f64 = (i + 1..n).map(|j| a[i][j] * u[j]).sum();
                    u[i] = (rhs[i] - s) / a[i][i];
                }
                let q: f64 = u.iter().sum();
                let w = n as f64 - 1.0 + t1 + t2;
                assert!(
                    (q - w.powi(3) / 12.0).abs() < 1e-10,
                    "n {n}, {t1} {t2}: {q}"
                );
            }
        }
        let wide = plane_wall_coefficient(0.3, 0.5, 48);
        assert!((wide * 0.3 - 1.0).abs() < 0.02, "{wide}");
    }
}
