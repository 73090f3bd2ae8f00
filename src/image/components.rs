//! Face-connected (6-neighbour) components of the pore voxels, the percolating cluster, porosities.
//!
//! Algorithm: run-length union-find. Each x-row is cut into runs of consecutive pore voxels (in
//! parallel over z slices); two runs in rows that share a face (same z and y ± 1, or same y and
//! z ± 1) are joined when their x-intervals overlap. Unions are done in parallel over slabs of z
//! slices on disjoint parts of the parent array, then across slab boundaries; roots are always the
//! smallest run index, so labels come out numbered by the first voxel of each component in
//! x-fastest order, independent of the thread count. Cost O(N) to find runs plus O(R α(R)) for
//! R runs; memory 8 bytes per run + 4 per run for the parent array.

use rayon::prelude::*;
use thiserror::Error;

use crate::geom::{volume, Axis, Dims};
use crate::image::voxel::PoreMask;

/// Largest number of voxels the u32 indices of this module (and of percolation) can address.
pub const MAX_VOXELS: usize = u32::MAX as usize - 2;

/// A pore mask that cannot be analysed.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum MaskError {
    #[error("pore mask has {got} voxels but its dims {dims:?} need {expected}")]
    LengthMismatch {
        dims: Dims,
        expected: usize,
        got: usize,
    },
    #[error("image of {voxels} voxels is too large for pore-space analysis (limit {MAX_VOXELS})")]
    TooLarge { voxels: usize },
}

/// Checks that `mask.pore` matches `mask.dims` and fits the u32 indices used here.
pub fn check_mask(mask: &PoreMask) -> Result<(), MaskError> {
    let expected = mask
        .dims
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .ok_or(MaskError::TooLarge { voxels: usize::MAX })?;
    if expected != mask.pore.len() {
        return Err(MaskError::LengthMismatch {
            dims: mask.dims,
            expected,
            got: mask.pore.len(),
        });
    }
    if expected > MAX_VOXELS {
        return Err(MaskError::TooLarge { voxels: expected });
    }
    Ok(())
}

/// One face-connected pore component.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ComponentInfo {
    /// Number of voxels.
    pub voxels: usize,
    /// `touches[axis][0]`: has a voxel at index 0 along `axis`; `[1]`: at the last index.
    pub touches: [[bool; 2]; 3],
}

impl ComponentInfo {
    /// Touches the inlet face (index 0 along `axis`).
    pub fn touches_inlet(&self, axis: Axis) -> bool {
        self.touches[axis.index()][0]
    }
    /// Touches the outlet face (last index along `axis`).
    pub fn touches_outlet(&self, axis: Axis) -> bool {
        self.touches[axis.index()][1]
    }
    /// Connects inlet and outlet faces along `axis`.
    pub fn spans(&self, axis: Axis) -> bool {
        self.touches_inlet(axis) && self.touches_outlet(axis)
    }
}

/// Volume fractions (of all voxels of the image) of the pore space split by connectivity along
/// one flow axis. `connected + isolated + dead_end = porosity`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PorosityStats {
    pub axis: Axis,
    /// All pore voxels.
    pub porosity: f64,
    /// Components touching both the inlet and the outlet face (the percolating cluster).
    pub connected_porosity: f64,
    /// Components touching neither the inlet nor the outlet face.
    pub isolated_porosity: f64,
    /// Components touching exactly one of the inlet and outlet faces.
    pub dead_end_porosity: f64,
}

/// Runs `[start, end)` of one z slice and the number of runs in each of its rows.
type SliceRuns = (Vec<(u32, u32)>, Vec<u32>);

/// Run-length labelling of the pore voxels of one mask.
#[derive(Clone, Debug)]
pub struct RunLabels {
    dims: Dims,
    /// Runs `[start, end)` along x, row by row (row = j + ny k).
    runs: Vec<(u32, u32)>,
    /// `row_start[r]..row_start[r + 1]` are the runs of row r.
    row_start: Vec<u32>,
    /// Component index (0-based) of each run.
    run_component: Vec<u32>,
    components: Vec<ComponentInfo>,
}

