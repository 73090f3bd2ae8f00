//! Pore walls for LIGGGHTS as an ASCII STL (LIGGGHTS 3.8.0 reads no binary STL), in voxel units
//! (the deck scales by the voxel size), two ways:
//! - [`surface_walls`] (the default): the native DEM's own wall, the zero level set of its
//!   signed distance φ (`mesh::wall_surface`), decimated by quadric half-edge collapses that keep
//!   it within a tolerance of φ = 0 (`mesh::decimate`), with the deviation measured;
//! - [`voxel_surface_stl`]: the voxel staircase (every face between a pore voxel and a solid
//!   one, or a closed box face), coplanar faces merged.
//!
//! LIGGGHTS' `fix mesh/surface` rules (its documentation, "Quality checks"): no duplicate or
//! overlapping coplanar elements, no angle below the `curvature` (default 0.256°; the surface
//! route keeps every angle ≥ 10°), nodes inside the box, and each triangle's normal pointing into
//! the fluid (here from the solid to the pore).

use crate::image::distance::{signed_solid_distance, Outside};
use crate::image::voxel::PoreMask;
use crate::mesh::decimate::{decimate, min_angle_deg, DecimateOptions};
use crate::mesh::deviation::{field_deviation, offset_deviation, Deviation};
use crate::mesh::marching::TriangleSoup;
use crate::mesh::wall_surface::{reachable, PaddedField};
use std::fmt::Write;
use std::time::Instant;

/// The wall mesh handed to LIGGGHTS and how close it is to the native DEM's wall (all lengths
/// in voxels).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct WallReport {
    /// "surface" or "voxel".
    pub kind: &'static str,
    pub triangles: usize,
    /// Marching-cubes triangles before decimation (surface route).
    pub triangles_undecimated: Option<usize>,
    /// Triangles after decimation, before those no particle can touch were dropped (surface
    /// route).
    pub triangles_decimated: Option<usize>,
    /// Decimation tolerance on |φ|, voxels (surface route).
    pub tolerance: Option<f64>,
    /// Smallest triangle angle, degrees.
    pub min_angle_deg: f64,
    /// φ (native signed distance, voxels) sampled over the triangles every 0.1 voxel: how far the
    /// mesh is from the native wall φ = 0.
    pub wall_deviation: Deviation,
    /// Particle radius of `contact_deviation`, voxels (the smallest in the run).
    pub contact_radius: f64,
    /// At points where a particle of that radius just touches the native wall (φ = a): the
    /// distance to the mesh minus a (negative: the particle would sit deeper against the mesh).
    pub contact_deviation: Deviation,
    /// Time to build and measure the mesh, s.
    pub seconds: f64,
}

/// φ of the native DEM's walls (`native::dem::WallField`'s own call), in voxels.
fn native_phi(mask: &PoreMask, closed: [bool; 3]) -> Vec<f64> {
    let faces = std::array::from_fn(|a| [closed[a]; 2]);
    signed_solid_distance(mask, Outside::Faces(faces))
        .expect("the mask was validated when the pore space was built")
        .into_iter()
        .map(f64::from)
        .collect()
}

fn measure(
    soup: &TriangleSoup,
    field: &PaddedField,
    dims: [usize; 3],
    radius: f64,
    report: &mut WallReport,
) {
    let f = |x: [f64; 3]| field.value(x);
    report.wall_deviation = field_deviation(soup, &f, 0.1);
    let ext: [f64; 3] = std::array::from_fn(|d| dims[d] as f64);
    // touching points inside the sample only (the open rims end half a voxel beyond it)
    let points: Vec<[f64; 3]> = field
        .level_surface(radius)
        .vertices
        .into_iter()
        .filter(|p| (0..3).all(|d| p[d] >= 0.0 && p[d] <= ext[d]))
        .collect();
    report.contact_radius = radius;
    report.contact_deviation = offset_deviation(soup, &points, radius);
    report.min_angle_deg = soup
        .triangles
        .iter()
        .map(|t| min_angle_deg(t.map(|v| soup.vertices[v as usize])))
        .fold(180.0, f64::min);
}

fn soup_stl(soup: &TriangleSoup, name: &str) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "solid {name}");
    for t in &soup.triangles {
        let [a, b, c] = t.map(|v| soup.vertices[v as usize]);
        let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let _ = writeln!(
            out,
            "facet normal {} {} {}\n outer loop",
            n[0] / l,
            n[1] / l,
            n[2] / l
        );
        for p in [a, b, c] {
            let _ = writeln!(out, "  vertex {} {} {}", p[0], p[1], p[2]);
        }
        let _ = writeln!(out, " endloop\nendfacet");
    }
    let _ = writeln!(out, "endsolid {name}");
    out
}

