//! The pore/solid interface as a closed triangle surface: marching cubes (see `marching`) on the
//! pore indicator (1 in pore voxels, 0 in solid), optionally smoothed by a Gaussian (see
//! `smooth`), cut at 1/2. Triangles are tagged inlet / outlet / side / wall by position.
//!
//! Positions are in voxel units with the origin at the image corner: voxel (i, j, k) is the cube
//! [i, i+1] × [j, j+1] × [k, k+1] and its centre, where the indicator is sampled, is at
//! (i + ½, j + ½, k + ½). Multiply by the voxel size for metres.
//!
//! Box faces stay planar: the sampled field is padded by one layer of points outside the box
//! whose value is min(v, 1 − v), v the value of the nearest voxel inside. A pore voxel (v > ½)
//! next to a face then crosses ½ exactly halfway to its pad point, on the face itself, and a
//! solid one (v ≤ ½) has no crossing; the pad is below ½ everywhere, so the surface closes
//! over the box faces where pore meets them. Normals point out of the pore space.

use std::collections::HashMap;

use crate::geom::{cross, dot, sub};
use crate::geom::{volume, Axis, Dims};
use crate::image::smooth::gaussian;
use crate::image::voxel::PoreMask;
use crate::mesh::grid_clearance::clear_crossings;
use crate::mesh::marching::{level_set, Field};
use crate::mesh::voxel_hex::{flowing_voxels, VoxelMeshError};
use crate::mesh::wall_surface::trilinear;

/// The level of the (smoothed) pore indicator that is the interface.
const ISO: f64 = 0.5;
/// A vertex within this distance (voxel units) of a box face lies on it.
const ON_FACE: f64 = 1e-9;

/// What a triangle of the pore-space boundary is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SurfaceTag {
    /// On the flow-axis min face of the box.
    Inlet,
    /// On the flow-axis max face.
    Outlet,
    /// On one of the four box faces parallel to the flow.
    Side,
    /// The pore/grain interface inside the box.
    Wall,
}

impl SurfaceTag {
    pub const ALL: [SurfaceTag; 4] = [
        SurfaceTag::Inlet,
        SurfaceTag::Outlet,
        SurfaceTag::Side,
        SurfaceTag::Wall,
    ];

    /// Patch / STL solid name: "inlet", "outlet", "sides", "grains" (the wall patch of the
    /// voxel route has the same name, so the case templates fit both meshes).
    pub fn name(self) -> &'static str {
        match self {
            SurfaceTag::Inlet => "inlet",
            SurfaceTag::Outlet => "outlet",
            SurfaceTag::Side => "sides",
            SurfaceTag::Wall => "grains",
        }
    }
}

/// How to extract the surface.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceOptions {
    /// Standard deviation of the Gaussian applied to the pore indicator, voxels; 0 cuts the
    /// binary image (a staircase surface with 45° chamfers). Default 1 (the smoothing gmsh 4.8
    /// was seen to mesh, ../shared/SOLVERS.md).
    pub smoothing_sigma: f64,
    /// Keep only the pore voxels face-connected to both the inlet and the outlet (the cells the
    /// voxel route meshes); otherwise every pore voxel. Default true.
    pub flowing_only: bool,
    /// Smallest distance of a vertex from a grid point along its grid edge, in edge lengths
    /// (see `grid_clearance`); 0 leaves the field as it is. Default 0.
    pub grid_clearance: f64,
    /// Shift the smoothed field by the constant that makes the surface enclose the pore volume
    /// of the image (its kept voxels) again; see [`volume_preserving_shift`]. The Gaussian
    /// alone moves a convex grain's surface inwards by about σ²/a (a its radius in voxels):
    /// on a simple-cubic cell (c = 0.125) at 16³ voxels the σ = 1 surface encloses 2.0 % more
    /// pore than the unsmoothed one, solid fraction 0.100 instead of the image's 0.117.
    /// Default false (the cut at ½ as it is).
    pub preserve_volume: bool,
}

impl Default for SurfaceOptions {
    fn default() -> Self {
        SurfaceOptions {
            smoothing_sigma: 1.0,
            flowing_only: true,
            grid_clearance: 0.0,
            preserve_volume: false,
        }
    }
}

