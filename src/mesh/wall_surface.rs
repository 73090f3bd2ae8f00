//! The native DEM's wall as a triangle surface: the zero level set of the signed distance φ
//! (`image::distance::signed_solid_distance`, the field `native::dem::WallField` interpolates),
//! cut by marching cubes on the voxel-centre grid.
//!
//! Along every grid edge the trilinear interpolant the native DEM uses is linear, and marching
//! cubes places its vertices where that line crosses zero, so every vertex lies on the native
//! wall exactly; inside a cube the triangles are the chords of the (curved) trilinear surface.
//! This surface, not the voxel staircase, is what a LIGGGHTS wall must reproduce for the two
//! particle solvers to see the same grains.
//!
//! Positions are in voxel units with the origin at the image corner (voxel centre (i, j, k) at
//! (i + ½, j + ½, k + ½)). The field is padded by one layer of points beyond each box face:
//! - a closed face (a wall in the native DEM) gets −|φ| of the nearest inside point, so a pore
//!   voxel next to it (φ = ½) crosses zero exactly on the face and a solid one does not cross;
//! - an open face (inlet/outlet) gets φ of the nearest inside point, the native field's constant
//!   extension, so the walls run straight on for half a voxel beyond the face and end there in
//!   an open rim (the only boundary edges of the surface).
//!
//! Triangles are wound so that their right-hand normals point into the pore.

use crate::mesh::marching::{level_set, Field, TriangleSoup};

/// φ on the voxel centres plus the pad layer (see the module notes), interpolated trilinearly:
/// the field whose level sets marching cubes cuts. Inside the box, half a voxel or more from a
/// closed face, it is the native DEM's field (`WallField::distance_and_normal`); nearer a closed
/// face the native field stays at its last centre's value while this one falls to 0 on the face,
/// as the distance to that wall does (particle centres, a voxel or more from every wall, never
/// go there).
pub struct PaddedField {
    /// Values, x fastest, on dims + 2 points; point (i, j, k) sits at (i − ½, j − ½, k − ½).
    pub values: Vec<f64>,
    pub dims: [usize; 3],
}

impl PaddedField {
    /// φ in voxel units at voxel centres (x fastest); `closed[a]`: the faces normal to axis a
    /// are walls.
    pub fn new(phi: &[f64], dims: [usize; 3], closed: [bool; 3]) -> PaddedField {
        let pd = [dims[0] + 2, dims[1] + 2, dims[2] + 2];
        let mut values = vec![0.0; pd[0] * pd[1] * pd[2]];
        for k in 0..pd[2] {
            for j in 0..pd[1] {
                for i in 0..pd[0] {
                    let p = [i, j, k];
                    let q: [usize; 3] =
                        std::array::from_fn(|d| p[d].saturating_sub(1).min(dims[d] - 1));
                    let v = phi[q[0] + dims[0] * (q[1] + dims[1] * q[2])];
                    let beyond_closed =
                        (0..3).any(|d| closed[d] && (p[d] == 0 || p[d] == dims[d] + 1));
                    values[i + pd[0] * (j + pd[1] * k)] = if beyond_closed { -v.abs() } else { v };
                }
            }
        }
        PaddedField { values, dims: pd }
    }

    /// The interpolated value at `x` (voxel units, origin at the image corner).
    pub fn value(&self, x: [f64; 3]) -> f64 {
        trilinear(
            &self.values,
            self.dims,
            [x[0] + 1.0, x[1] + 1.0, x[2] + 1.0],
        )
    }

    /// The `value = level` surface, triangles wound so that their normals point into
    /// `value > level` (the pore).
    pub fn level_surface(&self, level: f64) -> TriangleSoup {
        let shifted: Vec<f64> = self.values.iter().map(|v| v - level).collect();
        let mut soup = level_set(
            &Field {
                dims: self.dims,
                values: &shifted,
                origin: [-0.5; 3],
                h: 1.0,
            },
            0.0,
        );
        // level_set's normals point out of value > level: turn them into the pore.
        for t in &mut soup.triangles {
            t.swap(1, 2);
        }
        soup
    }
}

