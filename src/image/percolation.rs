//! Percolation diameter: the largest sphere that can travel through the sample along an axis.
//!
//! Definition. Let d(c) be the distance (voxel units) from pore voxel centre c to the nearest
//! solid voxel centre, where the four faces parallel to the flow axis carry a solid layer just
//! outside the image (the sample sits in a core holder) and the inlet/outlet faces are open. The
//! pore/solid interface lies half a voxel before a solid voxel centre, so a sphere centred at c
//! fits when its radius r <= d(c) − 0.5. A sphere of radius r travels along the axis when the
//! voxel centres where it fits form a path of 26-connected steps (face, edge or corner
//! neighbours) from the inlet face (index 0 along the axis) to the outlet face (last index).
//!
//! Why 26 neighbours: a sphere's centre moves continuously, and in a throat that is not aligned
//! with the grid the centres where it fits form a thin oblique tube that face steps cannot
//! follow; face connectivity then puts the threshold up to a voxel low. A diagonal step cuts the
//! corner between its two end centres by at most √3/2 voxel, and at a throat's waist (where the
//! distance is smallest along the path and largest across it) the distance at the step's middle
//! differs from its ends only to second order in the step. Measured on a Berea sub-volume
//! (`surface_percolation`): 26-connected centres converge to 2.5 % at three times the image
//! resolution, face-connected ones at about ten. The largest such r is r* = d* − 0.5 with
//! d* = max over paths of min over the path of d (a bottleneck, "max-min" path value), and the
//! percolation diameter is 2 r* = 2 (d* − 0.5).
//!
//! Algorithm (exact, one pass): pore voxels are bucket-sorted by d² (an integer) and switched on
//! by decreasing d²; each new voxel is joined by union-find with its switched-on face neighbours
//! and, on the inlet/outlet faces, with two virtual nodes. After each bucket the virtual nodes are
//! compared; the first bucket that joins them gives d*². This is the classical construction of a
//! maximum bottleneck path through a Kruskal-like sweep. Cost: O(N) for the sort plus
//! O(M α(M)) for the M voxels with d >= d*; memory 4 bytes per voxel (parent array) plus 4 bytes
//! per pore voxel (sorted order), besides the distance field.
//!
//! Accuracy: the result never exceeds the continuum value by more than the voxelisation of the
//! surface. Restricting sphere centres to voxel centres costs up to half a voxel diagonal of the
//! window in radius when the window centre falls between voxel centres: for the simple-cubic
//! lattice with spheres centred in the cells the window centre lies on a cell corner, half a
//! voxel off in both window directions, and the diameter comes out 1.5–2.2 voxels below
//! √2 L − 2a (tests: N = 20–40 voxels per cell); with the lattice shifted by half a voxel it is
//! within 0.7 voxel. Square ducts of odd side s give exactly s, of even side s − 1.
//!
//! One distance transform serves all three axes: the walls of an axis are planes, so the
//! distance to solid-or-wall is min(distance to solid, distance to the nearest wall plane), and
//! the wall term is added on the fly to an open-boundary squared distance field.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::geom::{unlinear, volume, Axis, Dims};
use crate::image::components::{check_mask, MaskError};
use crate::image::distance::{pore_squared_distance, Outside};
use crate::image::voxel::PoreMask;

/// The percolation diameter along one axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PercolationDiameter {
    pub axis: Axis,
    /// d*: bottleneck distance from the path to the nearest solid voxel centre, voxel units.
    pub bottleneck_distance_voxels: f64,
    /// 2 (d* − 0.5), voxel units.
    pub diameter_voxels: f64,
    /// 2 (d* − 0.5) × voxel size, m.
    pub diameter_m: f64,
}

/// Percolation diameter of `mask` along `axis` (computes its own distance transform); `None`
/// when no pore path joins the inlet and outlet faces.
pub fn percolation_diameter(
    mask: &PoreMask,
    axis: Axis,
) -> Result<Option<PercolationDiameter>, MaskError> {
    let sq = pore_squared_distance(mask, Outside::Open)?;
    percolation_diameter_from(mask, &sq, axis)
}

/// Percolation diameters along x, y, z, sharing one distance transform.
pub fn percolation_diameters(
    mask: &PoreMask,
) -> Result<[Option<PercolationDiameter>; 3], MaskError> {
    let sq = pore_squared_distance(mask, Outside::Open)?;
    Ok([
        percolation_diameter_from(mask, &sq, Axis::X)?,
        percolation_diameter_from(mask, &sq, Axis::Y)?,
        percolation_diameter_from(mask, &sq, Axis::Z)?,
    ])
}