/// Why no surface could be extracted.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SurfaceError {
    #[error("pore mask has {len} voxels but its dims {dims:?} need {need}")]
    BadMask { len: usize, dims: Dims, need: usize },
    #[error("smoothing sigma must be a finite number >= 0 voxels, got {0}")]
    BadSigma(f64),
    #[error("grid clearance must be a number in [0, 0.5) voxel edges, got {0}")]
    BadClearance(f64),
    #[error(transparent)]
    Flow(#[from] VoxelMeshError),
    #[error("the pore space has no boundary (no pore voxel, or no solid and no box face)")]
    Empty,
    #[error(
        "after smoothing with sigma = {sigma} voxels no pore surface is left on the {face} face; \
         use a smaller smoothing sigma"
    )]
    FaceClosed { face: &'static str, sigma: f64 },
}

/// The (smoothed) pore indicator as marching cubes saw it: the voxel-centre values plus the pad
/// layer beyond each box face (see the module notes), interpolated trilinearly. Its ½ level is
/// the surface, grain walls and box faces alike; along every grid edge marching cubes' vertices
/// lie on it exactly.
#[derive(Clone, Debug, PartialEq)]
pub struct IndicatorField {
    /// Values, x fastest, on dims + 2 points per axis; point (i, j, k) sits at (i − ½, j − ½, k − ½).
    pub values: Vec<f64>,
    pub dims: Dims,
}

impl IndicatorField {
    /// The interpolated indicator at `x` (voxel units, origin at the image corner).
    pub fn value(&self, x: [f64; 3]) -> f64 {
        trilinear(&self.values, self.dims, x.map(|c| c + 1.0))
    }

    /// Approximate signed distance to the ½ level, voxels, positive in the pore: the first-order
    /// (F − ½) / |∇F|, the gradient by central differences over ±¼ voxel, |∇F| held at least
    /// 0.05 per voxel (far from the surface the value only needs to be large).
    pub fn distance(&self, x: [f64; 3]) -> f64 {
        let h = 0.25;
        let g: [f64; 3] = std::array::from_fn(|d| {
            let mut a = x;
            let mut b = x;
            a[d] += h;
            b[d] -= h;
            (self.value(a) - self.value(b)) / (2.0 * h)
        });
        (self.value(x) - ISO) / dot(g, g).sqrt().max(0.05)
    }
}

/// A closed, oriented triangle surface of the pore space, in voxel units.
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    /// Vertex positions, voxel units, origin at the image corner.
    pub vertices: Vec<[f64; 3]>,
    /// Counter-clockwise seen from the solid side: normals point out of the pore space.
    pub triangles: Vec<[u32; 3]>,
    /// One per triangle.
    pub tags: Vec<SurfaceTag>,
    /// Image dims (the box is [0, dims]).
    pub dims: Dims,
    /// Voxel edge, m.
    pub voxel_size: f64,
    pub axis: Axis,
    /// Closed pieces of pore surface that touch no box face (pore pockets cut off by the
    /// smoothing), removed.
    pub dropped_shells: usize,
}

/// Topology and size of a surface, from [`Surface::check`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SurfaceCheck {
    pub vertices: usize,
    pub triangles: usize,
    /// Edges used by one triangle only (holes).
    pub boundary_edges: usize,
    /// Edges used by three or more triangles.
    pub non_manifold_edges: usize,
    /// Edges used by two triangles that traverse it the same way (inconsistent orientation).
    pub misoriented_edges: usize,
    /// Triangles with a repeated vertex or zero area.
    pub degenerate_triangles: usize,
    /// Edge-connected pieces.
    pub shells: usize,
    /// Enclosed volume by the divergence theorem, Σ a·(b × c) / 6, voxel units³.
    pub volume: f64,
    pub area: f64,
    /// Smallest triangle angle, degrees.
    pub min_angle_deg: f64,
}

impl SurfaceCheck {
    /// Every edge shared by exactly two triangles, traversed once each way.
    pub fn is_closed_manifold(&self) -> bool {
        self.boundary_edges == 0 && self.non_manifold_edges == 0 && self.misoriented_edges == 0
    }
}