/// Which triangles a particle can touch: those within `a_max` of a point where a particle
/// of radius `a_min` fits (φ ≥ a_min). Tested on voxel centres: a point with φ ≥ a_min lies within
/// √3/2 voxel of a centre whose φ is at least a_min − √3/2 (φ changes by at most one voxel per
/// voxel), so a centre with φ ≥ a_min − √3/2 within a_max + √3/2 of the triangle is looked for;
/// the test can keep a triangle no particle touches, never drop one it touches.
pub fn reachable(
    soup: &TriangleSoup,
    phi: &[f64],
    dims: [usize; 3],
    a_min: f64,
    a_max: f64,
) -> Vec<bool> {
    let slack = 0.5 * 3f64.sqrt();
    let need = a_min - slack;
    let reach = a_max + slack;
    soup.triangles
        .iter()
        .map(|t| {
            let p = t.map(|v| soup.vertices[v as usize]);
            let lo: [usize; 3] = std::array::from_fn(|d| {
                let m = p[0][d].min(p[1][d]).min(p[2][d]) - reach - 0.5;
                m.ceil().max(0.0) as usize
            });
            let hi: [usize; 3] = std::array::from_fn(|d| {
                let m = p[0][d].max(p[1][d]).max(p[2][d]) + reach - 0.5;
                (m.floor().max(-1.0) + 1.0).min(dims[d] as f64) as usize
            });
            for k in lo[2]..hi[2] {
                for j in lo[1]..hi[1] {
                    for i in lo[0]..hi[0] {
                        if phi[i + dims[0] * (j + dims[1] * k)] < need {
                            continue;
                        }
                        let c = [i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5];
                        let q = crate::mesh::deviation::closest_point(c, p[0], p[1], p[2]);
                        let d2: f64 = (0..3).map(|d| (c[d] - q[d]).powi(2)).sum();
                        if d2 <= reach * reach {
                            return true;
                        }
                    }
                }
            }
            false
        })
        .collect()
}