/// Percolation diameter along `axis` from a precomputed squared pore distance field
/// `squared_distance` (voxel units², as from [`pore_squared_distance`] with any [`Outside`]: the
/// side walls of `axis` are added here). A field of the wrong length is a
/// [`MaskError::LengthMismatch`].
pub fn percolation_diameter_from(
    mask: &PoreMask,
    squared_distance: &[f32],
    axis: Axis,
) -> Result<Option<PercolationDiameter>, MaskError> {
    check_mask(mask)?;
    let dims = mask.dims;
    let n = volume(dims);
    if squared_distance.len() != n {
        return Err(MaskError::LengthMismatch {
            dims,
            expected: n,
            got: squared_distance.len(),
        });
    }
    if n == 0 {
        return Ok(None);
    }
    let a = axis.index();
    let pore = &mask.pore;
    let [nx, ny, nz] = dims;
    // Wall term of a row (j, k) and of a position i: squared distance to the nearest side wall.
    // (Saturating: a key above the bound below never occurs, as no voxel is farther than the
    // bound from its side walls; with at most MAX_VOXELS voxels the bound fits u32.)
    let wall_sq = |t: usize, c: usize| -> u32 {
        let w = (c + 1).min(dims[t] - c) as u64;
        (w * w).min(u32::MAX as u64 - 1) as u32
    };
    let row_wall = |j: usize, k: usize| -> u32 {
        let mut w = u32::MAX;
        if a != 1 {
            w = w.min(wall_sq(1, j));
        }
        if a != 2 {
            w = w.min(wall_sq(2, k));
        }
        w
    };
    // Keys never exceed the squared half-width between the side walls.
    let bound = (0..3)
        .filter(|&t| t != a)
        .map(|t| wall_sq(t, (dims[t] - 1) / 2))
        .min()
        .unwrap_or(0);
    let hsize = bound as usize + 1;
    let key_of = |p: usize, i: usize, row_w: u32| -> usize {
        let mut w = row_w;
        if a != 0 {
            w = w.min(wall_sq(0, i));
        }
        // Squared distances are exact integers in f32 (INFINITY when there is no solid).
        let sq = squared_distance[p];
        let s = if sq < w as f32 { sq.round() as u32 } else { w };
        s as usize
    };

    // Bucket sort of the pore voxels by d², decreasing: per-slab histograms, then each slab
    // writes its voxels, in index order, into its own ranges of each bucket.
    let slabs = (rayon::current_num_threads() * 4).clamp(1, nz);
    let slab_k: Vec<usize> = (0..=slabs).map(|s| s * nz / slabs).collect();
    let hists: Vec<Vec<u32>> = (0..slabs)
        .into_par_iter()
        .map(|s| {
            let mut h = vec![0u32; hsize];
            for k in slab_k[s]..slab_k[s + 1] {
                for j in 0..ny {
                    let rw = row_wall(j, k);
                    let base = nx * (j + ny * k);
                    for i in 0..nx {
                        if pore[base + i] {
                            h[key_of(base + i, i, rw)] += 1;
                        }
                    }
                }
            }
            h
        })
        .collect();
    let mut count = vec![0usize; hsize];
    let mut start = vec![0usize; hsize];
    let mut offsets = vec![vec![0usize; hsize]; slabs];
    let mut acc = 0usize;
    for kk in (0..hsize).rev() {
        start[kk] = acc;
        for s in 0..slabs {
            offsets[s][kk] = acc;
            acc += hists[s][kk] as usize;
            count[kk] += hists[s][kk] as usize;
        }
    }
    drop(hists);
    let total = acc;
    if total == 0 {
        return Ok(None);
    }
    let max_key = (0..hsize).rev().find(|&kk| count[kk] > 0).unwrap_or(0);
    let mut order = vec![0u32; total];
    {
        let out = SharedU32(order.as_mut_ptr());
        offsets
            .into_par_iter()
            .enumerate()
            .for_each(|(s, mut fill)| {
                for k in slab_k[s]..slab_k[s + 1] {
                    for j in 0..ny {
                        let rw = row_wall(j, k);
                        let base = nx * (j + ny * k);
                        for i in 0..nx {
                            if pore[base + i] {
                                let kk = key_of(base + i, i, rw);
                                // SAFETY: slab s owns slots offsets[s][kk]..+hists[s][kk] of every
                                // bucket, disjoint from all other slabs, and fills exactly them.
                                unsafe { *out.ptr().add(fill[kk]) = (base + i) as u32 };
                                fill[kk] += 1;
                            }
                        }
                    }
                }
            });
    }

    // Sweep.
    let mut sweep = Sweep::new(dims, axis);
    for kk in (0..=max_key).rev() {
        if count[kk] == 0 {
            continue;
        }
        for &p in &order[start[kk]..start[kk] + count[kk]] {
            sweep.switch_on(p as usize);
        }
        if sweep.joined() {
            let d = (kk as f64).sqrt();
            let diameter = 2.0 * (d - 0.5);
            return Ok(Some(PercolationDiameter {
                axis,
                bottleneck_distance_voxels: d,
                diameter_voxels: diameter,
                diameter_m: diameter * mask.voxel_size,
            }));
        }
    }
    Ok(None)
}