impl Surface {
    /// The boundary of the pore space of `mask` for flow along `axis`.
    pub fn extract(
        mask: &PoreMask,
        axis: Axis,
        options: &SurfaceOptions,
    ) -> Result<Surface, SurfaceError> {
        Surface::extract_with_field(mask, axis, options).map(|(s, _)| s)
    }

    /// [`Surface::extract`], and the padded field it cut at ½ (the reference a cleaned or
    /// decimated surface is held to).
    pub fn extract_with_field(
        mask: &PoreMask,
        axis: Axis,
        options: &SurfaceOptions,
    ) -> Result<(Surface, IndicatorField), SurfaceError> {
        let dims = mask.dims;
        let need = volume(dims);
        if mask.pore.len() != need || need == 0 {
            return Err(SurfaceError::BadMask {
                len: mask.pore.len(),
                dims,
                need,
            });
        }
        let sigma = options.smoothing_sigma;
        if !(sigma.is_finite() && sigma >= 0.0) {
            return Err(SurfaceError::BadSigma(sigma));
        }
        let keep = if options.flowing_only {
            flowing_voxels(mask, axis)?
        } else {
            mask.pore.clone()
        };
        let indicator: Vec<f64> = keep.iter().map(|&p| if p { 1.0 } else { 0.0 }).collect();
        let clearance = options.grid_clearance;
        if !(0.0..0.5).contains(&clearance) {
            return Err(SurfaceError::BadClearance(clearance));
        }
        let mut smooth = gaussian(&indicator, dims, sigma);
        if options.preserve_volume && sigma > 0.0 {
            let target = keep.iter().filter(|&&p| p).count() as f64;
            let shift = volume_preserving_shift(&smooth, dims, target);
            smooth.iter_mut().for_each(|v| *v += shift);
        }
        if clearance > 0.0 {
            // Inside the box only: the pad below is built from these values, so the crossings
            // on the box faces stay exactly on them.
            clear_crossings(&mut smooth, dims, ISO, clearance);
        }
        let (padded, padded_dims) = padded_field(&smooth, dims);
        let soup = level_set(&padded_grid(&padded, padded_dims), ISO);
        if soup.triangles.is_empty() {
            return Err(SurfaceError::Empty);
        }
        let mut vertices = soup.vertices;
        square_box_edges(&mut vertices, dims);
        let mut s = Surface {
            tags: Vec::new(),
            vertices,
            triangles: soup.triangles,
            dims,
            voxel_size: mask.voxel_size,
            axis,
            dropped_shells: 0,
        };
        s.tags = s.triangles.iter().map(|t| s.tag_of(t)).collect();
        if options.flowing_only {
            s.drop_pockets();
        }
        for (tag, face) in [(SurfaceTag::Inlet, "inlet"), (SurfaceTag::Outlet, "outlet")] {
            if options.flowing_only && !s.tags.contains(&tag) {
                return Err(SurfaceError::FaceClosed { face, sigma });
            }
        }
        Ok((
            s,
            IndicatorField {
                values: padded,
                dims: padded_dims,
            },
        ))
    }

    /// Tag of a triangle from where its vertices lie.
    fn tag_of(&self, t: &[u32; 3]) -> SurfaceTag {
        let a = self.axis.index();
        let on = |d: usize, at: f64| {
            t.iter()
                .all(|&v| (self.vertices[v as usize][d] - at).abs() < ON_FACE)
        };
        if on(a, 0.0) {
            SurfaceTag::Inlet
        } else if on(a, self.dims[a] as f64) {
            SurfaceTag::Outlet
        } else if (0..3)
            .filter(|&d| d != a)
            .any(|d| on(d, 0.0) || on(d, self.dims[d] as f64))
        {
            SurfaceTag::Side
        } else {
            SurfaceTag::Wall
        }
    }

