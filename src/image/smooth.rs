//! Gaussian smoothing of a voxel field, separable, with mirror images across the box faces; the
//! smoothed refinement of a pore mask (the pore space on a finer grid without the voxel
//! staircase); and the pore surface the flow, the particles' walls and the straining threshold
//! share ([`smoothed_surface`]).
//!
//! The kernel is g(n) ∝ exp(−n² / (2σ²)) for |n| ≤ ⌈3σ⌉ voxels, normalised to sum 1, applied
//! along x, then y, then z. Outside the box the field is its mirror image about the face
//! (sample −1 is sample 0, −2 is 1, ...), so the smoothed field is symmetric across every box
//! face and its level sets meet the faces at right angles.

use rayon::prelude::*;

use super::voxel::PoreMask;
use crate::geom::{linear, volume, Dims};

/// Index `i` (possibly outside 0..n) folded back into the box by mirroring about the faces.
fn mirror(mut i: isize, n: usize) -> usize {
    let n = n as isize;
    loop {
        if i < 0 {
            i = -i - 1;
        } else if i >= n {
            i = 2 * n - i - 1;
        } else {
            return i as usize;
        }
    }
}

/// Normalised kernel weights g(0..=r), r = ⌈3σ⌉.
fn kernel(sigma: f64) -> Vec<f64> {
    let r = (3.0 * sigma).ceil() as usize;
    let w: Vec<f64> = (0..=r)
        .map(|n| (-((n * n) as f64) / (2.0 * sigma * sigma)).exp())
        .collect();
    let total = w[0] + 2.0 * w[1..].iter().sum::<f64>();
    w.into_iter().map(|x| x / total).collect()
}

/// `values` (x fastest, `dims`) smoothed with a Gaussian of standard deviation `sigma` voxels.
/// `sigma <= 0` returns the field unchanged.
pub fn gaussian(values: &[f64], dims: [usize; 3], sigma: f64) -> Vec<f64> {
    if sigma <= 0.0 {
        return values.to_vec();
    }
    let g = kernel(sigma);
    let r = g.len() as isize - 1;
    let stride = [1, dims[0], dims[0] * dims[1]];
    let mut cur = values.to_vec();
    let mut next = vec![0.0; cur.len()];
    for axis in 0..3 {
        let n = dims[axis];
        let s = stride[axis];
        for (idx, out) in next.iter_mut().enumerate() {
            let i = (idx / s) % n;
            let row = idx - i * s;
            let mut acc = 0.0;
            for m in -r..=r {
                let at = mirror(i as isize + m, n);
                acc += g[m.unsigned_abs()] * cur[row + at * s];
            }
            *out = acc;
        }
        std::mem::swap(&mut cur, &mut next);
    }
    cur
}

/// The standard deviation (image voxels) of the Gaussian that defines the flow's pore surface
/// from a binary image ([`smoothed_surface`]: the ½-level set of the larger of the smoothed and
/// the unsmoothed pore indicator, each interpolated trilinearly between the voxel centres).
///
/// Why 0.45: the surface must recover the sub-voxel position of a resolved wall from its
/// staircase (a flat wall on voxel faces stays where it is for any σ; the steps of a curved wall
/// need σ near half a voxel to be averaged out) without moving curved walls: the maximum with
/// the unsmoothed indicator only ever adds pore, about σ²/R on a grain of radius R voxels.
/// Measured on Zick & Homsy's SC cells at 40 voxels per cell (k on this surface against the
/// sphere's, with the interpolated maximum before both fields were kept): σ = 0.45: −0.09 /
/// −0.17 / +0.49 % (c = 0.027 / 0.125 / 0.343); σ = 0.6: +0.8 / +0.9 / +2.3 %; σ = 1: +3.4 % at
/// c = 0.027. With both fields kept, σ = 0.45: −0.53 / −0.70 / −0.48 %. The DEM's walls are the
/// same surface (`native::dem::walls`), so that the straining threshold `inspect` reports is
/// the particles': their contact normals on a voxelised grain of radius 6 voxels are off by 20°
/// on average (24° on the raw voxels; 15.6° on the σ = 1 surface the walls had before, which
/// is not the flow's and whose percolation diameter is 9 % larger on the Berea 40³ sub-volume).
pub const SURFACE_SMOOTHING_VOXELS: f64 = 0.45;

