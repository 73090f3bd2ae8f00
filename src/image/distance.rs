//! Exact Euclidean distance transform of a voxel grid: separable lower-envelope passes, parallel.
//!
//! Algorithm: Felzenszwalb & Huttenlocher, "Distance transforms of sampled functions", Theory of
//! Computing 8 (2012). A first pass along x computes the 1D distance to the nearest feature voxel
//! of the row (two scans); the passes along y and z take the lower envelope of the parabolas
//! `f(q) + (p − q)²` of the previous pass, which gives the exact squared Euclidean distance in
//! O(N) time. Every pass works line by line in place on one `Vec<f32>` (4 bytes per voxel), lines
//! in parallel with rayon. Distances are in voxel units between voxel centres; squared distances
//! are integers, stored exactly in f32 for images up to ~2000 voxels a side.
//!
//! Faces of the image may carry a virtual feature layer just outside them (a wall one voxel past
//! the last row): [`Outside`]. Such a layer enters a pass as a site of value 0 at index −1 or n
//! along its own axis, which is exact because the distance to the union of the image features and
//! the wall planes is the minimum of the two distances.

use rayon::prelude::*;

use crate::geom::{volume, Axis, Dims};
use crate::image::components::{check_mask, MaskError};
use crate::image::voxel::PoreMask;

/// What lies beyond the six faces of the image for the distance transform.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Outside {
    /// Nothing: only feature voxels inside the image count.
    Open,
    /// A feature layer just outside the four faces parallel to this axis (the walls of a core
    /// holder around a sample with flow along the axis); the inlet and outlet faces are open.
    FeatureOnSides(Axis),
    /// Per face: `walls[axis][0]` is the face at index 0, `walls[axis][1]` the face at the last
    /// index; `true` puts a feature layer just outside that face.
    Faces([[bool; 2]; 3]),
}

impl Outside {
    /// The per-face wall flags, `[axis][low, high]`.
    pub fn walls(self) -> [[bool; 2]; 3] {
        match self {
            Outside::Open => [[false; 2]; 3],
            Outside::FeatureOnSides(axis) => {
                let mut w = [[true; 2]; 3];
                w[axis.index()] = [false, false];
                w
            }
            Outside::Faces(w) => w,
        }
    }
}

/// Squared Euclidean distance (voxel units², between voxel centres) from every voxel to the
/// nearest feature voxel, `is_feature(n)` for linear x-fastest index `n`, or to the nearest wall
/// layer of `outside`. Feature voxels get 0; `f32::INFINITY` where there is no feature at all.
///
/// Cost: O(N) time, three passes; memory: the returned `Vec<f32>` plus O(max dim) per thread.
pub fn squared_distance_to<F>(dims: Dims, is_feature: F, outside: Outside) -> Vec<f32>
where
    F: Fn(usize) -> bool + Sync,
{
    let n = volume(dims);
    let mut out = vec![0.0f32; n];
    if n == 0 {
        return out;
    }
    let walls = outside.walls();
    let nx = dims[0];

    // Pass 1, along x: 1D distance to the nearest feature of the row, squared.
    out.par_chunks_mut(nx).enumerate().for_each(|(row, line)| {
        let base = row * nx;
        let mut last: Option<usize> = None; // index + 1 of the last feature (0 = wall at −1)
        if walls[0][0] {
            last = Some(0);
        }
        for (i, v) in line.iter_mut().enumerate() {
            if is_feature(base + i) {
                last = Some(i + 1);
            }
            *v = match last {
                Some(l) => (i + 1 - l) as f32,
                None => f32::INFINITY,
            };
        }
        let mut next: Option<usize> = if walls[0][1] { Some(nx) } else { None };
        for i in (0..nx).rev() {
            if line[i] == 0.0 {
                next = Some(i);
            }
            let mut d = line[i];
            if let Some(q) = next {
                d = d.min((q - i) as f32);
            }
            line[i] = d * d;
        }
    });

    envelope_passes(dims, &mut out, walls);
    out
}