    /// Removes the shells that enclose pore (positive volume) but touch no box face.
    fn drop_pockets(&mut self) {
        let shell = shell_of_triangles(&self.triangles, self.vertices.len());
        let count = shell.iter().copied().max().map_or(0, |m| m + 1);
        let mut vol = vec![0.0; count];
        let mut boxed = vec![false; count];
        for (n, t) in self.triangles.iter().enumerate() {
            vol[shell[n]] += signed_volume(&self.vertices, t);
            boxed[shell[n]] |= self.tags[n] != SurfaceTag::Wall;
        }
        let drop: Vec<bool> = (0..count).map(|c| !boxed[c] && vol[c] > 0.0).collect();
        self.dropped_shells = drop.iter().filter(|&&d| d).count();
        if self.dropped_shells > 0 {
            let keep: Vec<bool> = shell.iter().map(|&c| !drop[c]).collect();
            *self = self.filtered(|n| keep[n]);
        }
    }

    /// The triangles for which `keep(index)` holds, with unused vertices removed.
    fn filtered(&self, keep: impl Fn(usize) -> bool) -> Surface {
        let mut new_id = vec![u32::MAX; self.vertices.len()];
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        let mut tags = Vec::new();
        for (n, t) in self.triangles.iter().enumerate() {
            if !keep(n) {
                continue;
            }
            let t = t.map(|v| {
                if new_id[v as usize] == u32::MAX {
                    new_id[v as usize] = vertices.len() as u32;
                    vertices.push(self.vertices[v as usize]);
                }
                new_id[v as usize]
            });
            triangles.push(t);
            tags.push(self.tags[n]);
        }
        Surface {
            vertices,
            triangles,
            tags,
            ..self.clone_header()
        }
    }

    fn clone_header(&self) -> Surface {
        Surface {
            vertices: Vec::new(),
            triangles: Vec::new(),
            tags: Vec::new(),
            dims: self.dims,
            voxel_size: self.voxel_size,
            axis: self.axis,
            dropped_shells: self.dropped_shells,
        }
    }

    /// The triangles with one of `tags` (e.g. the walls only, for LIGGGHTS). The result is open.
    pub fn select(&self, tags: &[SurfaceTag]) -> Surface {
        self.filtered(|n| tags.contains(&self.tags[n]))
    }

    /// Triangles per tag.
    pub fn tag_counts(&self) -> HashMap<SurfaceTag, usize> {
        let mut m = HashMap::new();
        for &t in &self.tags {
            *m.entry(t).or_insert(0) += 1;
        }
        m
    }

    /// Area of the triangles with tag `tag`, voxel units².
    pub fn area_of(&self, tag: SurfaceTag) -> f64 {
        self.triangles
            .iter()
            .zip(&self.tags)
            .filter(|(_, &g)| g == tag)
            .map(|(t, _)| triangle_area(&self.vertices, t))
            .sum()
    }

    /// Watertightness, manifoldness, orientation, size.
    pub fn check(&self) -> SurfaceCheck {
        // Undirected edge -> (uses a < b, uses b < a).
        let mut edges: HashMap<(u32, u32), (u32, u32)> = HashMap::new();
        let mut degenerate = 0;
        let mut volume = 0.0;
        let mut area = 0.0;
        let mut min_angle = 180.0f64;
        for t in &self.triangles {
            for m in 0..3 {
                let (a, b) = (t[m], t[(m + 1) % 3]);
                let e = edges.entry((a.min(b), a.max(b))).or_insert((0, 0));
                if a < b {
                    e.0 += 1;
                } else {
                    e.1 += 1;
                }
            }
            let ar = triangle_area(&self.vertices, t);
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || ar == 0.0 {
                degenerate += 1;
            } else {
                min_angle = min_angle.min(smallest_angle_deg(&self.vertices, t));
            }
            volume += signed_volume(&self.vertices, t);
            area += ar;
        }
        let mut check = SurfaceCheck {
            vertices: self.vertices.len(),
            triangles: self.triangles.len(),
            boundary_edges: 0,
            non_manifold_edges: 0,
            misoriented_edges: 0,
            degenerate_triangles: degenerate,
            shells: 0,
            volume,
            area,
            min_angle_deg: if self.triangles.is_empty() {
                0.0
            } else {
                min_angle
            },
        };
        for &(f, b) in edges.values() {
            match f + b {
                1 => check.boundary_edges += 1,
                2 if f != 1 => check.misoriented_edges += 1,
                2 => {}
                _ => check.non_manifold_edges += 1,
            }
        }
        let shell = shell_of_triangles(&self.triangles, self.vertices.len());
        check.shells = shell.iter().copied().max().map_or(0, |m| m + 1);
        check
    }
}