/// Where coordinate `x` (image voxels from the box's corner; voxel centres at i + ½) lies
/// between the voxel centres along an axis of `n` voxels: the lower centre i0 and the weight of
/// the upper one, clamped to the outermost centres (an axis one voxel long is constant).
fn axis_weight(n: usize, x: f64) -> (usize, f64) {
    if n < 2 {
        return (0, 0.0);
    }
    let g = (x - 0.5).clamp(0.0, (n - 1) as f64);
    let i0 = (g.floor() as usize).min(n - 2);
    (i0, g - i0 as f64)
}

/// The trilinear interpolation of a voxel field at one point: the lower corner of the cell of
/// voxel centres holding it and the weights along each axis ([`axis_weight`]).
#[derive(Clone, Copy)]
struct Trilinear {
    i0: [usize; 3],
    f: [f64; 3],
    /// 1 along axes of more than one voxel, else 0 (the upper corner is the lower one).
    step: [usize; 3],
}

impl Trilinear {
    fn new(d: Dims, axes: [(usize, f64); 3]) -> Self {
        Trilinear {
            i0: axes.map(|(i, _)| i),
            f: axes.map(|(_, f)| f),
            step: d.map(|n| usize::from(n > 1)),
        }
    }

    /// `field` (by linear index of a `d` grid) at the point: along x, then y, then z.
    fn of(&self, d: Dims, field: impl Fn(usize) -> f64) -> f64 {
        let (i0, s, [fx, fy, fz]) = (self.i0, self.step, self.f);
        let at = |di: usize, dj: usize, dk: usize| {
            field(linear(
                d,
                i0[0] + di * s[0],
                i0[1] + dj * s[1],
                i0[2] + dk * s[2],
            ))
        };
        let x0 = at(0, 0, 0) + (at(1, 0, 0) - at(0, 0, 0)) * fx;
        let x1 = at(0, 1, 0) + (at(1, 1, 0) - at(0, 1, 0)) * fx;
        let x2 = at(0, 0, 1) + (at(1, 0, 1) - at(0, 0, 1)) * fx;
        let x3 = at(0, 1, 1) + (at(1, 1, 1) - at(0, 1, 1)) * fx;
        let y0 = x0 + (x1 - x0) * fy;
        let y1 = x2 + (x3 - x2) * fy;
        y0 + (y1 - y0) * fz
    }
}

/// The smoothed pore indicator of `mask` (σ = `sigma` image voxels, mirrored at the box faces)
/// and the unsmoothed one, interpolated trilinearly to the voxel centres of a grid `refine`
/// times finer, mapped by `f(smoothed, unsmoothed)`.
fn refined_level<T: Send>(
    mask: &PoreMask,
    refine: usize,
    sigma: f64,
    f: impl Fn(f64, f64) -> T + Sync,
) -> (Dims, Vec<T>) {
    let r = refine.max(1);
    let d = mask.dims;
    let indicator: Vec<f64> = mask.pore.iter().map(|&p| f64::from(u8::from(p))).collect();
    let smooth = gaussian(&indicator, d, sigma);
    drop(indicator);
    let binary = |l: usize| f64::from(u8::from(mask.pore[l]));
    let fine: Dims = [d[0] * r, d[1] * r, d[2] * r];
    let weights: Vec<Vec<(usize, f64)>> = (0..3)
        .map(|a| {
            (0..fine[a])
                .map(|i| axis_weight(d[a], (i as f64 + 0.5) / r as f64))
                .collect()
        })
        .collect();
    let mut out: Vec<T> = Vec::with_capacity(volume(fine));
    out.par_extend((0..fine[2]).into_par_iter().flat_map_iter(|k| {
        let (weights, smooth, binary, f) = (&weights, &smooth, &binary, &f);
        (0..fine[1] * fine[0]).map(move |n| {
            let (i, j) = (n % fine[0], n / fine[0]);
            let t = Trilinear::new(d, [weights[0][i], weights[1][j], weights[2][k]]);
            f(t.of(d, |l| smooth[l]), t.of(d, binary))
        })
    }));
    (fine, out)
}