/// Distance transform of a sampled function (Felzenszwalb & Huttenlocher's general form): for
/// every voxel p, min over voxels q with finite `f(q)` of `f(q) + |p − q|²` (voxel units), with
/// wall layers of `outside` acting as sites of value 0. `f` may be negative: with
/// `f(q) = −r(q)²` the result is the power distance, ≤ 0 exactly where p lies in some ball of
/// centre q and radius r(q). `f32::INFINITY` where there is no site.
pub fn sampled_function_transform<F>(dims: Dims, f: F, outside: Outside) -> Vec<f32>
where
    F: Fn(usize) -> f32 + Sync,
{
    let n = volume(dims);
    let mut out = vec![0.0f32; n];
    if n == 0 {
        return out;
    }
    let walls = outside.walls();
    let nx = dims[0];
    out.par_chunks_mut(nx).enumerate().for_each_init(
        || Envelope::with_capacity(nx + 2),
        |env, (row, line)| {
            let base = row * nx;
            for (i, v) in line.iter_mut().enumerate() {
                *v = f(base + i);
            }
            env.build(line, walls[0]);
            env.evaluate(line);
        },
    );
    envelope_passes(dims, &mut out, walls);
    out
}

/// Columns gathered at a time in the y and z passes: one 64-byte cache line of f32.
const BLOCK: usize = 16;

/// The lower-envelope passes along y and z, in place on the result of the x pass. Lines are
/// processed BLOCK at a time (neighbouring x), gathered into a contiguous buffer so that each
/// cache line of the field is read and written once per pass.
fn envelope_passes(dims: Dims, out: &mut [f32], walls: [[bool; 2]; 3]) {
    let [nx, ny, nz] = dims;
    // Pass 2, along y: per z slice.
    if ny > 1 || walls[1][0] || walls[1][1] {
        out.par_chunks_mut(nx * ny).for_each_init(
            || (Envelope::with_capacity(ny + 2), vec![0.0f32; BLOCK * ny]),
            |(env, buf), slice| {
                for i0 in (0..nx).step_by(BLOCK) {
                    let w = BLOCK.min(nx - i0);
                    for j in 0..ny {
                        let row = &slice[i0 + nx * j..i0 + nx * j + w];
                        for (b, v) in row.iter().enumerate() {
                            buf[b * ny + j] = *v;
                        }
                    }
                    for line in buf.chunks_mut(ny).take(w) {
                        env.build(line, walls[1]);
                        env.evaluate(line);
                    }
                    for j in 0..ny {
                        let row = &mut slice[i0 + nx * j..i0 + nx * j + w];
                        for (b, v) in row.iter_mut().enumerate() {
                            *v = buf[b * ny + j];
                        }
                    }
                }
            },
        );
    }

    // Pass 3, along z: per y. Lines of different y are disjoint sets of voxels.
    if nz > 1 || walls[2][0] || walls[2][1] {
        let ptr = SharedMut(out.as_mut_ptr());
        let stride = nx * ny;
        (0..ny).into_par_iter().for_each_init(
            || (Envelope::with_capacity(nz + 2), vec![0.0f32; BLOCK * nz]),
            |(env, buf), j| {
                let p = ptr;
                for i0 in (0..nx).step_by(BLOCK) {
                    let w = BLOCK.min(nx - i0);
                    for k in 0..nz {
                        let base = i0 + nx * j + stride * k;
                        for b in 0..w {
                            // SAFETY: base + b < n, and voxel (i0 + b, j, k) is touched only
                            // by the task of this j.
                            buf[b * nz + k] = unsafe { *p.0.add(base + b) };
                        }
                    }
                    for line in buf.chunks_mut(nz).take(w) {
                        env.build(line, walls[2]);
                        env.evaluate(line);
                    }
                    for k in 0..nz {
                        let base = i0 + nx * j + stride * k;
                        for b in 0..w {
                            // SAFETY: as above.
                            unsafe { *p.0.add(base + b) = buf[b * nz + k] };
                        }
                    }
                }
            },
        );
    }
}

/// Squared distance to the nearest `true` voxel of `features` (same layout as `dims`); see
/// [`squared_distance_to`]. Voxels beyond the end of a too-short slice count as non-features.
pub fn squared_distance_to_mask(dims: Dims, features: &[bool], outside: Outside) -> Vec<f32> {
    squared_distance_to(dims, |n| features.get(n).copied().unwrap_or(false), outside)
}

/// Squared distance (voxel units²) from each voxel centre to the nearest solid voxel centre (or
/// wall layer of `sides`); 0 for solid voxels.
pub fn pore_squared_distance(mask: &PoreMask, sides: Outside) -> Result<Vec<f32>, MaskError> {
    check_mask(mask)?;
    let pore = &mask.pore;
    Ok(squared_distance_to(mask.dims, |n| !pore[n], sides))
}

/// Distance (voxel units) from each pore voxel centre to the nearest solid voxel centre (or wall
/// layer of `sides`); 0 for solid voxels. `f32::INFINITY` for an all-pore image with no walls.
/// Multiply by `mask.voxel_size` for metres.
pub fn pore_distance(mask: &PoreMask, sides: Outside) -> Result<Vec<f32>, MaskError> {
    let mut d = pore_squared_distance(mask, sides)?;
    d.par_iter_mut().for_each(|v| *v = v.sqrt());
    Ok(d)
}

