//! Keeps marching cubes' vertices off the grid points: a field nudged so that the level set
//! crosses every grid edge at least a fraction `delta` of the edge from either end.
//!
//! Where the level `iso` passes within a hair of a grid point, the crossings on the up to six
//! edges at that point all lie next to it and marching cubes joins them with needle and cap
//! triangles (angles of hundredths of a degree on a Berea crop), which gmsh's
//! reparametrisation rejects. Moving the value at such a point away from `iso`, never across
//! it, moves those crossings out to `delta` of the edge: on edge (p, q) with f_p and f_q on
//! opposite sides the crossing is at t = (f_p − iso) / (f_p − f_q) from p, and t = δ needs
//! f_p' = (iso − δ f_q) / (1 − δ). The sign of every value stays, so the pore/solid side of
//! every grid point, the topology of every cube except where a face's midpoint decider flips,
//! and the closedness of the surface are kept; a vertex moves by at most δ edge lengths.
//! This is the "vertex clearance" remedy of the marching-cubes literature done on the field
//! (the field is changed, not the triangles, so neighbouring cubes stay consistent).

/// Nudges `values` (on a `dims` grid, x fastest) in place; returns the number of passes made
/// (each a Jacobi sweep over all points; stops when a sweep changes nothing, at most 50).
pub fn clear_crossings(values: &mut [f64], dims: [usize; 3], iso: f64, delta: f64) -> usize {
    assert!((0.0..0.5).contains(&delta), "delta in [0, ½)");
    let [nx, ny, nz] = dims;
    let at = |i: usize, j: usize, k: usize| i + nx * (j + ny * k);
    let mut passes = 0;
    while passes < 50 {
        passes += 1;
        let old = values.to_vec();
        let mut changed = false;
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let p = at(i, j, k);
                    let fp = old[p];
                    let inside = fp > iso;
                    let mut target = fp;
                    let mut visit = |q: usize| {
                        let fq = old[q];
                        if (fq > iso) == inside {
                            return;
                        }
                        let t = (fp - iso) / (fp - fq);
                        if t < delta {
                            let want = (iso - delta * fq) / (1.0 - delta);
                            if (want - iso).abs() > (target - iso).abs() {
                                target = want;
                            }
                        }
                    };
                    if i > 0 {
                        visit(at(i - 1, j, k));
                    }
                    if i + 1 < nx {
                        visit(at(i + 1, j, k));
                    }
                    if j > 0 {
                        visit(at(i, j - 1, k));
                    }
                    if j + 1 < ny {
                        visit(at(i, j + 1, k));
                    }
                    if k > 0 {
                        visit(at(i, j, k - 1));
                    }
                    if k + 1 < nz {
                        visit(at(i, j, k + 1));
                    }
                    if target != fp {
                        // Never onto iso itself: a value equal to iso counts as outside.
                        values[p] = target;
                        changed = true;
                    }
                }
            }
        }
        if !changed {
            break;
        }
    }
    passes
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every crossing of the nudged field is at least δ from both ends of its edge (up to
    /// rounding), every value keeps its side of iso, and a field already clear is untouched.
    #[test]
    fn crossings_end_up_clear_of_the_grid_points() {
        let dims = [9, 8, 7];
        let n = dims[0] * dims[1] * dims[2];
        // A ball-like field with values landing very near iso at some points.
        let mut f: Vec<f64> = (0..n)
            .map(|m| {
                let p = crate::geom::unlinear(dims, m);
                let r2: f64 = p
                    .iter()
                    .zip([4.0, 3.7, 3.2])
                    .map(|(&x, c)| (x as f64 - c).powi(2))
                    .sum();
                1.0 / (1.0 + (r2 / 6.0).powi(2))
            })
            .collect();
        f[crate::geom::linear(dims, 4, 1, 3)] = 0.5 + 1e-7;
        f[crate::geom::linear(dims, 1, 3, 3)] = 0.5;
        let before = f.clone();
        let delta = 0.1;
        let passes = clear_crossings(&mut f, dims, 0.5, delta);
        assert!((2..50).contains(&passes), "{passes}");
        for m in 0..n {
            assert_eq!(f[m] > 0.5, before[m] > 0.5, "point {m} changed side");
            assert!((f[m] - 0.5).abs() >= (before[m] - 0.5).abs());
            let p = crate::geom::unlinear(dims, m);
            for d in 0..3 {
                if p[d] + 1 == dims[d] {
                    continue;
                }
                let mut q = p;
                q[d] += 1;
                let o = crate::geom::linear(dims, q[0], q[1], q[2]);
                if (f[m] > 0.5) != (f[o] > 0.5) {
                    let t = (f[m] - 0.5) / (f[m] - f[o]);
                    assert!(
                        t >= delta - 1e-12 && t <= 1.0 - delta + 1e-12,
                        "{t} at {p:?}"
                    );
                }
            }
        }
        let mut again = f.clone();
        assert_eq!(clear_crossings(&mut again, dims, 0.5, delta), 1);
        assert_eq!(again, f);
    }
}