/// The bottleneck of a sweep with real keys: voxels `always_on` are switched on first, then the
/// voxels of `ranked` (linear index, key), in order of decreasing key, each joined with its
/// switched-on 26 neighbours and, on the inlet / outlet face of `axis`, with those faces; the
/// key at which inlet and outlet first join (`None`: they never do). `ranked` must be sorted by
/// decreasing key.
pub(crate) fn bottleneck_of_ranked(
    dims: Dims,
    axis: Axis,
    always_on: impl Iterator<Item = usize>,
    ranked: &[(usize, f32)],
) -> Option<f32> {
    let mut sweep = Sweep::new(dims, axis);
    for p in always_on {
        sweep.switch_on(p);
    }
    let mut at = 0;
    while at < ranked.len() {
        let key = ranked[at].1;
        while at < ranked.len() && ranked[at].1 == key {
            sweep.switch_on(ranked[at].0);
            at += 1;
        }
        if sweep.joined() {
            return Some(key);
        }
    }
    None
}

/// The union-find of a sweep: voxels switched on one by one, each joined with its switched-on
/// 26 neighbours (face, edge and corner) and, on the inlet / outlet face of the axis, with two
/// virtual nodes for those faces.
struct Sweep {
    dims: Dims,
    axis: usize,
    parent: Vec<u32>,
    inlet: u32,
    outlet: u32,
    /// Linear offset and step of each of the 26 neighbours.
    neighbours: Vec<(isize, [isize; 3])>,
}

impl Sweep {
    const OFF: u32 = u32::MAX;

    fn new(dims: Dims, axis: Axis) -> Sweep {
        let n = volume(dims);
        let (inlet, outlet) = (n as u32, n as u32 + 1);
        let mut parent = vec![Self::OFF; n + 2];
        parent[inlet as usize] = inlet;
        parent[outlet as usize] = outlet;
        let strides = [1isize, dims[0] as isize, (dims[0] * dims[1]) as isize];
        let neighbours = (0..27)
            .map(|m| [m % 3 - 1, (m / 3) % 3 - 1, m / 9 - 1])
            .filter(|o| *o != [0, 0, 0])
            .map(|o| (o[0] * strides[0] + o[1] * strides[1] + o[2] * strides[2], o))
            .collect();
        Sweep {
            dims,
            axis: axis.index(),
            parent,
            inlet,
            outlet,
            neighbours,
        }
    }

    fn switch_on(&mut self, pu: usize) {
        let (dims, a) = (self.dims, self.axis);
        let p = pu as u32;
        self.parent[pu] = p;
        let c = unlinear(dims, pu);
        for &(off, o) in &self.neighbours {
            if (0..3).all(|t| {
                let x = c[t] as isize + o[t];
                x >= 0 && x < dims[t] as isize
            }) {
                let q = (pu as isize + off) as usize;
                if self.parent[q] != Self::OFF {
                    union(&mut self.parent, p, q as u32);
                }
            }
        }
        if c[a] == 0 {
            union(&mut self.parent, p, self.inlet);
        }
        if c[a] + 1 == dims[a] {
            union(&mut self.parent, p, self.outlet);
        }
    }

    /// Inlet and outlet are joined.
    fn joined(&mut self) -> bool {
        find(&mut self.parent, self.inlet) == find(&mut self.parent, self.outlet)
    }
}

/// A raw pointer shared by tasks that write disjoint elements.
#[derive(Clone, Copy)]
struct SharedU32(*mut u32);
// SAFETY: used only where every task writes a disjoint set of indices.
unsafe impl Send for SharedU32 {}
unsafe impl Sync for SharedU32 {}

impl SharedU32 {
    /// Taking `self` makes closures capture the whole (Send) wrapper, not the raw field.
    fn ptr(self) -> *mut u32 {
        self.0
    }
}

#[inline]
fn find(parent: &mut [u32], mut x: u32) -> u32 {
    loop {
        let p = parent[x as usize];
        if p == x {
            return x;
        }
        let g = parent[p as usize];
        parent[x as usize] = g;
        x = g;
    }
}