/// Signed distance (voxel units) to the pore/solid interface, taken half a voxel before the
/// nearest voxel centre of the other phase: `d_solid − 0.5` in pore voxels (≥ 0.5), and
/// `−(d_pore − 0.5)` in solid voxels (≤ −0.5), where `d_solid` / `d_pore` are the distances to
/// the nearest solid / pore voxel centre. Walls of `sides` are solid for the pore side only.
/// For DEM walls: a sphere of radius a centred in the pore overlaps the wall when the value at its
/// centre is below a. Costs two distance transforms.
pub fn signed_solid_distance(mask: &PoreMask, sides: Outside) -> Result<Vec<f32>, MaskError> {
    check_mask(mask)?;
    let pore = &mask.pore;
    let mut to_solid = squared_distance_to(mask.dims, |n| !pore[n], sides);
    let to_pore = squared_distance_to(mask.dims, |n| pore[n], Outside::Open);
    to_solid
        .par_iter_mut()
        .zip(to_pore.par_iter())
        .zip(pore.par_iter())
        .for_each(|((s, p), &is_pore)| {
            *s = if is_pore {
                s.sqrt() - 0.5
            } else {
                -(p.sqrt() - 0.5)
            };
        });
    Ok(to_solid)
}

/// A raw pointer shared by tasks that write disjoint elements.
#[derive(Clone, Copy)]
struct SharedMut(*mut f32);
// SAFETY: used only where every task reads and writes a disjoint set of indices.
unsafe impl Send for SharedMut {}
unsafe impl Sync for SharedMut {}

/// Lower envelope of the parabolas `f(q) + (p − q)²` of one line (Felzenszwalb & Huttenlocher).
/// Intersections are compared by cross-multiplication instead of division; with integer inputs
/// every product is an exact f64 integer, so the envelope is exact.
struct Envelope {
    /// Site positions (−1 and n for wall layers).
    v: Vec<f64>,
    /// `f(v) + v²` of each site.
    g: Vec<f64>,
    /// Number of sites in the envelope.
    len: usize,
}

impl Envelope {
    fn with_capacity(n: usize) -> Self {
        Envelope {
            v: vec![0.0; n],
            g: vec![0.0; n],
            len: 0,
        }
    }

    #[inline]
    fn push(&mut self, q: f64, fq: f64) {
        let gq = fq + q * q;
        let mut k = self.len;
        // Drop the last parabola while the new one overtakes it before it overtook its
        // predecessor: s(k−1, q) <= s(k−2, k−1).
        while k >= 2 {
            let (v1, g1) = (self.v[k - 1], self.g[k - 1]);
            let (v0, g0) = (self.v[k - 2], self.g[k - 2]);
            if (gq - g1) * (v1 - v0) <= (g1 - g0) * (q - v1) {
                k -= 1;
            } else {
                break;
            }
        }
        self.v[k] = q;
        self.g[k] = gq;
        self.len = k + 1;
    }

    fn build(&mut self, line: &[f32], walls: [bool; 2]) {
        if self.v.len() < line.len() + 2 {
            self.v.resize(line.len() + 2, 0.0);
            self.g.resize(line.len() + 2, 0.0);
        }
        self.len = 0;
        if walls[0] {
            self.push(-1.0, 0.0);
        }
        for (q, &fq) in line.iter().enumerate() {
            if fq.is_finite() {
                self.push(q as f64, fq as f64);
            }
        }
        if walls[1] {
            self.push(line.len() as f64, 0.0);
        }
    }

