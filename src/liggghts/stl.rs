//! Pore walls for LIGGGHTS as an ASCII STL: the exact voxel boundary of the pore space (every
//! face between a pore voxel and a solid one, or a closed box face), two triangles per face,
//! in voxel units (the deck scales by the voxel size). This is the surface the native DEM's
//! signed distance places its walls on (the pore/solid interface at the voxel faces).
//!
//! LIGGGHTS' `fix mesh/surface` rules: triangles must not be degenerate (here all are right
//! isosceles with unit legs), and each triangle's normal should point into the fluid (here from
//! the solid voxel to the pore voxel). Coplanar neighbours are allowed.

use crate::image::voxel::PoreMask;
use std::fmt::Write;

/// Counts of what was written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SurfaceCounts {
    pub faces: usize,
    pub triangles: usize,
}

/// The STL text and its counts. `closed[a]`: the two box faces normal to axis a are walls where
/// a pore voxel touches them (the native `WallField::from_mask_closed` convention); open faces
/// (inlet/outlet) get no triangles.
pub fn voxel_surface_stl(
    mask: &PoreMask,
    closed: [bool; 3],
    name: &str,
) -> (String, SurfaceCounts) {
    let d = mask.dims;
    let mut out = String::new();
    let _ = writeln!(out, "solid {name}");
    let mut n = SurfaceCounts::default();
    let is_pore = |i: isize, j: isize, k: isize| -> Option<bool> {
        if i < 0 || j < 0 || k < 0 || i >= d[0] as isize || j >= d[1] as isize || k >= d[2] as isize
        {
            None
        } else {
            Some(mask.is_pore(i as usize, j as usize, k as usize))
        }
    };
    for k in 0..d[2] as isize {
        for j in 0..d[1] as isize {
            for i in 0..d[0] as isize {
                if !mask.is_pore(i as usize, j as usize, k as usize) {
                    continue;
                }
                for axis in 0..3 {
                    for side in [-1isize, 1] {
                        let mut q = [i, j, k];
                        q[axis] += side;
                        let wall = match is_pore(q[0], q[1], q[2]) {
                            Some(p) => !p,
                            None => closed[axis],
                        };
                        if wall {
                            face(&mut out, [i, j, k], axis, side);
                            n.faces += 1;
                            n.triangles += 2;
                        }
                    }
                }
            }
        }
    }
    let _ = writeln!(out, "endsolid {name}");
    (out, n)
}

/// The face of voxel `v` normal to `axis` on `side`, normal pointing into the voxel (the pore).
fn face(out: &mut String, v: [isize; 3], axis: usize, side: isize) {
    let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
    let mut base = [v[0] as f64, v[1] as f64, v[2] as f64];
    if side > 0 {
        base[axis] += 1.0;
    }
    let corner = |u: f64, w: f64| {
        let mut p = base;
        p[a1] += u;
        p[a2] += w;
        p
    };
    let mut normal = [0.0; 3];
    normal[axis] = -(side as f64);
    let (p00, p10, p11, p01) = (
        corner(0.0, 0.0),
        corner(1.0, 0.0),
        corner(1.0, 1.0),
        corner(0.0, 1.0),
    );
    // (a1, a2, axis) is right-handed: p00 → p10 → p11 winds about +axis.
    let tris = if side < 0 {
        [[p00, p10, p11], [p00, p11, p01]]
    } else {
        [[p00, p11, p10], [p00, p01, p11]]
    };
    for t in tris {
        let _ = writeln!(
            out,
            "facet normal {} {} {}\n outer loop",
            normal[0], normal[1], normal[2]
        );
        for p in t {
            let _ = writeln!(out, "  vertex {} {} {}", p[0], p[1], p[2]);
        }
        let _ = writeln!(out, " endloop\nendfacet");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    }

    /// A duct: 3×3 cross-section of pore inside solid, open along x. Faces: 4 sides × 3 × L.
    #[test]
    fn duct_walls_counted_and_wound_into_the_pore() {
        let dims = [4, 5, 5];
        let mut pore = vec![false; 100];
        for k in 1..4 {
            for j in 1..4 {
                for i in 0..4 {
                    pore[i + 4 * (j + 5 * k)] = true;
                }
            }
        }
        let mask = PoreMask {
            dims,
            voxel_size: 1e-6,
            pore,
        };
        let (stl, n) = voxel_surface_stl(&mask, [false, true, true], "walls");
        assert_eq!(n.faces, 4 * 3 * 4);
        assert_eq!(stl.matches("facet normal").count(), n.triangles);
        // every triangle's winding agrees with its stated normal
        let mut lines = stl.lines();
        while let Some(l) = lines.next() {
            if let Some(rest) = l.strip_prefix("facet normal ") {
                let nrm: Vec<f64> = rest.split(' ').map(|x| x.parse().unwrap()).collect();
                lines.next();
                let v: Vec<[f64; 3]> = (0..3)
                    .map(|_| {
                        let t: Vec<f64> = lines
                            .next()
                            .unwrap()
                            .trim()
                            .trim_start_matches("vertex ")
                            .split(' ')
                            .map(|x| x.parse().unwrap())
                            .collect();
                        [t[0], t[1], t[2]]
                    })
                    .collect();
                let e1 = [v[1][0] - v[0][0], v[1][1] - v[0][1], v[1][2] - v[0][2]];
                let e2 = [v[2][0] - v[0][0], v[2][1] - v[0][1], v[2][2] - v[0][2]];
                let c = cross(e1, e2);
                let dot = c[0] * nrm[0] + c[1] * nrm[1] + c[2] * nrm[2];
                assert!(dot > 0.0, "winding against normal {nrm:?}: {v:?}");
            }
        }
        // open along every axis: only the solid/pore faces
        let (_, open) = voxel_surface_stl(&mask, [false; 3], "walls");
        assert_eq!(open.faces, 4 * 3 * 4);
    }
}
