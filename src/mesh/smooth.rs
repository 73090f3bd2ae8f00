//! Gaussian smoothing of a voxel field, separable, with mirror images across the box faces.
//!
//! The kernel is g(n) ∝ exp(−n² / (2σ²)) for |n| ≤ ⌈3σ⌉ voxels, normalised to sum 1, applied
//! along x, then y, then z. Outside the box the field is its mirror image about the face
//! (sample −1 is sample 0, −2 is 1, ...), so the smoothed field is symmetric across every box
//! face and its level sets meet the faces at right angles.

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