impl RunLabels {
    /// Labels the face-connected components of the pore voxels of `mask`.
    pub fn new(mask: &PoreMask) -> Result<Self, MaskError> {
        check_mask(mask)?;
        let dims = mask.dims;
        let [nx, ny, nz] = dims;
        if volume(dims) == 0 {
            return Ok(RunLabels {
                dims,
                runs: Vec::new(),
                row_start: vec![0; ny * nz + 1],
                run_component: Vec::new(),
                components: Vec::new(),
            });
        }
        // Runs per z slice, in parallel.
        let per_slice: Vec<SliceRuns> = mask
            .pore
            .par_chunks(nx * ny)
            .map(|slice| {
                let mut runs = Vec::new();
                let mut counts = Vec::with_capacity(ny);
                for row in slice.chunks(nx) {
                    let before = runs.len();
                    let mut i = 0;
                    while i < nx {
                        if row[i] {
                            let s = i;
                            while i < nx && row[i] {
                                i += 1;
                            }
                            runs.push((s as u32, i as u32));
                        } else {
                            i += 1;
                        }
                    }
                    counts.push((runs.len() - before) as u32);
                }
                (runs, counts)
            })
            .collect();
        let total: usize = per_slice.iter().map(|s| s.0.len()).sum();
        let mut runs = Vec::with_capacity(total);
        let mut row_start = Vec::with_capacity(ny * nz + 1);
        row_start.push(0u32);
        for (r, counts) in per_slice {
            runs.extend_from_slice(&r);
            for c in counts {
                let last = *row_start.last().unwrap_or(&0);
                row_start.push(last + c);
            }
        }
        let mut parent: Vec<u32> = (0..total as u32).collect();

        // Unions inside slabs of z slices, in parallel on disjoint parts of `parent`.
        let slabs = (rayon::current_num_threads() * 4).clamp(1, nz);
        let bounds: Vec<usize> = (0..=slabs).map(|s| s * nz / slabs).collect();
        {
            let mut parts: Vec<(usize, usize, usize, &mut [u32])> = Vec::with_capacity(slabs);
            let mut rest: &mut [u32] = &mut parent;
            let mut consumed = 0usize;
            for s in 0..slabs {
                let (k0, k1) = (bounds[s], bounds[s + 1]);
                let end = row_start[k1 * ny] as usize;
                let (head, tail) = rest.split_at_mut(end - consumed);
                parts.push((k0, k1, consumed, head));
                rest = tail;
                consumed = end;
            }
            let runs = &runs;
            let row_start = &row_start;
            parts.into_par_iter().for_each(|(k0, k1, offset, part)| {
                let mut uf = UnionFind {
                    parent: part,
                    offset,
                };
                for k in k0..k1 {
                    for j in 0..ny {
                        let r = j + ny * k;
                        if j > 0 {
                            join_rows(&mut uf, runs, row_start, r, r - 1);
                        }
                        if k > k0 {
                            join_rows(&mut uf, runs, row_start, r, r - ny);
                        }
                    }
                }
            });
        }
        // Across slab boundaries.
        {
            let mut uf = UnionFind {
                parent: &mut parent,
                offset: 0,
            };
            for &k in &bounds[1..slabs] {
                for j in 0..ny {
                    let r = j + ny * k;
                    join_rows(&mut uf, &runs, &row_start, r, r - ny);
                }
            }
        }
        // Flatten: parent[x] <= x always, so one increasing pass resolves roots.
        let mut run_component = vec![0u32; total];
        let mut components: Vec<ComponentInfo> = Vec::new();
        for k in 0..nz {
            for j in 0..ny {
                let r = j + ny * k;
                for q in row_start[r] as usize..row_start[r + 1] as usize {
                    // parent[q] < q unless q is a root, and run_component[p] is already final.
                    let p = parent[q] as usize;
                    let c = if p == q {
                        components.push(ComponentInfo {
                            voxels: 0,
                            touches: [[false; 2]; 3],
                        });
                        (components.len() - 1) as u32
                    } else {
                        run_component[p]
                    };
                    run_component[q] = c;
                    let (s, e) = runs[q];
                    let info = &mut components[c as usize];
                    info.voxels += (e - s) as usize;
                    info.touches[0][0] |= s == 0;
                    info.touches[0][1] |= e as usize == nx;
                    info.touches[1][0] |= j == 0;
                    info.touches[1][1] |= j + 1 == ny;
                    info.touches[2][0] |= k == 0;
                    info.touches[2][1] |= k + 1 == nz;
                }
            }
        }
        Ok(RunLabels {
            dims,
            runs,
            row_start,
            run_component,
            components,
        })
    }

    pub fn dims(&self) -> Dims {
        self.dims
    }

    /// The components; component `c` has label `c + 1` in [`RunLabels::label_image`].
    pub fn components(&self) -> &[ComponentInfo] {
        &self.components
    }

    /// Index of the largest component (first one on ties), `None` without pore voxels.
    pub fn largest(&self) -> Option<usize> {
        let mut best: Option<usize> = None;
        for (c, info) in self.components.iter().enumerate() {
            if best.is_none_or(|b| info.voxels > self.components[b].voxels) {
                best = Some(c);
            }
        }
        best
    }