/// The field marching cubes cuts: `smooth` (voxel centres, `dims`) padded by one layer of
/// points outside the box holding min(v, 1 − v) of the nearest voxel inside (see the module
/// doc: box faces stay planar). Returns the values and their dims.
fn padded_field(smooth: &[f64], dims: Dims) -> (Vec<f64>, Dims) {
    let padded_dims = [dims[0] + 2, dims[1] + 2, dims[2] + 2];
    let mut padded = vec![0.0; volume(padded_dims)];
    for k in 0..padded_dims[2] {
        for j in 0..padded_dims[1] {
            for i in 0..padded_dims[0] {
                let p = [i, j, k];
                let q: [usize; 3] =
                    std::array::from_fn(|d| p[d].saturating_sub(1).min(dims[d] - 1));
                let v = smooth[q[0] + dims[0] * (q[1] + dims[1] * q[2])];
                let pad = (0..3).any(|d| p[d] == 0 || p[d] == dims[d] + 1);
                padded[i + padded_dims[0] * (j + padded_dims[1] * k)] =
                    if pad { v.min(2.0 * ISO - v) } else { v };
            }
        }
    }
    (padded, padded_dims)
}

/// The padded field on its grid: point (0, 0, 0) is the pad point half a voxel outside the
/// image corner, spacing one voxel.
fn padded_grid(values: &[f64], dims: Dims) -> Field<'_> {
    Field {
        dims,
        values,
        origin: [-0.5; 3],
        h: 1.0,
    }
}