/// The level of [`smoothed_surface`] at any point: the larger of the smoothed (σ) and the
/// unsmoothed pore indicator of the image, each interpolated trilinearly between the voxel
/// centres (clamped to the outermost centres, as the refined grids are); the surface is its
/// ½-level set. Holds the smoothed field, 4 bytes an image voxel.
pub struct SurfaceLevel<'a> {
    mask: &'a PoreMask,
    smooth: Vec<f32>,
}

impl<'a> SurfaceLevel<'a> {
    pub fn new(mask: &'a PoreMask, sigma: f64) -> Self {
        let indicator: Vec<f64> = mask.pore.iter().map(|&p| f64::from(u8::from(p))).collect();
        let smooth = gaussian(&indicator, mask.dims, sigma)
            .into_iter()
            .map(|v| v as f32)
            .collect();
        SurfaceLevel { mask, smooth }
    }

    /// The level at `x`, in image voxel units from the image's corner (voxel centres at
    /// i + ½). Above ½ in the pore.
    pub fn at(&self, x: [f64; 3]) -> f64 {
        let d = self.mask.dims;
        let t = Trilinear::new(d, [0, 1, 2].map(|a| axis_weight(d[a], x[a])));
        let smooth = t.of(d, |l| f64::from(self.smooth[l]));
        let binary = t.of(d, |l| f64::from(u8::from(self.mask.pore[l])));
        smooth.max(binary)
    }
}

/// The pore space of `mask` on a grid `refine` times finer per axis, with the voxel staircase
/// smoothed away: the pore indicator (1 in pore, 0 in solid) is smoothed with a Gaussian of
/// `sigma` image voxels ([`gaussian`], mirrored at the box faces, so a face stays a flat cut),
/// interpolated trilinearly to the fine voxel centres, and a fine voxel is pore where the result
/// exceeds 1/2 (the interface of the binary image: a flat face between pore and solid stays where
/// it was). Voxel size divided by `refine`. `refine = 1` and `sigma = 0` give `mask` back.
///
/// Why: particles of a radius near the voxel size rest against the steps of a voxelised surface
/// (ledges one voxel high) that a real grain does not have; see `native::dem::walls`.
pub fn smoothed_refinement(mask: &PoreMask, refine: usize, sigma: f64) -> PoreMask {
    let (fine, pore) = refined_level(mask, refine, sigma, |v, _| v > 0.5);
    PoreMask::new(fine, mask.voxel_size / refine.max(1) as f64, pore)
}

