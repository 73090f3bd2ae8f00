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
use crate::mesh::decimate::{
    decimate_with, min_angle_deg, samples, CollapseRules, DecimateOptions,
};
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
        let common = p.iter().fold(u8::MAX, |m, &x| m & planes_of(x, dims));
        common == 0 && samples(p, 0.25, |x| field.distance(x).abs() <= options.tolerance)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Axis;
    use crate::image::synthetic::{random_sphere_pack, RadiusDistribution};
    use crate::mesh::surface::SurfaceOptions;

    /// A random pack of spheres (r = 3..5 voxels) in a 30³ box, flow along z: the cleaned
    /// surface is still closed, manifold and one shell; its smallest angle does not fall; the
    /// box faces keep their exact areas and planes, so the tags still follow from position;
    /// the enclosed volume moves by less than the wall area times the tolerance; every new
    /// wall triangle lies within 1.5× the tolerance of the ½ level (sampled 2.5× finer than the
    /// collapse test); the needles of the plain marching-cubes surface are gone.
    #[test]
    fn cleaned_pack_surface_stays_closed_on_its_level_and_keeps_the_box() {
        let pack = random_sphere_pack(
            [30, 30, 30],
            1e-6,
            0.3,
            RadiusDistribution::Uniform { min: 3.0, max: 5.0 },
            7,
        )
        .unwrap();
        let needles = Surface::extract(&pack.mask, Axis::Z, &SurfaceOptions::default())
            .unwrap()
            .check()
            .min_angle_deg;
        let cleared = SurfaceOptions {
            grid_clearance: 0.2,
            ..SurfaceOptions::default()
        };
        let (raw, field) = Surface::extract_with_field(&pack.mask, Axis::Z, &cleared).unwrap();
        let opts = CleanOptions::default();
        let (s, rep) = clean(&raw, &field, &opts);
        let (c0, c1) = (raw.check(), s.check());
        println!("{rep:?}\n{c0:?}\n{c1:?}");
        assert!(c1.is_closed_manifold(), "{c1:?}");
        assert_eq!((c1.shells, c1.degenerate_triangles), (c0.shells, 0));
        assert!(rep.collapses > 0 && rep.triangles_after < rep.triangles_before);
        assert_eq!(
            rep.triangles_before - rep.triangles_after,
            2 * rep.collapses
        );
        assert!(rep.min_angle_after_deg >= rep.min_angle_before_deg);
        // Marching cubes as it is makes needles; kept off the grid points it does not, and
        // the collapses remove a third or more of the triangles under 20°.
        assert!(needles < 0.1, "{needles}");
        assert!(c0.min_angle_deg > 10.0, "{c0:?}");
        let thin = |x: &Surface| {
            x.triangles
                .iter()
                .filter(|t| min_angle_deg(t.map(|v| x.vertices[v as usize])) < 20.0)
                .count()
        };
        assert!(3 * thin(&s) < 2 * thin(&raw), "{} {}", thin(&raw), thin(&s));
        let before: std::collections::HashSet<[[u64; 3]; 3]> = raw
            .triangles
            .iter()
            .map(|t| t.map(|v| raw.vertices[v as usize].map(f64::to_bits)))
            .collect();
        for tag in [SurfaceTag::Inlet, SurfaceTag::Outlet, SurfaceTag::Side] {
            let (a0, a1) = (raw.area_of(tag), s.area_of(tag));
            assert!((a1 - a0).abs() < 1e-9 * a0, "{tag:?}: {a0} -> {a1}");
        }
        let mut worst = 0.0f64;
        for (t, &g) in s.triangles.iter().zip(&s.tags) {
            let p = t.map(|v| s.vertices[v as usize]);
            let common = p.iter().fold(u8::MAX, |m, &x| m & planes_of(x, s.dims));
            if g == SurfaceTag::Wall {
                assert_eq!(common, 0, "a wall triangle in a box plane: {p:?}");
                // Marching cubes' own chords are not held to the tolerance, only new triangles.
                if !before.contains(&p.map(|x| x.map(f64::to_bits))) {
                    samples(p, 0.1, |x| {
                        worst = worst.max(field.distance(x).abs());
                        true
                    });
                }
            } else {
                assert_ne!(common, 0, "{g:?} triangle off its face: {p:?}");
            }
        }
        // Between the collapse test's samples (¼ voxel apart) the level can bend away a little.
        println!("new wall triangles within {worst} voxels of the level");
        assert!(worst <= 1.5 * opts.tolerance, "{worst}");
        let bound = s.area_of(SurfaceTag::Wall) * opts.tolerance;
        assert!(
            (c1.volume - c0.volume).abs() < bound,
            "{} {}",
            c0.volume,
            c1.volume
        );
    }
}