#[inline]
fn union(parent: &mut [u32], a: u32, b: u32) {
    let ra = find(parent, a);
    let rb = find(parent, b);
    if ra != rb {
        // Virtual nodes (largest indices) stay roots: cheap final comparison.
        if ra < rb {
            parent[ra as usize] = rb;
        } else {
            parent[rb as usize] = ra;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{linear, unlinear};
    use crate::image::synthetic::{sphere_array, square_duct, Lattice};

    #[test]
    fn square_duct_gives_its_side() {
        for s in [1usize, 2, 3, 4, 5, 8, 11] {
            let m = square_duct(s, 12, 1e-6).unwrap();
            let p = percolation_diameter(&m, Axis::X).unwrap().unwrap();
            assert!(
                (p.diameter_voxels - s as f64).abs() <= 1.0,
                "s {s}: {}",
                p.diameter_voxels
            );
            if s % 2 == 1 {
                assert_eq!(p.diameter_voxels, s as f64);
            }
            assert!((p.diameter_m - p.diameter_voxels * 1e-6).abs() < 1e-15);
            // Across the duct walls nothing percolates.
            assert!(percolation_diameter(&m, Axis::Y).unwrap().is_none());
        }
    }

    #[test]
    fn simple_cubic_window() {
        for &(c, cell, cells) in &[
            (0.027, 20usize, 3usize),
            (0.125, 30, 2),
            (0.343, 40, 2),
            (0.343, 20, 3),
        ] {
            let arr = sphere_array(Lattice::SimpleCubic, c, cell, cells, 1e-6).unwrap();
            let a = arr.radius_voxels;
            let want = 2f64.sqrt() * cell as f64 - 2.0 * a;
            let all = percolation_diameters(&arr.mask).unwrap();
            for p in all {
                let p = p.unwrap();
                println!(
                    "SC c {c} N {cell} M {cells}: {} {:.3} (analytic {want:.3})",
                    p.axis, p.diameter_voxels
                );
                // Sphere centres restricted to voxel centres: the SC window centre (a cell corner)
                // is half a voxel off the voxel-centre grid in both window directions, costing
                // up to 2 x 0.71 voxel of diameter, plus ±0.5 from where the nearest solid voxel
                // centre lies under the sphere surface.
                assert!(
                    p.diameter_voxels >= want - 2.5 && p.diameter_voxels <= want + 1.0,
                    "{} vs {want}",
                    p.diameter_voxels
                );
            }
        }
    }

    /// The same SC lattice shifted by half a voxel, so that sphere centres and window centres
    /// fall on voxel centres: then only the sub-voxel position of the sphere surface remains.
    #[test]
    fn simple_cubic_window_on_the_grid() {
        for &(c, cell, cells) in &[(0.027, 20usize, 3usize), (0.125, 30, 2), (0.343, 40, 2)] {
            let l = cell as f64;
            let a = Lattice::SimpleCubic.radius_for(c) * l;
            let side = cell * cells;
            let dims = [side; 3];
            let pore: Vec<bool> = (0..volume(dims))
                .map(|n| {
                    let p = unlinear(dims, n);
                    let mut r2 = 0.0;
                    for pt in p {
                        // Voxel centre relative to the sphere centre at (cell/2 + 0.5) + m cell.
                        let mut dlt = (pt as f64 + 0.5 - (l / 2.0 + 0.5)) / l;
                        dlt -= dlt.round();
                        r2 += (dlt * l).powi(2);
                    }
                    r2 > a * a
                })
                .collect();
            let m = PoreMask::new(dims, 1.0, pore);
            let want = 2f64.sqrt() * l - 2.0 * a;
            let p = percolation_diameter(&m, Axis::X).unwrap().unwrap();
            println!(
                "SC on grid c {c} N {cell}: {:.3} (analytic {want:.3})",
                p.diameter_voxels
            );
            assert!((p.diameter_voxels - want).abs() <= 1.0);
        }
    }

    #[test]
    fn blocked_and_empty_give_none() {
        let dims = [6, 5, 5];
        let mut pore = vec![true; volume(dims)];
        for j in 0..5 {
            for k in 0..5 {
                pore[linear(dims, 3, j, k)] = false;
            }
        }
        let m = PoreMask::new(dims, 1.0, pore);
        assert!(percolation_diameter(&m, Axis::X).unwrap().is_none());
        assert!(percolation_diameter(&m, Axis::Y).unwrap().is_some());
        let m = PoreMask::new(dims, 1.0, vec![false; volume(dims)]);
        assert_eq!(percolation_diameters(&m).unwrap(), [None, None, None]);
        assert!(percolation_diameter_from(&m, &[0.0; 3], Axis::X).is_err());
    }

    #[test]
    fn open_box_is_limited_by_the_walls() {
        // All pore 9x7x7: along x the walls at y, z give d* = 4 (centre row), diameter 7.
        let m = PoreMask::new([9, 7, 7], 1.0, vec![true; 9 * 49]);
        let p = percolation_diameter(&m, Axis::X).unwrap().unwrap();
        assert_eq!(p.diameter_voxels, 7.0);
        let p = percolation_diameter(&m, Axis::Y).unwrap().unwrap();
        assert_eq!(p.diameter_voxels, 7.0);
    }
}