/// The flow's pore surface on a grid `refine` times finer, with its level kept at every fine
/// voxel centre ([`PoreMask::surface`]: the flow solver reads where the ½-level set crosses
/// each link between a fluid face and a wall from it). The level is the larger of the smoothed
/// indicator (σ = `sigma`) and the unsmoothed one, both interpolated trilinearly: the smoothed
/// surface where it lies outside the voxels' own (chamfered) surface, the voxels' where the
/// smoothing would pull the wall inside them. Both fields are kept: the largest of two linear
/// functions along a link is not the linear interpolant of the largest values. The Gaussian alone shrinks what is thin: a
/// one-voxel square duct has indicator 0.54 at its axis at σ = 0.45, a surface 0.2 voxel
/// across, where the image says only that the duct is about a voxel wide; with the maximum a
/// one-voxel gap keeps its voxel walls (the unsmoothed interpolant crosses ½ on the voxel
/// face), and the pore space is never less than the image's pore voxels, so its connectivity
/// is the image's.
pub fn smoothed_surface(mask: &PoreMask, refine: usize, sigma: f64) -> PoreMask {
    let (fine, all) = refined_level(mask, refine, sigma, |v, b| {
        (v.max(b) > 0.5, v as f32, b as f32)
    });
    let mut pore = Vec::with_capacity(all.len());
    let mut smoothed = Vec::with_capacity(all.len());
    let mut voxels = Vec::with_capacity(all.len());
    for (p, v, b) in all {
        pore.push(p);
        smoothed.push(v);
        voxels.push(b);
    }
    PoreMask::new(fine, mask.voxel_size / refine.max(1) as f64, pore)
        .with_surface(vec![smoothed, voxels])
}

/// The staircase of [`smoothed_surface`] on its grid: the fine voxels whose centres lie inside
/// the surface, without the level fields (what OpenFOAM's voxel mesh of the surface is).
pub fn smoothed_surface_staircase(mask: &PoreMask, refine: usize, sigma: f64) -> PoreMask {
    let (fine, pore) = refined_level(mask, refine, sigma, |v, b| v.max(b) > 0.5);
    PoreMask::new(fine, mask.voxel_size / refine.max(1) as f64, pore)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirror_folds_about_the_faces() {
        assert_eq!(
            (-3..8).map(|i| mirror(i, 4)).collect::<Vec<_>>(),
            vec![2, 1, 0, 0, 1, 2, 3, 3, 2, 1, 0]
        );
    }

    #[test]
    fn smoothing_keeps_constants_and_the_total_of_a_mirrored_field() {
        let dims = [5, 4, 3];
        let ones = vec![1.0; 60];
        for v in gaussian(&ones, dims, 1.3) {
            assert!((v - 1.0).abs() < 1e-12);
        }
        // A point in the middle of a big box spreads with variance σ² along each axis.
        let dims = [21, 21, 21];
        let mut v = vec![0.0; 21 * 21 * 21];
        let c = 10 + 21 * (10 + 21 * 10);
        v[c] = 1.0;
        let s = gaussian(&v, dims, 1.0);
        let total: f64 = s.iter().sum();
        assert!((total - 1.0).abs() < 1e-12);
        let var_x: f64 = s
            .iter()
            .enumerate()
            .map(|(n, w)| w * ((n % 21) as f64 - 10.0).powi(2))
            .sum();
        // Truncation at 3σ loses 0.3 % of the weight, mostly from the tails.
        assert!((var_x - 1.0).abs() < 0.03, "{var_x}");
    }
}

#[cfg(test)]
mod refinement_tests {
    use super::*;

    #[test]
    fn a_flat_interface_stays_where_it_was_and_keeps_its_pore_fraction() {
        // Solid below z = 5 voxels of a 6 x 5 x 12 box: refined 3x the interface is at z = 15
        // fine voxels, exactly, for any smoothing (a plane is a fixed point of the Gaussian).
        let d = [6, 5, 12];
        let pore: Vec<bool> = (0..volume(d)).map(|n| n / 30 >= 5).collect();
        let mask = PoreMask::new(d, 2e-6, pore);
        for sigma in [0.0, 1.0, 1.5] {
            let fine = smoothed_refinement(&mask, 3, sigma);
            assert_eq!(fine.dims, [18, 15, 36]);
            assert!((fine.voxel_size - 2e-6 / 3.0).abs() < 1e-21);
            for n in 0..fine.pore.len() {
                assert_eq!(
                    fine.pore[n],
                    n / (18 * 15) >= 15,
                    "sigma {sigma}, voxel {n}"
                );
            }
        }
        let same = smoothed_refinement(&mask, 1, 0.0);
        assert_eq!(same.pore, mask.pore);
    }
}