/// The native DEM's wall for `mask` (box faces closed per `closed`), decimated to within
/// `tolerance` voxels of φ = 0, without the triangles no particle of radius `radius` ..
/// `radius_max` voxels can touch, as STL text, with its deviation from the native wall measured
/// for particles of radius `radius`.
pub fn surface_walls(
    mask: &PoreMask,
    closed: [bool; 3],
    tolerance: f64,
    (radius, radius_max): (f64, f64),
    name: &str,
) -> (String, WallReport) {
    let start = Instant::now();
    let dims = mask.dims;
    let phi = native_phi(mask, closed);
    let field = PaddedField::new(&phi, dims, closed);
    let soup = field.level_surface(0.0);
    let f = |x: [f64; 3]| field.value(x);
    let opts = DecimateOptions {
        tolerance,
        ..DecimateOptions::default()
    };
    let (mut dec, rep) = decimate(&soup, &f, &opts);
    let keep = reachable(&dec, &phi, dims, radius, radius_max);
    let mut kept = keep.iter();
    dec.triangles
        .retain(|_| *kept.next().expect("one flag per triangle"));
    let mut report = WallReport {
        kind: "surface",
        triangles: dec.triangles.len(),
        triangles_undecimated: Some(rep.triangles_before),
        triangles_decimated: Some(rep.triangles_after),
        tolerance: Some(tolerance),
        ..WallReport::default()
    };
    measure(&dec, &field, dims, radius, &mut report);
    report.seconds = start.elapsed().as_secs_f64();
    (soup_stl(&dec, name), report)
}

/// The voxel staircase STL with the same measurements as [`surface_walls`].
pub fn voxel_walls(
    mask: &PoreMask,
    closed: [bool; 3],
    radius: f64,
    name: &str,
) -> (String, WallReport) {
    let start = Instant::now();
    let (stl, counts) = voxel_surface_stl(mask, closed, name);
    let mut soup = TriangleSoup::default();
    let v: Vec<[f64; 3]> = stl
        .lines()
        .filter_map(|l| l.trim().strip_prefix("vertex "))
        .map(|r| {
            let t: Vec<f64> = r
                .split(' ')
                .map(|x| x.parse().expect("written above"))
                .collect();
            [t[0], t[1], t[2]]
        })
        .collect();
    for (n, c) in v.chunks(3).enumerate() {
        soup.vertices.extend_from_slice(c);
        let b = 3 * n as u32;
        soup.triangles.push([b, b + 1, b + 2]);
    }
    let mut report = WallReport {
        kind: "voxel",
        triangles: counts.triangles,
        ..WallReport::default()
    };
    if counts.triangles > 0 {
        let field = PaddedField::new(&native_phi(mask, closed), mask.dims, closed);
        measure(&soup, &field, mask.dims, radius, &mut report);
    }
    report.seconds = start.elapsed().as_secs_f64();
    (stl, report)
}

/// Counts of what was written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SurfaceCounts {
    pub faces: usize,
    pub triangles: usize,
}

/// One wall face of the voxel boundary: the face of voxel `v` normal to `axis` on `side`.
type Face = ([usize; 3], usize, isize);

fn wall_faces(mask: &PoreMask, closed: [bool; 3]) -> Vec<Face> {
    let d = mask.dims;
    let mut faces = Vec::new();
    for k in 0..d[2] {
        for j in 0..d[1] {
            for i in 0..d[0] {
                if !mask.is_pore(i, j, k) {
                    continue;
                }
                for axis in 0..3 {
                    for side in [-1isize, 1] {
                        let mut q = [i as isize, j as isize, k as isize];
                        q[axis] += side;
                        let inside = (0..3).all(|a| q[a] >= 0 && q[a] < d[a] as isize);
                        let wall = if inside {
                            !mask.is_pore(q[0] as usize, q[1] as usize, q[2] as usize)
                        } else {
                            closed[axis]
                        };
                        if wall {
                            faces.push(([i, j, k], axis, side));
                        }
                    }
                }
            }
        }
    }
    faces
}