    /// Label image: 0 for solid, `c + 1` for the voxels of component `c`.
    pub fn label_image(&self) -> Vec<u32> {
        self.paint(0u32, |c| c + 1)
    }

    /// Mask of the voxels whose component satisfies `keep`.
    pub fn select(&self, keep: impl Fn(&ComponentInfo) -> bool) -> Vec<bool> {
        let keep: Vec<bool> = self.components.iter().map(keep).collect();
        self.paint(false, |c| keep[c as usize])
    }

    /// Porosity split along `axis`.
    pub fn stats(&self, axis: Axis) -> PorosityStats {
        let n = volume(self.dims).max(1) as f64;
        let (mut pore, mut conn, mut iso, mut dead) = (0usize, 0usize, 0usize, 0usize);
        for c in &self.components {
            pore += c.voxels;
            match (c.touches_inlet(axis), c.touches_outlet(axis)) {
                (true, true) => conn += c.voxels,
                (false, false) => iso += c.voxels,
                _ => dead += c.voxels,
            }
        }
        PorosityStats {
            axis,
            porosity: pore as f64 / n,
            connected_porosity: conn as f64 / n,
            isolated_porosity: iso as f64 / n,
            dead_end_porosity: dead as f64 / n,
        }
    }

    fn paint<T: Copy + Send + Sync>(
        &self,
        background: T,
        value: impl Fn(u32) -> T + Sync,
    ) -> Vec<T> {
        let nx = self.dims[0];
        let mut out = vec![background; volume(self.dims)];
        if nx == 0 {
            return out;
        }
        out.par_chunks_mut(nx).enumerate().for_each(|(r, row)| {
            for q in self.row_start[r] as usize..self.row_start[r + 1] as usize {
                let (s, e) = self.runs[q];
                let v = value(self.run_component[q]);
                row[s as usize..e as usize].iter_mut().for_each(|x| *x = v);
            }
        });
        out
    }
}

/// Labelled components of a mask: the label image and the per-component information.
#[derive(Clone, Debug)]
pub struct Components {
    pub dims: Dims,
    /// 0 for solid voxels, `c + 1` for the voxels of `components[c]`; x fastest.
    pub labels: Vec<u32>,
    pub components: Vec<ComponentInfo>,
}

/// Face-connected components of the pore voxels of `mask`, with a label image.
pub fn label_components(mask: &PoreMask) -> Result<Components, MaskError> {
    let rl = RunLabels::new(mask)?;
    Ok(Components {
        dims: rl.dims,
        labels: rl.label_image(),
        components: rl.components,
    })
}

/// The pore voxels connected (through pore faces) to both the inlet face (index 0 along `axis`)
/// and the outlet face (last index), as a mask of the same dims and voxel size. It is empty
/// (all false) when the pore space does not percolate along `axis`.
pub fn percolating_cluster(mask: &PoreMask, axis: Axis) -> Result<PoreMask, MaskError> {
    let rl = RunLabels::new(mask)?;
    Ok(PoreMask::new(
        mask.dims,
        mask.voxel_size,
        rl.select(|c| c.spans(axis)),
    ))
}

/// Total, connected, isolated and dead-end porosity of `mask` along `axis`.
pub fn porosity_stats(mask: &PoreMask, axis: Axis) -> Result<PorosityStats, MaskError> {
    Ok(RunLabels::new(mask)?.stats(axis))
}

struct UnionFind<'a> {
    parent: &'a mut [u32],
    offset: usize,
}

impl UnionFind<'_> {
    #[inline]
    fn find(&mut self, mut x: u32) -> u32 {
        loop {
            let p = self.parent[x as usize - self.offset];
            if p == x {
                return x;
            }
            let g = self.parent[p as usize - self.offset];
            self.parent[x as usize - self.offset] = g;
            x = g;
        }
    }

    #[inline]
    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra < rb {
            self.parent[rb as usize - self.offset] = ra;
        } else if rb < ra {
            self.parent[ra as usize - self.offset] = rb;
        }
    }
}

