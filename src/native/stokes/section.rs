//! Calibration of the sub-voxel wall closure by the cross-section of each narrow throat.
//!
//! # Why
//!
//! On a sub-voxel surface the closure gives each wall link of a face the exact coefficient of
//! the plane gap along that link (`wall_closure::plane_wall_coefficient`) and adds them over the
//! transverse directions. That is exact for slits and right for wide pores, but a throat
//! confined in both transverse directions is not the sum of two slits: at one cell per voxel a
//! square duct on its faces came out +18.6 % too conductive, circular tubes of radius 1.5–1.75
//! −7 % too resistive (BENCHMARKS.md, "Where refine 1 goes wrong"), and Berea's refine-1 k
//! +3.5 % above the refined limit of the same surface, the throats of 1–3 voxels being
//! where its flow is decided.
//!
//! # What
//!
//! A *section* is the connected set of faces of one velocity component in one slice (linked
//! through their transverse neighbours) that walls close within [`MAX_SPAN`] cells in both
//! transverse directions: the cross-section of a throat at one face plane. For each section:
//!
//! 1. the fully developed flow −Δ₂u = G/μ of the surface's own cross-section at that face plane
//!    (the same level fields, averaged over the face's two voxels and interpolated bilinearly,
//!    whose ½-level set the closure's wall distances come from; at a throat's mouth, where
//!    that plane opens into a pore body, the two halves of the faces' control volume in
//!    series, see [`Section::fine_flux`]) is solved on a fine 2D grid of
//!    R × R sub-cells per voxel ([`subcells`]: R odd, 5–15), with Shortley & Weller's
//!    unequal-arm differences at the sub-cell wall positions (second order in the sub-cell size;
//!    Shortley & Weller 1938), giving the section's exact flux Q* to O(R⁻²);
//! 2. the same section's coarse 2D problem, the in-plane part of the face rows the closure
//!    built (unit couplings to fluid neighbours, the wall coefficients C_f on the diagonal), is
//!    solved with every C_f scaled by one factor s, and s is found (safeguarded Newton on ln s;
//!    dQ/ds = −uᵀ diag(C) u) such that its flux Σ u_f h² equals Q*.
//!
//! This is flow-based upscaling of the wall transmissibility from a local fine-scale problem
//! (the idea of Durlofsky 1991, "Numerical calculation of equivalent grid block permeability
//! tensors for heterogeneous porous media", Water Resour. Res. 27, 699), the local problem being
//! the throat's cross-section. It makes every straight throat exact whatever its shape (slits,
//! squares, tubes, the corners the sum of slits misses), assumes what the closure it
//! calibrates assumes (locally unidirectional flow through the section), and keeps the
//! operator's structure: only the diagonal changes, by a positive factor, so the system stays
//! symmetric positive definite and MINRES, the multigrid and the Schur preconditioner are as
//! before. Sections that are not confined (pore bodies, anything wider than [`MAX_SPAN`], a
//! section that touches the box, a symmetry side, the outlet's ghosts or a wall the surface does
//! not cross) keep s = 1: there the sum of plane gaps is already within about 1 % (tubes of
//! radius ≥ 3, the sphere arrays).
//!
//! The converged geometry is the smoothed surface's, as before: refining the flow grid makes
//! every section wider in cells, and past [`MAX_SPAN`] cells the calibration stops acting.

/// Widest section (cells along either transverse direction) that is calibrated.
pub(crate) const MAX_SPAN: usize = 6;
/// Range of the calibration factor: a section outside it keeps the nearest bound.
const S_MIN: f64 = 0.2;
const S_MAX: f64 = 5.0;
/// Nearest a fine wall may come to a sub-cell centre (sub-cells): keeps the unequal-arm
/// coefficients 2/(θ(θ + 1)) bounded.
const THETA_MIN_FINE: f64 = 0.02;