/// A rectangle of merged coplanar faces: plane (axis, side, coordinate of the plane in voxel
/// units), lower corner and size along (axis+1, axis+2).
#[derive(Clone, Copy, Debug)]
struct Rect {
    axis: usize,
    side: isize,
    plane: usize,
    lo: [usize; 2],
    size: [usize; 2],
}

/// Greedy merge of the faces of each plane into maximal rectangles (rows first).
fn merge(faces: &[Face], dims: [usize; 3]) -> Vec<Rect> {
    use std::collections::BTreeMap;
    let mut planes: BTreeMap<(usize, isize, usize), Vec<[usize; 2]>> = BTreeMap::new();
    for &(v, axis, side) in faces {
        let plane = if side > 0 { v[axis] + 1 } else { v[axis] };
        let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
        planes
            .entry((axis, side, plane))
            .or_default()
            .push([v[a1], v[a2]]);
    }
    let mut rects = Vec::new();
    for ((axis, side, plane), cells) in planes {
        let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
        let (n1, n2) = (dims[a1], dims[a2]);
        let mut on = vec![false; n1 * n2];
        for c in &cells {
            on[c[0] + n1 * c[1]] = true;
        }
        for b in 0..n2 {
            for a in 0..n1 {
                if !on[a + n1 * b] {
                    continue;
                }
                let mut w = 1;
                while a + w < n1 && on[a + w + n1 * b] {
                    w += 1;
                }
                let mut h = 1;
                'grow: while b + h < n2 {
                    for x in a..a + w {
                        if !on[x + n1 * (b + h)] {
                            break 'grow;
                        }
                    }
                    h += 1;
                }
                for y in b..b + h {
                    for x in a..a + w {
                        on[x + n1 * y] = false;
                    }
                }
                rects.push(Rect {
                    axis,
                    side,
                    plane,
                    lo: [a, b],
                    size: [w, h],
                });
            }
        }
    }
    rects
}

fn corner(r: &Rect, u: usize, w: usize) -> [usize; 3] {
    let mut p = [0; 3];
    p[r.axis] = r.plane;
    p[(r.axis + 1) % 3] = u;
    p[(r.axis + 2) % 3] = w;
    p
}

/// The STL text and its counts. `closed[a]`: the two box faces normal to axis a are walls where
/// a pore voxel touches them (the native `WallField::from_mask_closed` convention); open faces
/// (inlet/outlet) get no triangles.
///
/// Coplanar faces are merged into maximal rectangles (LIGGGHTS' mesh costs time per triangle
/// at every step), and each rectangle is triangulated as a fan over every mesh vertex on its
/// boundary, so that neighbouring triangles always share whole edges (no T-junctions, which
/// LIGGGHTS would treat as open edges and count a contact twice).
pub fn voxel_surface_stl(
    mask: &PoreMask,
    closed: [bool; 3],
    name: &str,
) -> (String, SurfaceCounts) {
    use std::collections::HashSet;
    let faces = wall_faces(mask, closed);
    let rects = merge(&faces, mask.dims);
    let mut vertices: HashSet<[usize; 3]> = HashSet::new();
    for r in &rects {
        let (u0, w0) = (r.lo[0], r.lo[1]);
        let (u1, w1) = (u0 + r.size[0], w0 + r.size[1]);
        for p in [
            corner(r, u0, w0),
            corner(r, u1, w0),
            corner(r, u1, w1),
            corner(r, u0, w1),
        ] {
            vertices.insert(p);
        }
    }
    let mut out = String::new();
    let _ = writeln!(out, "solid {name}");
    let mut n = SurfaceCounts {
        faces: faces.len(),
        triangles: 0,
    };
    for r in &rects {
        let (u0, w0) = (r.lo[0], r.lo[1]);
        let (u1, w1) = (u0 + r.size[0], w0 + r.size[1]);
        // boundary walked counter-clockwise about +axis: (u0,w0) → (u1,w0) → (u1,w1) → (u0,w1)
        let mut ring: Vec<[usize; 3]> = Vec::new();
        for u in u0..u1 {
            ring.push(corner(r, u, w0));
        }
        for w in w0..w1 {
            ring.push(corner(r, u1, w));
        }
        for u in (u0 + 1..=u1).rev() {
            ring.push(corner(r, u, w1));
        }
        for w in (w0 + 1..=w1).rev() {
            ring.push(corner(r, u0, w));
        }
        ring.retain(|p| vertices.contains(p));
        let f = |p: [usize; 3]| [p[0] as f64, p[1] as f64, p[2] as f64];
        let mut emit = |a: [f64; 3], b: [f64; 3], c: [f64; 3]| {
            let tri = if r.side < 0 { [a, b, c] } else { [a, c, b] };
            triangle(&mut out, r.axis, r.side, tri);
            n.triangles += 1;
        };
        if ring.len() == 4 {
            emit(f(ring[0]), f(ring[1]), f(ring[2]));
            emit(f(ring[0]), f(ring[2]), f(ring[3]));
        } else {
            // vertices of neighbours on the boundary: fan from the centre over all of them
            let mut centre = [0.0; 3];
            centre[r.axis] = r.plane as f64;
            centre[(r.axis + 1) % 3] = u0 as f64 + 0.5 * r.size[0] as f64;
            centre[(r.axis + 2) % 3] = w0 as f64 + 0.5 * r.size[1] as f64;
            for i in 0..ring.len() {
                emit(centre, f(ring[i]), f(ring[(i + 1) % ring.len()]));
            }
        }
    }
    let _ = writeln!(out, "endsolid {name}");
    (out, n)
}