/// The constant s for which the level ½ of `smooth + s` (padded as marching cubes sees it)
/// encloses `target` voxel volumes (box edges squared as in [`Surface::extract`]), found by
/// bisection on s in [−½, ½] (the enclosed volume rises with s); 0 when no shift in that range brackets the target. Voxel units.
///
/// Why: a Gaussian of σ voxels moves a surface of mean curvature H inwards along its normal
/// by about σ² H (the heat equation's curvature flow, time σ²/2, speed 2H); a convex grain
/// shrinks, a concave pore wall advances, and the pore volume drifts from the image's. One
/// constant restores the total volume; locally the σ² H offset of each wall remains.
pub fn volume_preserving_shift(smooth: &[f64], dims: Dims, target: f64) -> f64 {
    let enclosed = |s: f64| {
        let shifted: Vec<f64> = smooth.iter().map(|v| v + s).collect();
        let (padded, pd) = padded_field(&shifted, dims);
        let mut soup = level_set(&padded_grid(&padded, pd), ISO);
        square_box_edges(&mut soup.vertices, dims);
        soup.triangles
            .iter()
            .map(|t| signed_volume(&soup.vertices, t))
            .sum::<f64>()
            .abs()
    };
    let (mut lo, mut hi) = (-0.5, 0.5);
    if !(enclosed(lo) <= target && target <= enclosed(hi)) {
        return 0.0;
    }
    // At most 30 halvings (s to 1e-9); stop once the volume is within 1e-6 of the target.
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        let v = enclosed(mid);
        if (v - target).abs() <= 1e-6 * target {
            return mid;
        }
        if v < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Where pore runs along a box edge, marching cubes cuts the edge with a 45° strip between the
/// two faces (its cube holds one pore voxel centre and three pad points). The strip's vertex on
/// face `d` sits half a voxel from face `e`; moving it onto face `e` for `e > d` folds the strip
/// into face `e` and squares the edge (a box corner likewise goes to the face of highest axis).
fn square_box_edges(vertices: &mut [[f64; 3]], dims: Dims) {
    for v in vertices.iter_mut() {
        for d in 0..3 {
            let n = dims[d] as f64;
            if v[d] != 0.0 && v[d] != n {
                continue;
            }
            for e in d + 1..3 {
                let m = dims[e] as f64;
                if v[e] == 0.5 {
                    v[e] = 0.0;
                } else if v[e] == m - 0.5 {
                    v[e] = m;
                }
            }
        }
    }
}

/// Shell index (0..) of each triangle: triangles sharing a vertex are in the same shell.
fn shell_of_triangles(triangles: &[[u32; 3]], vertices: usize) -> Vec<usize> {
    let mut parent: Vec<usize> = (0..vertices).collect();
    fn root(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for t in triangles {
        let a = root(&mut parent, t[0] as usize);
        for &v in &t[1..] {
            let b = root(&mut parent, v as usize);
            parent[b] = a;
        }
    }
    let mut label = HashMap::new();
    triangles
        .iter()
        .map(|t| {
            let r = root(&mut parent, t[0] as usize);
            let next = label.len();
            *label.entry(r).or_insert(next)
        })
        .collect()
}

/// Unit normal of a triangle by the right-hand rule ([0, 0, 0] if degenerate).
pub fn triangle_normal(v: &[[f64; 3]], t: &[u32; 3]) -> [f64; 3] {
    let [a, b, c] = t.map(|n| v[n as usize]);
    let n = cross(sub(b, a), sub(c, a));
    let len = dot(n, n).sqrt();
    if len == 0.0 {
        [0.0; 3]
    } else {
        n.map(|x| x / len)
    }
}

fn triangle_area(v: &[[f64; 3]], t: &[u32; 3]) -> f64 {
    let [a, b, c] = t.map(|n| v[n as usize]);
    let n = cross(sub(b, a), sub(c, a));
    0.5 * dot(n, n).sqrt()
}

fn signed_volume(v: &[[f64; 3]], t: &[u32; 3]) -> f64 {
    let [a, b, c] = t.map(|n| v[n as usize]);
    dot(a, cross(b, c)) / 6.0
}

fn smallest_angle_deg(v: &[[f64; 3]], t: &[u32; 3]) -> f64 {
    let p = t.map(|n| v[n as usize]);
    (0..3)
        .map(|m| {
            let e1 = sub(p[(m + 1) % 3], p[m]);
            let e2 = sub(p[(m + 2) % 3], p[m]);
            let c = dot(e1, e2) / (dot(e1, e1) * dot(e2, e2)).sqrt();
            c.clamp(-1.0, 1.0).acos().to_degrees()
        })
        .fold(180.0, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::linear;
    use crate::image::synthetic::{random_sphere_pack, sphere_array, Lattice, RadiusDistribution};
    use std::f64::consts::PI;

    /// A pore ball of radius r voxels centred in an n³ image of solid.
    fn ball(n: usize, r: f64) -> PoreMask {
        let dims = [n, n, n];
        let c = n as f64 / 2.0;
        let mut pore = vec![false; volume(dims)];
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let d2 = [i, j, k]
                        .iter()
                        .map(|&x| (x as f64 + 0.5 - c).powi(2))
                        .sum::<f64>();
                    pore[linear(dims, i, j, k)] = d2 <= r * r;
                }
            }
        }
        PoreMask::new(dims, 1e-6, pore)
    }

    fn all_pores(sigma: f64) -> SurfaceOptions {
        SurfaceOptions {
            smoothing_sigma: sigma,
            flowing_only: false,
            ..SurfaceOptions::default()
        }
    }

    #[test]
    fn ball_volume_and_area() {
        let r = 10.0;
        let m = ball(28, r);
        let voxels = m.pore.iter().filter(|&&p| p).count() as f64;
        let exact_v = 4.0 / 3.0 * PI * r.powi(3);
        let exact_a = 4.0 * PI * r * r;
        // Binary image: the 1/2 level set runs through the voxel-face midpoints, so the volume
        // is the voxel count (within a fraction of a voxel layer) and the area carries the
        // staircase's excess.
        let s = Surface::extract(&m, Axis::X, &all_pores(0.0)).unwrap();
        let c = s.check();
        assert!(c.is_closed_manifold(), "{c:?}");
        assert_eq!((c.shells, c.degenerate_triangles), (1, 0));
        assert!(
            (c.volume / voxels - 1.0).abs() < 0.02,
            "{} {voxels}",
            c.volume
        );
        assert!((c.volume / exact_v - 1.0).abs() < 0.02, "{}", c.volume);
        assert!((c.area / exact_a - 1.0).abs() < 0.10, "{}", c.area);
        assert!(s.tags.iter().all(|&t| t == SurfaceTag::Wall));
        // σ = 1 voxel: a smooth sphere. The 1/2 level of a blurred ball sits about σ²/r inside
        // the ball (mean-curvature shrinkage), 3 % of the volume at r = 10.
        let s = Surface::extract(&m, Axis::X, &all_pores(1.0)).unwrap();
        let c = s.check();
        assert!(c.is_closed_manifold(), "{c:?}");
        let shrunk = r - 1.0 / r;
        assert!(
            (c.volume / (4.0 / 3.0 * PI * shrunk.powi(3)) - 1.0).abs() < 0.01,
            "{}",
            c.volume
        );
        assert!((c.volume / exact_v - 1.0).abs() < 0.04, "{}", c.volume);
        assert!((c.area / exact_a - 1.0).abs() < 0.03, "{}", c.area);
        // Normals point out of the pore: radially outwards.
        let centre = 14.0;
        for t in &s.triangles {
            let n = triangle_normal(&s.vertices, t);
            let p = s.vertices[t[0] as usize].map(|x| x - centre);
            assert!(dot(n, p) > 0.0);
        }
    }

    #[test]
    fn sc_cell_tags_and_planar_box_faces() {
        let sc = sphere_array(Lattice::SimpleCubic, 0.125, 24, 1, 1e-6).unwrap();
        for sigma in [0.0, 1.0] {
            let s = Surface::extract(
                &sc.mask,
                Axis::Y,
                &SurfaceOptions {
                    smoothing_sigma: sigma,
                    flowing_only: true,
                    ..SurfaceOptions::default()
                },
            )
            .unwrap();
            let c = s.check();
            assert!(c.is_closed_manifold(), "{c:?}");
            // The outer box and the sphere.
            assert_eq!(c.shells, 2);
            // The sphere does not reach the faces: each face is a full 24 × 24 square.
            let face = 24.0 * 24.0;
            assert!((s.area_of(SurfaceTag::Inlet) - face).abs() < 1e-9);
            assert!((s.area_of(SurfaceTag::Outlet) - face).abs() < 1e-9);
            assert!((s.area_of(SurfaceTag::Side) - 4.0 * face).abs() < 1e-9);
            for (t, g) in s.triangles.iter().zip(&s.tags) {
                let y = t.map(|v| s.vertices[v as usize][1]);
                match g {
                    SurfaceTag::Inlet => assert!(y.iter().all(|&y| y == 0.0)),
                    SurfaceTag::Outlet => assert!(y.iter().all(|&y| y == 24.0)),
                    SurfaceTag::Wall => {
                        let p = s.vertices[t[0] as usize].map(|x| x - 12.0);
                        let r = dot(p, p).sqrt();
                        assert!((r - sc.radius_voxels).abs() < 1.0, "{r}");
                    }
                    SurfaceTag::Side => {}
                }
            }
            let fluid = 24f64.powi(3) - 4.0 / 3.0 * PI * sc.radius_voxels.powi(3);
            assert!(
                (c.volume / fluid - 1.0).abs() < 0.01,
                "{} {fluid}",
                c.volume
            );
            let walls = s.select(&[SurfaceTag::Wall]);
            assert_eq!(walls.check().shells, 1);
            assert_eq!(walls.check().boundary_edges, 0);
            assert_eq!(walls.triangles.len(), s.tag_counts()[&SurfaceTag::Wall]);
        }
    }

    #[test]
    fn random_pack_is_watertight() {
        let pack = random_sphere_pack(
            [30, 30, 30],
            1e-6,
            0.3,
            RadiusDistribution::Uniform { min: 3.0, max: 5.0 },
            7,
        )
        .unwrap();
        let voxels = flowing_voxels(&pack.mask, Axis::Z)
            .unwrap()
            .iter()
            .filter(|&&p| p)
            .count() as f64;
        for sigma in [0.0, 1.0] {
            let s = Surface::extract(
                &pack.mask,
                Axis::Z,
                &SurfaceOptions {
                    smoothing_sigma: sigma,
                    flowing_only: true,
                    ..SurfaceOptions::default()
                },
            )
            .unwrap();
            let c = s.check();
            assert!(c.is_closed_manifold(), "sigma {sigma}: {c:?}");
            assert_eq!(c.degenerate_triangles, 0, "sigma {sigma}");
            if sigma == 0.0 {
                // The binary surface chamfers convex and concave voxel edges alike.
                assert!(
                    (c.volume / voxels - 1.0).abs() < 0.01,
                    "{} vs {voxels}",
                    c.volume
                );
            } else {
                // Blurring moves the interface of a sphere of radius r by about σ²/r towards its
                // centre (r = 3..5 voxels here): the pore grows, by at most the wall area times
                // σ²/r_min.
                let grown = c.volume - voxels;
                let bound = s.area_of(SurfaceTag::Wall) * sigma * sigma / 3.0;
                assert!(grown > 0.0 && grown < bound, "{grown} vs {bound}");
            }
            let walls = s.select(&[SurfaceTag::Wall]).check();
            assert!(walls.boundary_edges > 0);
        }
    }

    /// SC cell, c = 0.125, 16³ (3616 pore voxels): the σ = 1 surface encloses 2.0 % more than
    /// the unsmoothed one and 1.9 % more than the voxels (the sphere shrinks by about σ²/a);
    /// with the volume-preserving shift it encloses the voxels' volume (the gmsh route's
    /// settings: clearance 0.2).
    #[test]
    fn volume_preserving_shift_restores_the_pore_volume() {
        let sc = crate::image::synthetic::sphere_array(
            crate::image::synthetic::Lattice::SimpleCubic,
            0.125,
            16,
            1,
            1e-5,
        )
        .unwrap();
        let voxels = sc.mask.pore.iter().filter(|&&p| p).count() as f64;
        assert_eq!(voxels, 3616.0);
        let volume = |preserve_volume: bool| {
            let o = SurfaceOptions {
                grid_clearance: 0.2,
                preserve_volume,
                ..SurfaceOptions::default()
            };
            let s = Surface::extract(&sc.mask, Axis::X, &o).unwrap();
            let c = s.check();
            assert!(c.is_closed_manifold(), "{c:?}");
            c.volume
        };
        let plain = volume(false) / voxels - 1.0;
        let kept = volume(true) / voxels - 1.0;
        assert!(plain > 0.015, "{plain}");
        assert!(kept.abs() < 1e-3, "{kept}");
    }

    #[test]
    fn bad_input_has_exact_messages() {
        let m = ball(6, 2.0);
        let e = Surface::extract(&m, Axis::X, &SurfaceOptions::default()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "the pore space has no voxel on the inlet face (x = 0)"
        );
        let e = Surface::extract(
            &m,
            Axis::X,
            &SurfaceOptions {
                grid_clearance: 0.5,
                ..all_pores(1.0)
            },
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "grid clearance must be a number in [0, 0.5) voxel edges, got 0.5"
        );
        let e = Surface::extract(&m, Axis::X, &all_pores(-1.0)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "smoothing sigma must be a finite number >= 0 voxels, got -1"
        );
        let bad = PoreMask {
            dims: [2, 2, 2],
            voxel_size: 1.0,
            pore: vec![true; 3],
            surface: None,
        };
        let e = Surface::extract(&bad, Axis::X, &all_pores(0.0)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "pore mask has 3 voxels but its dims [2, 2, 2] need 8"
        );
        let solid = PoreMask::new([3, 3, 3], 1.0, vec![false; 27]);
        let e = Surface::extract(&solid, Axis::X, &all_pores(0.0)).unwrap_err();
        assert_eq!(e, SurfaceError::Empty);
        // A one-voxel tube through a 9³ solid: σ = 3 blurs it below 1/2 everywhere.
        let dims = [9, 9, 9];
        let pore = (0..729)
            .map(|n| {
                let p = crate::geom::unlinear(dims, n);
                p[1] == 4 && p[2] == 4
            })
            .collect();
        let tube = PoreMask::new(dims, 1.0, pore);
        let e = Surface::extract(
            &tube,
            Axis::X,
            &SurfaceOptions {
                smoothing_sigma: 3.0,
                flowing_only: true,
                ..SurfaceOptions::default()
            },
        )
        .unwrap_err();
        assert_eq!(e, SurfaceError::Empty);
    }
}