/// Trilinear interpolation of a voxel-centre field (voxel units; constant extension beyond the
/// outermost centres, as `native::dem::WallField::distance_and_normal`).
pub fn trilinear(values: &[f64], dims: [usize; 3], x: [f64; 3]) -> f64 {
    let mut i0 = [0usize; 3];
    let mut f = [0.0; 3];
    for d in 0..3 {
        let g = x[d] - 0.5;
        if dims[d] < 2 {
            continue;
        }
        let i = g.floor();
        if i < 0.0 {
            (i0[d], f[d]) = (0, 0.0);
        } else if i as usize >= dims[d] - 1 {
            (i0[d], f[d]) = (dims[d] - 2, 1.0);
        } else {
            (i0[d], f[d]) = (i as usize, g - i);
        }
    }
    let at = |a: usize, b: usize, c: usize| {
        let ii = (i0[0] + a).min(dims[0] - 1);
        let jj = (i0[1] + b).min(dims[1] - 1);
        let kk = (i0[2] + c).min(dims[2] - 1);
        values[ii + dims[0] * (jj + dims[1] * kk)]
    };
    let mut acc = 0.0;
    for c in 0..2 {
        for b in 0..2 {
            for a in 0..2 {
                let w = (if a == 1 { f[0] } else { 1.0 - f[0] })
                    * (if b == 1 { f[1] } else { 1.0 - f[1] })
                    * (if c == 1 { f[2] } else { 1.0 - f[2] });
                if w != 0.0 {
                    acc += w * at(a, b, c);
                }
            }
        }
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Axis;
    use crate::image::distance::{signed_solid_distance, Outside};
    use crate::image::voxel::PoreMask;
    use crate::mesh::decimate::{decimate, DecimateOptions};
    use crate::mesh::deviation::{field_deviation, offset_deviation};
    use crate::mesh::surface::{Surface, SurfaceTag};

    fn phi_of(mask: &PoreMask, closed: [bool; 3]) -> Vec<f64> {
        let faces = std::array::from_fn(|a| [closed[a]; 2]);
        signed_solid_distance(mask, Outside::Faces(faces))
            .unwrap()
            .into_iter()
            .map(f64::from)
            .collect()
    }

    fn check(soup: &TriangleSoup, dims: [usize; 3]) -> crate::mesh::surface::SurfaceCheck {
        Surface {
            vertices: soup.vertices.clone(),
            triangles: soup.triangles.clone(),
            tags: vec![SurfaceTag::Wall; soup.triangles.len()],
            dims,
            voxel_size: 1.0,
            axis: Axis::X,
            dropped_shells: 0,
        }
        .check()
    }

    /// A pore ball of radius 7 voxels in a 20³ solid: every vertex on the native wall (φ = 0 of
    /// the trilinear field), a closed manifold with normals into the pore (negative volume by
    /// the divergence theorem), and after decimation still closed, far fewer triangles, the
    /// volume within 1 % and the wall within the tolerance everywhere (sampled 5× finer than
    /// the decimation's own test).
    #[test]
    fn ball_wall_is_on_the_native_field_and_decimates_within_tolerance() {
        let n = 20;
        let dims = [n, n, n];
        let pore: Vec<bool> = (0..n * n * n)
            .map(|m| {
                let p = crate::geom::unlinear(dims, m);
                p.iter()
                    .map(|&x| (x as f64 + 0.5 - 10.0).powi(2))
                    .sum::<f64>()
                    <= 49.0
            })
            .collect();
        let mask = PoreMask::new(dims, 1.0, pore);
        let phi = phi_of(&mask, [false; 3]);
        let field = PaddedField::new(&phi, dims, [false; 3]);
        let f = |x: [f64; 3]| field.value(x);
        let soup = field.level_surface(0.0);
        // Vertices on grid edges (two coordinates on the centre grid, i + ½) are exact; the
        // centres of the fans that close loops of more than four crossings are not.
        for &v in &soup.vertices {
            let on_grid = v
                .iter()
                .filter(|&&x| (x - x.floor() - 0.5).abs() < 1e-12)
                .count();
            if on_grid >= 2 {
                assert!(f(v).abs() < 1e-12, "{v:?}: {}", f(v));
            } else {
                assert!(f(v).abs() < 0.1, "{v:?}: {}", f(v));
            }
        }
        let c0 = check(&soup, dims);
        assert!(c0.is_closed_manifold() && c0.shells == 1, "{c0:?}");
        assert!(c0.volume < 0.0, "{c0:?}");
        let opts = DecimateOptions {
            tolerance: 0.5,
            ..DecimateOptions::default()
        };
        let (dec, rep) = decimate(&soup, &f, &opts);
        let c1 = check(&dec, dims);
        assert!(c1.is_closed_manifold() && c1.shells == 1, "{c1:?}");
        assert_eq!(c1.degenerate_triangles, 0);
        assert!(c1.min_angle_deg >= opts.min_angle_deg - 1e-9, "{c1:?}");
        assert!(rep.triangles_after * 3 < rep.triangles_before, "{rep:?}");
        assert!((c1.volume / c0.volume - 1.0).abs() < 0.01, "{c1:?} {c0:?}");
        let dev = field_deviation(&dec, &f, 0.05);
        assert!(dev.max_abs <= 1.2 * opts.tolerance, "{dev:?}");
        // A particle of radius 2 voxels against the decimated wall sits where it sits against
        // the native field within 0.2 voxel on average and 0.6 at most.
        let points = field.level_surface(2.0).vertices;
        let off = offset_deviation(&dec, &points, 2.0);
        assert_eq!(off.unreached, 0);
        println!("{rep:?} {dev:?} {off:?}");
        assert!(off.mean.abs() < 0.2 && off.max_abs < 0.6, "{off:?}");
    }

    /// A square duct 4 × 4 voxels in cross-section, open along x, walls of solid on y and box
    /// faces on z: the flat walls decimate to a handful of triangles, the rims at the open ends
    /// (x = −½ and x = 20½, the native field's constant extension) are the only boundary
    /// edges and keep every vertex.
    #[test]
    fn duct_walls_decimate_flat_and_keep_their_open_rims() {
        let dims = [20, 6, 4];
        let pore: Vec<bool> = (0..20 * 6 * 4)
            .map(|m| {
                let p = crate::geom::unlinear(dims, m);
                (1..5).contains(&p[1])
            })
            .collect();
        let mask = PoreMask::new(dims, 1.0, pore);
        let closed = [false, true, true];
        let phi = phi_of(&mask, closed);
        let field = PaddedField::new(&phi, dims, closed);
        let f = |x: [f64; 3]| field.value(x);
        let soup = field.level_surface(0.0);
        let c0 = check(&soup, dims);
        assert_eq!((c0.non_manifold_edges, c0.misoriented_edges), (0, 0));
        let rim = |s: &TriangleSoup| {
            let mut xs: Vec<f64> = Vec::new();
            let mut edges = std::collections::HashMap::new();
            for t in &s.triangles {
                for m in 0..3 {
                    let (a, b) = (t[m], t[(m + 1) % 3]);
                    *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
                }
            }
            for ((a, b), c) in edges {
                if c == 1 {
                    xs.push(s.vertices[a as usize][0]);
                    xs.push(s.vertices[b as usize][0]);
                }
            }
            xs
        };
        let r0 = rim(&soup);
        assert!(r0.iter().all(|&x| x == -0.5 || x == 20.5), "{r0:?}");
        // A tenth of a voxel keeps the half-voxel chamfers where the walls meet.
        let opts = DecimateOptions {
            tolerance: 0.1,
            ..DecimateOptions::default()
        };
        let (dec, rep) = decimate(&soup, &f, &opts);
        let r1 = rim(&dec);
        assert_eq!(r1.len(), r0.len());
        // Walls at y = 1 and 5, z = 0 and 4 over x in [−½, 20½]; where a grain wall meets a box
        // face marching cubes cuts a half-voxel chamfer (within ½ voxel of both).
        for &v in &dec.vertices {
            let dy = (v[1] - 1.0).abs().min((v[1] - 5.0).abs());
            let dz = v[2].abs().min((v[2] - 4.0).abs());
            assert!(dy == 0.0 || dz == 0.0 || (dy <= 0.5 && dz <= 0.5), "{v:?}");
        }
        assert!(rep.triangles_after * 4 < rep.triangles_before, "{rep:?}");
        // Collapses within planes: the area stays.
        let (a0, a1) = (c0.area, check(&dec, dims).area);
        assert!((a1 / a0 - 1.0).abs() < 1e-9, "{a0} {a1}");
        // Four walls 4 voxels wide over 21, less the four corner chamfers (two half-voxel
        // strips replaced by their diagonal).
        let want = 4.0 * 4.0 * 21.0 - 4.0 * 21.0 * (1.0 - 0.5f64.sqrt());
        assert!((a0 - want).abs() < 1e-9, "{a0} vs {want}");
    }
}