/// One facet; the normal points into the pore (−side along `axis`).
fn triangle(out: &mut String, axis: usize, side: isize, t: [[f64; 3]; 3]) {
    let mut normal = [0.0; 3];
    normal[axis] = -(side as f64);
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

    fn parse(stl: &str) -> Vec<[[f64; 3]; 3]> {
        let v: Vec<[f64; 3]> = stl
            .lines()
            .filter_map(|l| l.trim().strip_prefix("vertex "))
            .map(|r| {
                let t: Vec<f64> = r.split(' ').map(|x| x.parse().unwrap()).collect();
                [t[0], t[1], t[2]]
            })
            .collect();
        v.chunks(3).map(|c| [c[0], c[1], c[2]]).collect()
    }

    fn area(t: &[[f64; 3]; 3]) -> f64 {
        let e1 = [t[1][0] - t[0][0], t[1][1] - t[0][1], t[1][2] - t[0][2]];
        let e2 = [t[2][0] - t[0][0], t[2][1] - t[0][1], t[2][2] - t[0][2]];
        let c = cross(e1, e2);
        0.5 * (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
    }

    /// An enclosed pore of 4 voxels (an L plus one on top): merged, conforming and watertight:
    /// every edge is shared by exactly two triangles, and the area is the face count.
    #[test]
    fn merged_surface_is_watertight_without_t_junctions() {
        let dims = [5, 5, 5];
        let mut pore = vec![false; 125];
        for (i, j, k) in [(1, 1, 1), (2, 1, 1), (3, 1, 1), (1, 2, 1), (1, 1, 2)] {
            pore[i + 5 * (j + 5 * k)] = true;
        }
        let mask = PoreMask::new(dims, 1.0, pore);
        let (stl, n) = voxel_surface_stl(&mask, [true; 3], "w");
        assert_eq!(n.faces, 5 * 6 - 2 * 4);
        assert!(n.triangles < 2 * n.faces, "{n:?}");
        let tris = parse(&stl);
        let total: f64 = tris.iter().map(area).sum();
        assert!((total - n.faces as f64).abs() < 1e-9);
        let mut edges = std::collections::HashMap::new();
        for t in &tris {
            for (a, b) in [(0, 1), (1, 2), (2, 0)] {
                let key = |p: [f64; 3]| {
                    (
                        (2.0 * p[0]) as i64,
                        (2.0 * p[1]) as i64,
                        (2.0 * p[2]) as i64,
                    )
                };
                let (p, q) = (key(t[a]), key(t[b]));
                *edges
                    .entry(if p < q { (p, q) } else { (q, p) })
                    .or_insert(0) += 1;
            }
        }
        assert!(edges.values().all(|&c| c == 2), "{edges:?}");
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
            surface: None,
        };
        let (stl, n) = voxel_surface_stl(&mask, [false, true, true], "walls");
        assert_eq!(n.faces, 4 * 3 * 4);
        // each of the 4 walls is one 4 × 3 rectangle: 2 triangles
        assert_eq!(n.triangles, 8);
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
        let tris = parse(&stl);
        let total: f64 = tris.iter().map(area).sum();
        assert!((total - n.faces as f64).abs() < 1e-9, "{total}");
        // open along every axis: only the solid/pore faces
        let (_, open) = voxel_surface_stl(&mask, [false; 3], "walls");
        assert_eq!(open.faces, 4 * 3 * 4);
    }
}
