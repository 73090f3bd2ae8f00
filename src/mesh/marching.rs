//! Marching cubes on a scalar field sampled at the points of a regular grid: the triangulated
//! level set `f = iso`, oriented with normals pointing from `f > iso` (inside) to `f <= iso`.
//!
//! No case table. Each cube is cut by walking its six faces: on a face, a crossing point lies
//! on every edge whose two corners are on different sides of `iso`; walking the face corners
//! counter-clockwise about the outward face normal, the crossing where the walk enters the
//! inside starts a segment and the crossing where it leaves ends one. A face with four crossings
//! (inside and outside corners alternate) is resolved by its centre value, the mean of its four
//! corners: a centre above `iso` joins the inside corners, so the segments cut off the outside
//! corners, and the other way round. Both cubes sharing a face see the same four values and make
//! the same choice, so the segments of neighbouring cubes coincide and the surface is closed.
//! Every crossing starts a segment on one of its two faces and ends one on the other, so the
//! segments of a cube form closed loops; each loop becomes one triangle, a quad split along its
//! shorter diagonal, or a fan about its centroid. A crossing is identified by its grid edge, so
//! neighbouring cubes share vertices and every surface edge belongs to exactly two triangles
//! (Lorensen & Cline 1987 for the method; the face-centre rule is the "midpoint decider").

use std::collections::HashMap;

/// A scalar field on `dims` grid points (x fastest), point (i, j, k) at `origin + (i, j, k)·h`.
pub struct Field<'a> {
    pub dims: [usize; 3],
    pub values: &'a [f64],
    pub origin: [f64; 3],
    /// Grid spacing.
    pub h: f64,
}

/// The triangles of a level set: vertex positions and counter-clockwise index triples (normal
/// out of the `f > iso` region by the right-hand rule).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleSoup {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

/// A cube edge by its two corners.
type CubeEdge = (usize, usize);
/// A directed segment on a cube face: (edge where it starts, edge where it ends).
type Segment = (CubeEdge, CubeEdge);

/// Corner c of a cube: offset (c & 1, (c >> 1) & 1, (c >> 2) & 1).
fn corner_offset(c: usize) -> [usize; 3] {
    [c & 1, (c >> 1) & 1, (c >> 2) & 1]
}

/// The four corners of face (axis, side), counter-clockwise about the outward normal.
fn face_corners(axis: usize, side: usize) -> [usize; 4] {
    let u = (axis + 1) % 3;
    let v = (axis + 2) % 3;
    let at = |du: usize, dv: usize| (side << axis) | (du << u) | (dv << v);
    // u × v = +axis: (0,0) (1,0) (1,1) (0,1) turns counter-clockwise about +axis.
    if side == 1 {
        [at(0, 0), at(1, 0), at(1, 1), at(0, 1)]
    } else {
        [at(0, 0), at(0, 1), at(1, 1), at(1, 0)]
    }
}

/// The level set `f = iso` of `field`. Points with `f > iso` are inside.
pub fn level_set(field: &Field, iso: f64) -> TriangleSoup {
    let [nx, ny, nz] = field.dims;
    let mut out = TriangleSoup::default();
    if nx < 2 || ny < 2 || nz < 2 {
        return out;
    }
    let index = |p: [usize; 3]| p[0] + nx * (p[1] + ny * p[2]);
    let faces: Vec<[usize; 4]> = (0..3)
        .flat_map(|a| [face_corners(a, 0), face_corners(a, 1)])
        .collect();
    // Grid edge (lower point index, axis) -> vertex id.
    let mut vertex_of: HashMap<(usize, u8), u32> = HashMap::new();
    for k in 0..nz - 1 {
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                let base = [i, j, k];
                let point = |c: usize| {
                    let o = corner_offset(c);
                    [base[0] + o[0], base[1] + o[1], base[2] + o[2]]
                };
                let f: [f64; 8] = std::array::from_fn(|c| field.values[index(point(c))]);
                let inside: [bool; 8] = std::array::from_fn(|c| f[c] > iso);
                if inside.iter().all(|&b| b) || inside.iter().all(|&b| !b) {
                    continue;
                }
                // Segments of this cube as (start corner pair, end corner pair).
                let mut next: Vec<Segment> = Vec::with_capacity(12);
                for fc in &faces {
                    face_segments(fc, &f, &inside, iso, &mut next);
                }
                let mut crossing = |a: usize, b: usize| -> u32 {
                    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
                    let axis = (hi ^ lo).trailing_zeros() as u8;
                    let key = (index(point(lo)), axis);
                    *vertex_of.entry(key).or_insert_with(|| {
                        let t = (iso - f[lo]) / (f[hi] - f[lo]);
                        let p = point(lo);
                        let mut x: [f64; 3] =
                            std::array::from_fn(|d| field.origin[d] + p[d] as f64 * field.h);
                        x[axis as usize] += t * field.h;
                        out.vertices.push(x);
                        (out.vertices.len() - 1) as u32
                    })
                };
                let links: Vec<(u32, u32)> = next
                    .iter()
                    .map(|&((a, b), (c, d))| (crossing(a, b), crossing(c, d)))
                    .collect();
                for lp in loops(&links) {
                    triangulate(&lp, &mut out);
                }
            }
        }
    }
    out
}

