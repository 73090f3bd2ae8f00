//! The marching-cubes pore surface made fit for gmsh: its slivers removed by edge collapse.
//!
//! Marching cubes cuts a triangle wherever the ½ level passes near a grid point, so a surface
//! of a real rock carries needles and caps with angles down to hundredths of a degree (0.027°
//! on a 40³ Berea crop). gmsh 4.8's reparametrisation (`ClassifySurfaces` / `CreateGeometry`)
//! fails on them ("Wrong topology of boundary mesh for parametrization"). Half-edge collapses
//! ordered by the quadric error (`decimate::decimate_with`) remove them while
//! - every surviving vertex is a marching-cubes vertex (on the ½ level);
//! - every grain-wall triangle stays within `tolerance` voxels of the ½ level of the field
//!   marching cubes cut (`IndicatorField::distance`, sampled on the triangle);
//! - the box stays a box: a vertex on a set of box planes only collapses into a vertex on all of
//!   them (face vertices stay on their face, edge vertices on their edge, corners stay), so the
//!   inlet / outlet / side triangles stay planar and keep their tags, and no wall triangle may
//!   end up lying in a box plane;
//! - no edge grows beyond `max_edge` voxels (gmsh remeshes on this surface; long triangles would
//!   turn the 30° feature angle of `ClassifySurfaces` into spurious patch edges on curved walls);
//! - the manifold, orientation and normals are kept by the decimation's own tests (link
//!   condition, no flip, turn ≤ `max_turn_deg`), and a new triangle's smallest angle is at least
//!   `min_angle_deg` or no smaller than before the collapse.

use crate::geom::{norm, sub};
use crate::mesh::decimate::{decimate_with, min_angle_deg, samples, CollapseRules, DecimateOptions};
use crate::mesh::marching::TriangleSoup;
use crate::mesh::surface::{IndicatorField, Surface, SurfaceTag};

/// Limits of the cleaning, voxel units.
#[derive(Clone, Debug, PartialEq)]
pub struct CleanOptions {
    /// Largest distance of a grain-wall triangle from the ½ level, voxels. Default 0.1.
    pub tolerance: f64,
    /// Smallest angle of a new triangle (unless it improves on the old one), degrees. Default 20.
    pub min_angle_deg: f64,
    /// Longest edge a collapse may make, voxels. Default 1.5 (a marching-cubes edge is at most
    /// √2 voxels long).
    pub max_edge: f64,
    /// Largest turn of a triangle's normal in one collapse, degrees. Default 30.
    pub max_turn_deg: f64,
}

impl Default for CleanOptions {
    fn default() -> Self {
        CleanOptions {
            tolerance: 0.1,
            min_angle_deg: 20.0,
            max_edge: 1.5,
            max_turn_deg: 30.0,
        }
    }
}

/// What the cleaning did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CleanReport {
    pub triangles_before: usize,
    pub triangles_after: usize,
    pub collapses: usize,
    /// Smallest triangle angle before and after, degrees.
    pub min_angle_before_deg: f64,
    pub min_angle_after_deg: f64,
}

/// Distance (voxels) within which a vertex lies on a box plane (as `surface`'s tagging).
const ON_PLANE: f64 = 1e-9;

/// The box planes a point lies on: bit 2d for coordinate d = 0, bit 2d + 1 for d = dims[d].
fn planes_of(x: [f64; 3], dims: [usize; 3]) -> u8 {
    let mut m = 0;
    for d in 0..3 {
        if x[d].abs() < ON_PLANE {
            m |= 1 << (2 * d);
        }
        if (x[d] - dims[d] as f64).abs() < ON_PLANE {
            m |= 1 << (2 * d + 1);
        }
    }
    m
}

fn smallest_angle(s: &Surface) -> f64 {
    s.triangles
        .iter()
        .map(|t| min_angle_deg(t.map(|v| s.vertices[v as usize])))
        .fold(180.0, f64::min)
}

/// `surface` (from `Surface::extract_with_field`, with its `field`) with its slivers collapsed.
pub fn clean(
    surface: &Surface,
    field: &IndicatorField,
    options: &CleanOptions,
) -> (Surface, CleanReport) {
    let dims = surface.dims;
    let planes: Vec<u8> = surface
        .vertices
        .iter()
        .map(|&x| planes_of(x, dims))
        .collect();
    let may_collapse = |u: u32, v: u32| planes[u as usize] & !planes[v as usize] == 0;
    let keeps = |t: usize, p: [[f64; 3]; 3]| {
        let short = (0..3).all(|m| norm(sub(p[(m + 1) % 3], p[m])) <= options.max_edge);
        if !short {
            return false;
        }
        if surface.tags[t] != SurfaceTag::Wall {
            return true;
        }
        let common = p
            .iter()
            .fold(u8::MAX, |m, &x| m & planes_of(x, dims));
        common == 0
            && samples(p, 0.25, |x| {
                field.distance(x).abs() <= options.tolerance
            })
    };
    let rules = CollapseRules {
        may_collapse: &may_collapse,
        keeps: &keeps,
        angle_may_improve: true,
    };
    let decimate_options = DecimateOptions {
        tolerance: options.tolerance,
        sample_spacing: 0.25,
        min_angle_deg: options.min_angle_deg,
        max_turn_deg: options.max_turn_deg,
    };
    let soup = TriangleSoup {
        vertices: surface.vertices.clone(),
        triangles: surface.triangles.clone(),
    };
    let (out, rep, kept) = decimate_with(&soup, &decimate_options, &rules);
    let cleaned = Surface {
        vertices: out.vertices,
        triangles: out.triangles,
        tags: kept.iter().map(|&n| surface.tags[n]).collect(),
        dims,
        voxel_size: surface.voxel_size,
        axis: surface.axis,
        dropped_shells: surface.dropped_shells,
    };
    let report = CleanReport {
        triangles_before: rep.triangles_before,
        triangles_after: rep.triangles_after,
        collapses: rep.collapses,
        min_angle_before_deg: smallest_angle(surface),
        min_angle_after_deg: smallest_angle(&cleaned),
    };
    (cleaned, report)
}