/// Joins the overlapping runs of rows `a` and `b` (merge of two sorted interval lists).
fn join_rows(uf: &mut UnionFind, runs: &[(u32, u32)], row_start: &[u32], a: usize, b: usize) {
    let (mut p, pe) = (row_start[a] as usize, row_start[a + 1] as usize);
    let (mut q, qe) = (row_start[b] as usize, row_start[b + 1] as usize);
    while p < pe && q < qe {
        let (s1, e1) = runs[p];
        let (s2, e2) = runs[q];
        if s1 < e2 && s2 < e1 {
            uf.union(p as u32, q as u32);
        }
        if e1 < e2 {
            p += 1;
        } else {
            q += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{linear, unlinear};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn flood(dims: Dims, pore: &[bool]) -> Vec<u32> {
        let mut lab = vec![0u32; pore.len()];
        let mut next = 0;
        for s in 0..pore.len() {
            if !pore[s] || lab[s] != 0 {
                continue;
            }
            next += 1;
            lab[s] = next;
            let mut stack = vec![s];
            while let Some(p) = stack.pop() {
                let [i, j, k] = unlinear(dims, p);
                let c = [i as i64, j as i64, k as i64];
                for t in 0..3 {
                    for d in [-1i64, 1] {
                        let mut q = c;
                        q[t] += d;
                        if q[t] < 0 || q[t] >= dims[t] as i64 {
                            continue;
                        }
                        let n = linear(dims, q[0] as usize, q[1] as usize, q[2] as usize);
                        if pore[n] && lab[n] == 0 {
                            lab[n] = next;
                            stack.push(n);
                        }
                    }
                }
            }
        }
        lab
    }

    #[test]
    fn matches_flood_fill() {
        for seed in 0..8u64 {
            for &(dims, p) in &[
                ([7usize, 5, 9], 0.5),
                ([13, 11, 17], 0.3),
                ([1, 9, 40], 0.6),
                ([20, 1, 1], 0.7),
            ] {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let pore: Vec<bool> = (0..volume(dims)).map(|_| rng.gen_bool(p)).collect();
                let mask = PoreMask::new(dims, 1.0, pore.clone());
                let comps = label_components(&mask).unwrap();
                let want = flood(dims, &pore);
                // Both number components by their first voxel in x-fastest order.
                assert_eq!(comps.labels, want, "dims {dims:?} seed {seed}");
                for (c, info) in comps.components.iter().enumerate() {
                    let l = c as u32 + 1;
                    let vox: Vec<usize> = (0..pore.len()).filter(|&n| want[n] == l).collect();
                    assert_eq!(info.voxels, vox.len());
                    for t in 0..3 {
                        let lo = vox.iter().any(|&n| unlinear(dims, n)[t] == 0);
                        let hi = vox.iter().any(|&n| unlinear(dims, n)[t] + 1 == dims[t]);
                        assert_eq!(info.touches[t], [lo, hi]);
                    }
                }
                for axis in Axis::ALL {
                    let s = porosity_stats(&mask, axis).unwrap();
                    let sum = s.connected_porosity + s.isolated_porosity + s.dead_end_porosity;
                    assert!((sum - s.porosity).abs() < 1e-12);
                    assert!((s.porosity - mask.porosity()).abs() < 1e-12);
                    let perc = percolating_cluster(&mask, axis).unwrap();
                    let frac = perc.porosity();
                    assert!((frac - s.connected_porosity).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn stats_of_a_simple_layout() {
        // 5x3x3: a straight x-channel at (j,k)=(1,1), an isolated voxel, a dead end on x.
        let dims = [5, 3, 3];
        let mut pore = vec![false; volume(dims)];
        for i in 0..5 {
            pore[linear(dims, i, 1, 1)] = true;
        }
        pore[linear(dims, 2, 0, 0)] = true; // touches y0 and z0 only: isolated along x
        pore[linear(dims, 0, 2, 2)] = true; // touches x inlet only: dead end along x
        let mask = PoreMask::new(dims, 1.0, pore);
        let s = porosity_stats(&mask, Axis::X).unwrap();
        assert_eq!(s.connected_porosity, 5.0 / 45.0);
        assert_eq!(s.isolated_porosity, 1.0 / 45.0);
        assert_eq!(s.dead_end_porosity, 1.0 / 45.0);
        let s = porosity_stats(&mask, Axis::Y).unwrap();
        assert_eq!(s.connected_porosity, 0.0);
        assert_eq!(s.isolated_porosity, 5.0 / 45.0);
        let rl = RunLabels::new(&mask).unwrap();
        assert_eq!(rl.components().len(), 3);
        assert_eq!(rl.largest(), Some(1));
    }

    #[test]
    fn bad_masks_are_errors() {
        let m = PoreMask {
            dims: [2, 2, 2],
            voxel_size: 1.0,
            pore: vec![true; 7],
            surface: None,
        };
        assert!(matches!(
            RunLabels::new(&m),
            Err(MaskError::LengthMismatch {
                expected: 8,
                got: 7,
                ..
            })
        ));
        let m = PoreMask::new([0, 3, 3], 1.0, vec![]);
        let rl = RunLabels::new(&m).unwrap();
        assert!(rl.components().is_empty());
        assert!(rl.label_image().is_empty());
    }
}
