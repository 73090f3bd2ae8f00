//! Where the pore surface crosses the links between wall-adjacent faces and their walls.
//!
//! With a sub-voxel surface ([`PoreMask::surface`](crate::image::voxel::PoreMask)), the no-slip
//! wall of a face is not half a voxel away (the staircase) but where the surface crosses the
//! link from the face centre to the neighbouring face position. The pore is where the largest
//! of the level fields' trilinear interpolants exceeds ½. Along the link each interpolant is
//! linear (the link runs along a grid line of it at a fixed fraction of the other two), so each
//! field crosses at θ = (φ_f − ½)/(φ_f − φ_n) cells, and the largest of them crosses last: the
//! wall is at the largest θ (a field already below ½ at the face does not count; one still
//! above ½ at the neighbour means the pore goes on past the link).
//!
//! Where the mask and the level disagree (a voxel made solid by clogging, a pore voxel the
//! level calls solid) there is no crossing on the link and the caller keeps the staircase wall.

use crate::geom::{linear, Dims};

/// Nearest a wall may come to a face centre, cells: keeps the wall coefficient 1/θ bounded
/// (at most 20× the staircase's 2) where the surface grazes a face.
pub(crate) const THETA_MIN: f64 = 0.05;

/// The smoothed indicator on the mask's voxel grid and how its box continues.
pub(crate) struct SurfaceLinks<'a> {
    levels: &'a [Vec<f32>],
    dims: Dims,
    periodic: [bool; 3],
}

impl<'a> SurfaceLinks<'a> {
    pub fn new(levels: &'a [Vec<f32>], dims: Dims, periodic: [bool; 3]) -> Self {
        SurfaceLinks {
            levels,
            dims,
            periodic,
        }
    }

    /// φ at voxel `p` (may lie one step outside the box: wrapped on a periodic direction,
    /// else the mirror image, which for one step is the face voxel itself, as the smoothing
    /// mirrored the field there).
    fn at(&self, level: &[f32], p: [isize; 3]) -> f64 {
        let mut q = [0usize; 3];
        for t in 0..3 {
            let n = self.dims[t] as isize;
            q[t] = if self.periodic[t] {
                p[t].rem_euclid(n) as usize
            } else {
                p[t].clamp(0, n - 1) as usize
            };
        }
        f64::from(level[linear(self.dims, q[0], q[1], q[2])])
    }

    /// Number of level fields (the pore is where the largest exceeds ½).
    pub fn fields(&self) -> usize {
        self.levels.len()
    }

    /// Largest level at voxel `p` (wrapped or mirrored as in `at`): above ½ where the surface
    /// puts the voxel centre in the pore.
    pub fn level_at_voxel(&self, p: [isize; 3]) -> f64 {
        self.levels
            .iter()
            .map(|l| self.at(l, p))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Level field `field` at voxel `p` (wrapped or mirrored as in `at`).
    pub fn voxel_level(&self, field: usize, p: [isize; 3]) -> f64 {
        self.at(&self.levels[field], p)
    }

    /// Distance (cells, in [`THETA_MIN`], 1]) from the face of component `c` of cell `cc`
    /// (the face between cc − e_c and cc) to the surface along neighbour slot `d` (2t: −e_t,
    /// 2t + 1: +e_t), or `None` when the level has no crossing there.
    pub fn theta(&self, cc: [usize; 3], c: usize, d: usize) -> Option<f64> {
        let p = cc.map(|v| v as isize);
        let mut back = p;
        back[c] -= 1;
        let t = d / 2;
        let s = if d % 2 == 1 { 1 } else { -1 };
        let (mut q, mut qb) = (p, back);
        q[t] += s;
        qb[t] += s;
        let mut theta: Option<f64> = None;
        for level in self.levels {
            let face = 0.5 * (self.at(level, p) + self.at(level, back));
            let next = 0.5 * (self.at(level, q) + self.at(level, qb));
            if face <= 0.5 {
                continue;
            }
            if next >= 0.5 {
                return None;
            }
            let t = (face - 0.5) / (face - next);
            theta = Some(theta.map_or(t, |m: f64| m.max(t)));
        }
        theta.map(|t| t.clamp(THETA_MIN, 1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat wall at a voxel face, seen from either side of a smoothed step: θ = ½ exactly;
    /// a tilted level puts it where the linear interpolant crosses ½.
    #[test]
    fn crossings_of_the_interpolated_level() {
        let dims = [2, 4, 1];
        // y-profile 0.9, 0.7, 0.3, 0.1 (symmetric about the face at y = 2)
        let level: Vec<f32> = [0.9f32, 0.9, 0.7, 0.7, 0.3, 0.3, 0.1, 0.1].to_vec();
        let levels = vec![level];
        let s = SurfaceLinks::new(&levels, dims, [false; 3]);
        // x-face of cell (1, 1): towards +y the neighbour face at y = 2 has φ = 0.3
        assert!((s.theta([1, 1, 0], 0, 3).unwrap() - 0.5).abs() < 1e-7);
        assert!(s.theta([1, 1, 0], 0, 2).is_none());
        // no crossing between two fluid face positions, nor from a face the level calls solid
        assert!(s.theta([1, 0, 0], 0, 3).is_none());
        assert!(s.theta([1, 2, 0], 0, 3).is_none());
        // no crossing out of the box along z (mirror)
        assert!(s.theta([1, 1, 0], 0, 5).is_none());
    }
}