    fn evaluate(&self, line: &mut [f32]) {
        let len = self.len;
        if len == 0 {
            line.iter_mut().for_each(|x| *x = f32::INFINITY);
            return;
        }
        let (v, g) = (&self.v[..len], &self.g[..len]);
        let mut k = 0;
        for (p, out) in line.iter_mut().enumerate() {
            let p = p as f64;
            // Advance while parabola k + 1 is already lower at p: s(k, k+1) < p.
            while k + 1 < len && g[k + 1] - g[k] < 2.0 * p * (v[k + 1] - v[k]) {
                k += 1;
            }
            let dp = p - v[k];
            *out = (dp * dp + (g[k] - v[k] * v[k])) as f32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::unlinear;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn brute(dims: Dims, feat: &[bool], outside: Outside) -> Vec<f32> {
        let walls = outside.walls();
        let n = volume(dims);
        (0..n)
            .map(|p| {
                let a = unlinear(dims, p);
                let mut best = f64::INFINITY;
                for (q, &f) in feat.iter().enumerate() {
                    if f {
                        let b = unlinear(dims, q);
                        let d: f64 = (0..3).map(|t| (a[t] as f64 - b[t] as f64).powi(2)).sum();
                        best = best.min(d);
                    }
                }
                for t in 0..3 {
                    if walls[t][0] {
                        best = best.min((a[t] as f64 + 1.0).powi(2));
                    }
                    if walls[t][1] {
                        best = best.min((dims[t] as f64 - a[t] as f64).powi(2));
                    }
                }
                best as f32
            })
            .collect()
    }

    #[test]
    fn matches_brute_force() {
        let cases: [(Dims, f64); 5] = [
            ([7, 5, 9], 0.1),
            ([7, 5, 9], 0.02),
            ([1, 6, 3], 0.3),
            ([11, 1, 1], 0.2),
            ([4, 9, 5], 0.005),
        ];
        let outsides = [
            Outside::Open,
            Outside::FeatureOnSides(Axis::X),
            Outside::FeatureOnSides(Axis::Z),
            Outside::Faces([[true, false], [false, false], [false, true]]),
        ];
        for seed in 0..6u64 {
            for &(dims, p) in &cases {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let feat: Vec<bool> = (0..volume(dims)).map(|_| rng.gen_bool(p)).collect();
                for &o in &outsides {
                    let fast = squared_distance_to_mask(dims, &feat, o);
                    let slow = brute(dims, &feat, o);
                    assert_eq!(fast, slow, "dims {dims:?} p {p} seed {seed} {o:?}");
                }
            }
        }
    }

    #[test]
    fn sampled_function_matches_brute_force() {
        for seed in 0..4u64 {
            let dims = [7, 5, 9];
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let f: Vec<f32> = (0..volume(dims))
                .map(|_| {
                    if rng.gen_bool(0.2) {
                        rng.gen_range(-20.0f32..20.0)
                    } else {
                        f32::INFINITY
                    }
                })
                .collect();
            for o in [Outside::Open, Outside::FeatureOnSides(Axis::Y)] {
                let walls = o.walls();
                let fast = sampled_function_transform(dims, |n| f[n], o);
                for (p, &got) in fast.iter().enumerate() {
                    let a = unlinear(dims, p);
                    let mut best = f64::INFINITY;
                    for (q, &fq) in f.iter().enumerate() {
                        let b = unlinear(dims, q);
                        let d: f64 = (0..3).map(|t| (a[t] as f64 - b[t] as f64).powi(2)).sum();
                        best = best.min(fq as f64 + d);
                    }
                    for t in 0..3 {
                        if walls[t][0] {
                            best = best.min((a[t] as f64 + 1.0).powi(2));
                        }
                        if walls[t][1] {
                            best = best.min((dims[t] as f64 - a[t] as f64).powi(2));
                        }
                    }
                    assert!((got as f64 - best).abs() < 1e-4, "{p}: {got} vs {best}");
                }
            }
        }
    }

    #[test]
    fn no_feature_is_infinite_and_empty_is_empty() {
        let d = squared_distance_to([3, 4, 5], |_| false, Outside::Open);
        assert!(d.iter().all(|v| v.is_infinite()));
        assert!(squared_distance_to([0, 4, 5], |_| true, Outside::Open).is_empty());
    }

    #[test]
    fn pore_distance_and_signed() {
        // Slab of pore between two solid planes at y = 0 and y = 6.
        let dims = [3, 7, 2];
        let pore: Vec<bool> = (0..volume(dims))
            .map(|n| {
                let [_, j, _] = unlinear(dims, n);
                j != 0 && j != 6
            })
            .collect();
        let mask = PoreMask::new(dims, 1e-6, pore);
        let d = pore_distance(&mask, Outside::Open).unwrap();
        let s = signed_solid_distance(&mask, Outside::Open).unwrap();
        for n in 0..volume(dims) {
            let [_, j, _] = unlinear(dims, n);
            let want = j.min(6 - j) as f32;
            assert_eq!(d[n], want);
            let ws = if want == 0.0 { -0.5 } else { want - 0.5 };
            assert_eq!(s[n], ws);
        }
        let bad = PoreMask {
            dims,
            voxel_size: 1.0,
            pore: vec![true; 3],
            surface: None,
        };
        assert!(pore_distance(&bad, Outside::Open).is_err());
    }
}