/// One section: its level fields sampled at the voxel nodes of its box and its faces.
pub(crate) struct Section {
    /// Nodes of the samples along the two transverse directions; node (a, b) is voxel centre
    /// (a, b) of the section's box, whose faces lie at least 2 nodes from its border.
    pub nodes: [usize; 2],
    /// The level fields at the nodes in the planes of the faces' two voxels' centres,
    /// `ends[side][field][a * nodes[1] + b]`, the back one (the voxel at −e_c) first; the pore
    /// is where their largest exceeds ½. The face plane's levels are their mean (trilinear
    /// along c, as [`super::surface::SurfaceLinks::theta`] reads them); where that plane's
    /// cross-section is not confined, each is the cross-section of one half of the faces'
    /// control volume (see [`Section::fine_flux`]).
    pub ends: [Vec<Vec<f64>>; 2],
    /// Node coordinates of each face of the section.
    pub faces: Vec<[usize; 2]>,
    /// Nodes that are faces of the same component but not of this section (another section's
    /// cross-section: the section is not confined if its pore reaches one).
    pub other_faces: Vec<bool>,
    /// The in-plane wall coefficient of each face, per unit link weight (μ/h² units).
    pub coeff: Vec<f64>,
}

/// Fine sub-cells per voxel for a section box `cells` voxels across: odd, so that sub-cell
/// centres include the voxel centres and no fine link straddles one (the trilinear level has
/// its kinks there), and about 63 sub-cells across the box (a square duct turned 45° to the
/// grid, 1.5 voxels from centre to corner: +1.0 % at R = 5, +0.35 % at 9, +0.13 % at 15).
pub(crate) fn subcells(cells: usize) -> usize {
    let r = (63 / cells.max(1)).clamp(5, 15);
    if r % 2 == 0 {
        r - 1
    } else {
        r
    }
}

/// One set of level fields of a section's nodes (the face plane's or a voxel centre plane's).
struct Plane<'a> {
    nodes: [usize; 2],
    levels: &'a [Vec<f64>],
}

impl Plane<'_> {
    /// Level field `f` at node coordinates (x, y), bilinear between the nodes.
    fn field(&self, f: usize, x: f64, y: f64) -> f64 {
        let [na, nb] = self.nodes;
        let a = (x.floor() as usize).min(na - 2);
        let b = (y.floor() as usize).min(nb - 2);
        let (fx, fy) = (x - a as f64, y - b as f64);
        let l = &self.levels[f];
        let at = |i: usize, j: usize| l[i * nb + j];
        (1.0 - fx) * ((1.0 - fy) * at(a, b) + fy * at(a, b + 1))
            + fx * ((1.0 - fy) * at(a + 1, b) + fy * at(a + 1, b + 1))
    }

    fn level(&self, x: f64, y: f64) -> f64 {
        (0..self.levels.len())
            .map(|f| self.field(f, x, y))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Distance (in units of the link) from `p` to where the surface crosses the link to `q`:
    /// the largest crossing of the fields above ½ at `p` (each is linear along a fine link).
    fn crossing(&self, p: [f64; 2], q: [f64; 2]) -> f64 {
        let mut theta: f64 = 0.0;
        for f in 0..self.levels.len() {
            let (a, b) = (self.field(f, p[0], p[1]), self.field(f, q[0], q[1]));
            if a > 0.5 && b < a {
                theta = theta.max(((a - 0.5) / (a - b)).min(1.0));
            }
        }
        if theta == 0.0 {
            0.5
        } else {
            theta.max(THETA_MIN_FINE)
        }
    }
}

impl Section {
    /// The flux Q* = ∫ u dA of −Δ₂u = 1 (voxel units) over the section's own cross-section, or
    /// `None` when it has none.
    ///
    /// The cross-section is the face plane's when that is confined: it stays within the box,
    /// reaches no other section's face and holds every face's centre. It may reach into voxels
    /// that have no face unknown (a face plane the surface opens where one of its two voxels
    /// is solid): the section's faces then carry that flux too.
    ///
    /// Where the face plane's cross-section is not confined, the faces' control volume (from
    /// one voxel centre to the next along c) is taken as two halves in series, each with the
    /// cross-section of its voxel's centre plane: Q* = 2 / (1/Q_back + 1/Q_front), the
    /// lubrication approximation of a duct whose section changes along it (the resistances of
    /// its lengths add). A half that is not confined either is a pore body, whose resistance
    /// is taken as nil: Q* = 2 Q of the other half. That is a throat's mouth, where the face
    /// plane opens into the body on one side; without it, a square throat of 2 or 3 voxels
    /// opening into a pore body came out +15 / +12 % at one cell per voxel (now +0.5 / +5.9 %;
    /// `narrow_tests::throat_mouths_against_their_refined_surface`).
    pub fn fine_flux(&self) -> Option<f64> {
        let [na, nb] = self.nodes;
        self.fine_flux_with(subcells(na.max(nb) - 2))
    }