/// Appends the oriented segments of one face: each as (start edge, end edge), an edge given by
/// its two corners.
fn face_segments(
    fc: &[usize; 4],
    f: &[f64; 8],
    inside: &[bool; 8],
    iso: f64,
    out: &mut Vec<Segment>,
) {
    let edge = |i: usize| (fc[i], fc[(i + 1) % 4]);
    let ins: [bool; 4] = std::array::from_fn(|i| inside[fc[i]]);
    let crossings = (0..4).filter(|&i| ins[i] != ins[(i + 1) % 4]).count();
    match crossings {
        2 => {
            let start = (0..4).find(|&i| !ins[i] && ins[(i + 1) % 4]).map(edge);
            let end = (0..4).find(|&i| ins[i] && !ins[(i + 1) % 4]).map(edge);
            if let (Some(s), Some(e)) = (start, end) {
                out.push((s, e));
            }
        }
        4 => {
            let centre = fc.iter().map(|&c| f[c]).sum::<f64>() / 4.0;
            for i in 0..4 {
                let prev = (i + 3) % 4;
                if centre > iso && !ins[i] {
                    // Cut off the outside corner i: enter on edge i, leave on edge i - 1.
                    out.push((edge(i), edge(prev)));
                } else if centre <= iso && ins[i] {
                    // Cut off the inside corner i: enter on edge i - 1, leave on edge i.
                    out.push((edge(prev), edge(i)));
                }
            }
        }
        _ => {}
    }
}

/// Closed loops of the directed links (every vertex starts one link and ends one).
fn loops(links: &[(u32, u32)]) -> Vec<Vec<u32>> {
    let mut used = vec![false; links.len()];
    let mut out = Vec::new();
    for first in 0..links.len() {
        if used[first] {
            continue;
        }
        let mut lp = Vec::new();
        let mut at = first;
        loop {
            used[at] = true;
            lp.push(links[at].0);
            let to = links[at].1;
            match (0..links.len()).find(|&n| !used[n] && links[n].0 == to) {
                Some(n) => at = n,
                None => break,
            }
        }
        out.push(lp);
    }
    out
}

fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|d| (a[d] - b[d]).powi(2)).sum()
}

/// One loop as triangles with the loop's orientation.
fn triangulate(lp: &[u32], out: &mut TriangleSoup) {
    match lp.len() {
        0..=2 => {}
        3 => out.triangles.push([lp[0], lp[1], lp[2]]),
        4 => {
            let p = |n: usize| out.vertices[lp[n] as usize];
            if dist2(p(0), p(2)) <= dist2(p(1), p(3)) {
                out.triangles.push([lp[0], lp[1], lp[2]]);
                out.triangles.push([lp[0], lp[2], lp[3]]);
            } else {
                out.triangles.push([lp[1], lp[2], lp[3]]);
                out.triangles.push([lp[1], lp[3], lp[0]]);
            }
        }
        n => {
            let mut c = [0.0; 3];
            for &v in lp {
                for d in 0..3 {
                    c[d] += out.vertices[v as usize][d] / n as f64;
                }
            }
            out.vertices.push(c);
            let centre = (out.vertices.len() - 1) as u32;
            for m in 0..n {
                out.triangles.push([lp[m], lp[(m + 1) % n], centre]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faces_turn_counter_clockwise_about_their_outward_normal() {
        for axis in 0..3 {
            for side in 0..2 {
                let c = face_corners(axis, side).map(|c| corner_offset(c).map(|o| o as f64));
                let e1: [f64; 3] = std::array::from_fn(|d| c[1][d] - c[0][d]);
                let e2: [f64; 3] = std::array::from_fn(|d| c[2][d] - c[0][d]);
                let n = [
                    e1[1] * e2[2] - e1[2] * e2[1],
                    e1[2] * e2[0] - e1[0] * e2[2],
                    e1[0] * e2[1] - e1[1] * e2[0],
                ];
                let want = if side == 1 { 1.0 } else { -1.0 };
                assert_eq!(n[axis], want, "face {axis}/{side}");
            }
        }
    }

    #[test]
    fn one_inside_corner_gives_one_outward_triangle() {
        let mut v = vec![0.0; 8];
        v[0] = 1.0;
        let soup = level_set(
            &Field {
                dims: [2, 2, 2],
                values: &v,
                origin: [0.0; 3],
                h: 1.0,
            },
            0.5,
        );
        assert_eq!(soup.triangles.len(), 1);
        let [a, b, c] = soup.triangles[0].map(|n| soup.vertices[n as usize]);
        let e1: [f64; 3] = std::array::from_fn(|d| b[d] - a[d]);
        let e2: [f64; 3] = std::array::from_fn(|d| c[d] - a[d]);
        let n = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        // Away from the inside corner at the origin.
        assert!(n.iter().all(|&x| x > 0.0), "{n:?}");
        for p in [a, b, c] {
            assert_eq!(p.iter().filter(|&&x| x == 0.5).count(), 1);
        }
    }
}
