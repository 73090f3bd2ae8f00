//! Retained particles painted into the pore space as solid voxels.
//!
//! A voxel becomes solid when at least 4 of its 8 sub-voxel sample points (the centres of its
//! 2×2×2 octants) lie inside a retained sphere, i.e. when the sphere covers about half of it or
//! more: a particle of diameter d blocks about (d/h)³ π/6 voxels, whatever its position.

use crate::geom::linear;
use crate::image::voxel::PoreMask;

/// `clean` with the spheres (centre m, radius m; origin at the image corner) made solid.
/// Returns the new mask and the number of voxels painted.
pub fn paint_spheres(clean: &PoreMask, spheres: &[([f64; 3], f64)]) -> (PoreMask, usize) {
    let mut mask = clean.clone();
    let h = clean.voxel_size;
    let dims = clean.dims;
    let mut painted = 0;
    for &(c, r) in spheres {
        let lo: [usize; 3] = std::array::from_fn(|a| ((c[a] - r) / h).floor().max(0.0) as usize);
        let hi: [usize; 3] =
            std::array::from_fn(|a| (((c[a] + r) / h).ceil().max(0.0) as usize).min(dims[a]));
        let r2 = r * r;
        for k in lo[2]..hi[2] {
            for j in lo[1]..hi[1] {
                for i in lo[0]..hi[0] {
                    let n = linear(dims, i, j, k);
                    if !mask.pore[n] {
                        continue;
                    }
                    let mut inside = 0;
                    for o in 0..8 {
                        let p = [
                            (i as f64 + 0.25 + 0.5 * (o & 1) as f64) * h,
                            (j as f64 + 0.25 + 0.5 * ((o >> 1) & 1) as f64) * h,
                            (k as f64 + 0.25 + 0.5 * ((o >> 2) & 1) as f64) * h,
                        ];
                        let d2: f64 = (0..3).map(|a| (p[a] - c[a]).powi(2)).sum();
                        inside += usize::from(d2 <= r2);
                    }
                    if inside >= 4 {
                        mask.pore[n] = false;
                        painted += 1;
                    }
                }
            }
        }
    }
    (mask, painted)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sphere_paints_about_its_volume() {
        let h = 1e-6;
        let clean = PoreMask::new([40, 40, 40], h, vec![true; 64000]);
        let r = 6.3e-6;
        let (m, n) = paint_spheres(&clean, &[([20.2e-6, 19.7e-6, 20.5e-6], r)]);
        let exact = 4.0 / 3.0 * std::f64::consts::PI * (r / h).powi(3);
        assert!(
            (n as f64 / exact - 1.0).abs() < 0.05,
            "{n} voxels vs {exact}"
        );
        assert_eq!(m.pore.iter().filter(|&&p| !p).count(), n);
    }

    #[test]
    fn spheres_outside_the_image_paint_nothing_and_do_not_panic() {
        let clean = PoreMask::new([4, 4, 4], 1.0, vec![true; 64]);
        let (_, n) = paint_spheres(&clean, &[([-10.0, 2.0, 2.0], 1.0), ([2.0, 20.0, 2.0], 1.0)]);
        assert_eq!(n, 0);
    }
}