    /// [`Section::fine_flux`] on `r` × `r` sub-cells per voxel (`r` odd).
    fn fine_flux_with(&self, r: usize) -> Option<f64> {
        let plane = |levels| Plane {
            nodes: self.nodes,
            levels,
        };
        let [back, front] = &self.ends;
        let face: Vec<Vec<f64>> = back
            .iter()
            .zip(front)
            .map(|(b, f)| b.iter().zip(f).map(|(b, f)| 0.5 * (f + b)).collect())
            .collect();
        if let Some(q) = self.plane_flux(&plane(&face), r) {
            return Some(q);
        }
        let halves = self.ends.each_ref().map(|l| self.plane_flux(&plane(l), r));
        match halves {
            [Some(a), Some(b)] => Some(2.0 / (1.0 / a + 1.0 / b)),
            [Some(a), None] | [None, Some(a)] => Some(2.0 * a),
            [None, None] => None,
        }
    }

    /// The flux of the cross-section of `plane` on `r` × `r` sub-cells per voxel, `None` when
    /// it is not confined.
    fn plane_flux(&self, plane: &Plane, r: usize) -> Option<f64> {
        let [na, nb] = self.nodes;
        let h = (r - 1) / 2;
        // sub-cells of voxels 1 ..= n − 2 (the faces' box and a margin of one voxel)
        let (fa, fb) = ((na - 2) * r, (nb - 2) * r);
        let centre = |p: usize, q: usize| {
            [
                0.5 + (p as f64 + 0.5) / r as f64,
                0.5 + (q as f64 + 0.5) / r as f64,
            ]
        };
        let mut member = vec![false; na * nb];
        for &[a, b] in &self.faces {
            if a < 2 || b < 2 || a + 2 >= na || b + 2 >= nb {
                return None;
            }
            member[a * nb + b] = true;
        }
        // flood the pore from the faces' centres
        const OUT: u32 = u32::MAX;
        let mut index = vec![OUT; fa * fb];
        let mut cells: Vec<(usize, usize)> = Vec::new();
        let mut stack: Vec<(usize, usize)> = Vec::new();
        for &[a, b] in &self.faces {
            let (p, q) = ((a - 1) * r + h, (b - 1) * r + h);
            let c = centre(p, q);
            if plane.level(c[0], c[1]) <= 0.5 {
                return None;
            }
            stack.push((p, q));
        }
        while let Some((p, q)) = stack.pop() {
            if index[p * fb + q] != OUT {
                continue;
            }
            if p == 0 || q == 0 || p + 1 == fa || q + 1 == fb {
                return None;
            }
            let (va, vb) = (1 + p / r, 1 + q / r);
            if !member[va * nb + vb] && self.other_faces[va * nb + vb] {
                return None;
            }
            index[p * fb + q] = cells.len() as u32;
            cells.push((p, q));
            for (dp, dq) in [(-1isize, 0isize), (1, 0), (0, -1), (0, 1)] {
                let (np, nq) = ((p as isize + dp) as usize, (q as isize + dq) as usize);
                if index[np * fb + nq] == OUT {
                    let c = centre(np, nq);
                    if plane.level(c[0], c[1]) > 0.5 {
                        stack.push((np, nq));
                    }
                }
            }
        }
        // number the sub-cells along the shorter direction first: the band is that wide
        let key = |&(p, q): &(usize, usize)| if fa <= fb { (q, p) } else { (p, q) };
        cells.sort_unstable_by_key(key);
        for (k, &(p, q)) in cells.iter().enumerate() {
            index[p * fb + q] = k as u32;
        }
        let n = cells.len();
        let band = fa.min(fb);
        let mut m = Band::new(n, band);
        let rhs_value = 1.0 / (r * r) as f64;
        for (k, &(p, q)) in cells.iter().enumerate() {
            let c = centre(p, q);
            for axis in 0..2 {
                let mut arms = [1.0f64; 2];
                let mut nbrs = [OUT; 2];
                for (side, step) in [(0usize, -1isize), (1, 1)] {
                    let (np, nq) = if axis == 0 {
                        ((p as isize + step) as usize, q)
                    } else {
                        (p, (q as isize + step) as usize)
                    };
                    let j = index[np * fb + nq];
                    if j == OUT {
                        arms[side] = plane.crossing(c, centre(np, nq));
                    } else {
                        nbrs[side] = j;
                    }
                }
                let (am, ap) = (arms[0], arms[1]);
                m.add(k, k, 2.0 / (am * ap));
                if nbrs[0] != OUT {
                    m.add(k, nbrs[0] as usize, -2.0 / (am * (am + ap)));
                }
                if nbrs[1] != OUT {
                    m.add(k, nbrs[1] as usize, -2.0 / (ap * (am + ap)));
                }
            }
        }
        let u = m.solve(vec![rhs_value; n]);
        Some(u.iter().sum::<f64>() * rhs_value)
    }

    /// Flux Σ u_f of the coarse section problem (L + s·diag(C)) u = 1 and uᵀ diag(C) u.
    fn coarse_flux(&self, s: f64) -> (f64, f64) {
        let n = self.faces.len();
        let mut a = vec![0.0f64; n * n];
        for (i, &[ai, bi]) in self.faces.iter().enumerate() {
            a[i * n + i] += s * self.coeff[i];
            for (j, &[aj, bj]) in self.faces.iter().enumerate() {
                if ai.abs_diff(aj) + bi.abs_diff(bj) == 1 {
                    a[i * n + i] += 1.0;
                    a[i * n + j] -= 1.0;
                }
            }
        }
        let u = cholesky_solve(&mut a, n);
        let q = u.iter().sum();
        let d = u.iter().zip(&self.coeff).map(|(u, c)| u * u * c).sum();
        (q, d)
    }

    /// The factor s of the section's wall coefficients for which its coarse flux is the fine
    /// flux of its cross-section, within [S_MIN, S_MAX]; `None` when the section is not
    /// confined by its own surface (see [`Section::fine_flux`]).
    pub fn scale(&self) -> Option<f64> {
        if self.coeff.iter().all(|&c| c <= 0.0) {
            return None;
        }
        let target = self.fine_flux()?.ln();
        let f = |sigma: f64| {
            let s = sigma.exp();
            let (q, d) = self.coarse_flux(s);
            (q.ln() - target, -s * d / q)
        };
        let (mut lo, mut hi) = (S_MIN.ln(), S_MAX.ln());
        if f(lo).0 <= 0.0 {
            return Some(S_MIN);
        }
        if f(hi).0 >= 0.0 {
            return Some(S_MAX);
        }
        let mut sigma = 0.0;
        for _ in 0..60 {
            let (g, dg) = f(sigma);
            if g.abs() < 1e-12 {
                break;
            }
            if g > 0.0 {
                lo = sigma;
            } else {
                hi = sigma;
            }
            let newton = sigma - g / dg;
            sigma = if dg < 0.0 && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
        }
        Some(sigma.exp())
    }
}

/// A banded matrix (half-bandwidth `b`), factorised without pivoting: the Shortley–Weller
/// matrix is an M-matrix, diagonally dominant by rows, for which that is stable.
struct Band {
    n: usize,
    b: usize,
    a: Vec<f64>,
}

impl Band {
    fn new(n: usize, b: usize) -> Band {
        Band {
            n,
            b,
            a: vec![0.0; n * (2 * b + 1)],
        }
    }

    fn at(&mut self, i: usize, j: usize) -> &mut f64 {
        debug_assert!(i.abs_diff(j) <= self.b);
        &mut self.a[i * (2 * self.b + 1) + j + self.b - i]
    }

    fn add(&mut self, i: usize, j: usize, v: f64) {
        *self.at(i, j) += v;
    }

    fn solve(mut self, mut x: Vec<f64>) -> Vec<f64> {
        let (n, b, w) = (self.n, self.b, 2 * self.b + 1);
        for k in 0..n {
            let piv = self.a[k * w + b];
            for i in k + 1..n.min(k + b + 1) {
                let l = self.a[i * w + k + b - i] / piv;
                if l == 0.0 {
                    continue;
                }
                for j in k + 1..n.min(k + b + 1) {
                    self.a[i * w + j + b - i] -= l * self.a[k * w + j + b - k];
                }
                x[i] -= l * x[k];
            }
        }
        for k in (0..n).rev() {
            let mut s = x[k];
            for j in k + 1..n.min(k + b + 1) {
                s -= self.a[k * w + j + b - k] * x[j];
            }
            x[k] = s / self.a[k * w + b];
        }
        x
    }
}

/// Solves a x = 1 for the symmetric positive definite n × n `a` (overwritten by its factor).
fn cholesky_solve(a: &mut [f64], n: usize) -> Vec<f64> {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        let d = d.max(f64::MIN_POSITIVE).sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    let mut x = vec![1.0f64; n];
    for i in 0..n {
        let mut s = x[i];
        for k in 0..i {
            s -= a[i * n + k] * x[k];
        }
        x[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in i + 1..n {
            s -= a[k * n + i] * x[k];
        }
        x[i] = s / a[i * n + i];
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A section whose level is ½ + (signed distance into the pore)/6 at the nodes (linear in
    /// the distance near the wall), faces at the nodes inside, coefficients all 1.
    fn section(n: usize, distance: impl Fn(f64, f64) -> f64) -> Section {
        let mut level = vec![0.0; n * n];
        let mut faces = Vec::new();
        for a in 0..n {
            for b in 0..n {
                let d = distance(a as f64, b as f64);
                level[a * n + b] = (0.5 + d / 6.0).clamp(0.0, 1.0);
                if d > 0.0 {
                    faces.push([a, b]);
                }
            }
        }
        // the staircase's 2 per wall link
        let coeff = faces
            .iter()
            .map(|&[a, b]: &[usize; 2]| {
                let inside = |a: f64, b: f64| distance(a, b) > 0.0;
                let (a, b) = (a as f64, b as f64);
                let open = [(a - 1.0, b), (a + 1.0, b), (a, b - 1.0), (a, b + 1.0)]
                    .iter()
                    .filter(|&&(x, y)| inside(x, y))
                    .count();
                2.0 * (4 - open) as f64
            })
            .collect();
        Section {
            nodes: [n, n],
            ends: [vec![level.clone()], vec![level]],
            faces,
            other_faces: vec![false; n * n],
            coeff,
        }
    }

    /// The fine cross-section flux of square ducts turned 45° to the grid (their level is
    /// linear in each voxel quadrant, so the bilinear level is exactly the square) against
    /// Shah & London's C = 0.0351443 L⁴, and of tubes against the same tube on three times the
    /// sub-cells (the bilinear level of a circle is not quite the circle, so Poiseuille is not
    /// its reference).
    #[test]
    fn fine_flux_of_squares_and_tubes() {
        for half_diagonal in [1.0f64, 1.5, 2.0, 3.0] {
            let n = 2 * half_diagonal.ceil() as usize + 5;
            let c = (n / 2) as f64;
            let s = section(n, |x, y| {
                (half_diagonal - (x - c).abs() - (y - c).abs()) / 2f64.sqrt()
            });
            let q = s.fine_flux().expect("confined");
            let exact = 0.0351443 * (half_diagonal * 2f64.sqrt()).powi(4);
            let err = q / exact - 1.0;
            assert!(err.abs() < 0.005, "square {half_diagonal}: {err}");
        }
        for r in [0.75f64, 1.0, 1.5, 2.0, 2.5] {
            let n = 2 * r.ceil() as usize + 5;
            let c = (n / 2) as f64;
            let s = section(n, |x, y| r - ((x - c).powi(2) + (y - c).powi(2)).sqrt());
            let r0 = subcells(n - 2);
            let (q, q3) = (s.fine_flux().unwrap(), s.fine_flux_with(3 * r0).unwrap());
            let err = q / q3 - 1.0;
            assert!(err.abs() < 0.005, "tube {r}: {err}");
        }
    }

    /// The coarse problem with the calibrated factor carries exactly the fine flux; a wider
    /// section needs a smaller correction.
    #[test]
    fn calibrated_coarse_flux_is_the_fine_flux() {
        let c = 4.0;
        let s = section(9, |x, y| 1.5 - ((x - c).powi(2) + (y - c).powi(2)).sqrt());
        let scale = s.scale().expect("confined");
        let (q, _) = s.coarse_flux(scale);
        let fine = s.fine_flux().unwrap();
        assert!((q / fine - 1.0).abs() < 1e-9, "{q} vs {fine}");
        assert!(scale > S_MIN && scale < S_MAX, "{scale}");
    }

    /// A throat's mouth: the back voxel plane a tube, the front one all pore (the body), so the
    /// face plane's cross-section (their mean) reaches the border of the box; the section then
    /// carries twice the tube's flux (half the control volume in the tube, the body's half
    /// without resistance).
    #[test]
    fn a_mouth_carries_twice_its_throat_half() {
        let c = 4.0;
        let tube = section(9, |x, y| 1.5 - ((x - c).powi(2) + (y - c).powi(2)).sqrt());
        let throat = tube.fine_flux().expect("a straight tube is confined");
        let mut mouth = section(9, |x, y| 1.5 - ((x - c).powi(2) + (y - c).powi(2)).sqrt());
        mouth.ends[1] = vec![vec![1.0; 81]];
        let q = mouth.fine_flux().expect("the mouth's halves");
        assert_eq!(q, 2.0 * throat);
        // the face plane alone is not confined: the rule above is what gave q
        let face: Vec<Vec<f64>> = vec![mouth.ends[0][0].iter().map(|b| 0.5 * (1.0 + b)).collect()];
        let plane = Plane {
            nodes: mouth.nodes,
            levels: &face,
        };
        let r = subcells(7);
        assert_eq!(mouth.plane_flux(&plane, r), None);
    }

    /// A section whose pore reaches the border of its box is not confined.
    #[test]
    fn open_sections_are_not_calibrated() {
        let s = section(7, |_, y| 1.0 - (y - 3.0).abs());
        assert!(s.fine_flux().is_none());
    }

    /// Measurement: the flux of the cross-section of `narrow_tests`' tubes (level ½ + d/6 at
    /// the voxel centres, interpolated bilinearly) against the circle's π R⁴/8:
    /// `cargo test --release --lib fine_flux_of_the_bilinear_tube -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn fine_flux_of_the_bilinear_tube() {
        for r in [0.75f64, 1.0, 1.25, 1.5, 1.75, 2.0, 3.0, 4.0, 6.0] {
            // the narrow tests' tube: centre at n/2 in voxel-corner coordinates
            let n = 2 * r.ceil() as usize + 4;
            let c = n as f64 / 2.0 - 0.5 + 2.0;
            let s = section(n + 4, |x, y| r - ((x - c).powi(2) + (y - c).powi(2)).sqrt());
            let q = s.fine_flux_with(15).unwrap();
            let exact = std::f64::consts::PI * r.powi(4) / 8.0;
            eprintln!("tube {r}: {:+.4}", q / exact - 1.0);
        }
    }

    /// Measurement: the fine flux of the turned squares against Shah & London over the number
    /// of sub-cells (the numbers in [`subcells`]' doc).
    #[test]
    #[ignore]
    fn fine_flux_convergence() {
        for half_diagonal in [1.0f64, 1.5, 2.0, 3.0] {
            let n = 2 * half_diagonal.ceil() as usize + 5;
            let c = (n / 2) as f64;
            let s = section(n, |x, y| {
                (half_diagonal - (x - c).abs() - (y - c).abs()) / 2f64.sqrt()
            });
            let exact = 0.0351443 * (half_diagonal * 2f64.sqrt()).powi(4);
            for r in [5, 9, 15, 27, 45] {
                let q = s.fine_flux_with(r).unwrap();
                eprintln!("diamond {half_diagonal} R {r}: {:+.5}", q / exact - 1.0);
            }
        }
    }

    #[test]
    fn banded_solve_matches_a_tridiagonal_system() {
        let n = 6;
        let mut m = Band::new(n, 1);
        for i in 0..n {
            m.add(i, i, 2.0);
            if i > 0 {
                m.add(i, i - 1, -1.0);
            }
            if i + 1 < n {
                m.add(i, i + 1, -1.0);
            }
        }
        let x = m.solve(vec![1.0; n]);
        // exact: x_i = (i + 1)(n − i)/2
        for (i, v) in x.iter().enumerate() {
            let e = ((i + 1) * (n - i)) as f64 / 2.0;
            assert!((v - e).abs() < 1e-12, "{i}: {v} vs {e}");
        }
    }
}
