//! Decimation of a closed (or rimmed) triangle surface by half-edge collapses, ordered by the
//! quadric error metric, each accepted only if the surface stays within a tolerance of a
//! reference field's zero level set.
//!
//! Method: Garland & Heckbert, "Surface simplification using quadric error metrics",
//! SIGGRAPH 1997 (a vertex's quadric is the sum of the area-weighted squared-distance forms of
//! the planes of its triangles; an edge's cost is the summed quadric at the kept vertex). A
//! half-edge collapse u → v removes u and keeps v where it is, so every vertex that survives is
//! an original vertex (on the reference surface). A collapse is refused when
//! - it would break the manifold: the link condition (Dey et al. 1999: the common neighbours of
//!   u and v are exactly the apexes of the two triangles on edge uv), or u lies on the rim
//!   (an edge used by one triangle; rims stay as they are);
//! - a triangle would flip or turn by more than `max_turn_deg`, or get an angle below
//!   `min_angle_deg` (thin triangles make poor contact elements);
//! - the reference field `f` (the signed distance whose zero set the surface follows) exceeds
//!   `tolerance` in magnitude anywhere on a new triangle, sampled on a barycentric grid no
//!   coarser than `sample_spacing`.
//!
//! Units are the caller's (voxel units for the pore walls).

use crate::geom::{cross, dot, norm, sub};
use crate::mesh::marching::TriangleSoup;
use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

/// Limits of a decimation.
#[derive(Clone, Debug, PartialEq)]
pub struct DecimateOptions {
    /// Largest |f| allowed on the decimated surface.
    pub tolerance: f64,
    /// Barycentric sample spacing on new triangles for the tolerance test.
    pub sample_spacing: f64,
    /// Smallest angle of a new triangle, degrees.
    pub min_angle_deg: f64,
    /// Largest turn of a triangle's normal in one collapse, degrees.
    pub max_turn_deg: f64,
}

impl Default for DecimateOptions {
    fn default() -> Self {
        DecimateOptions {
            tolerance: 0.5,
            sample_spacing: 0.25,
            min_angle_deg: 10.0,
            max_turn_deg: 45.0,
        }
    }
}

/// What a decimation did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct DecimateReport {
    pub triangles_before: usize,
    pub triangles_after: usize,
    pub collapses: usize,
}

type Quadric = [f64; 10];

fn plane_quadric(n: [f64; 3], d: f64, w: f64) -> Quadric {
    let [a, b, c] = n;
    [
        w * a * a,
        w * a * b,
        w * a * c,
        w * a * d,
        w * b * b,
        w * b * c,
        w * b * d,
        w * c * c,
        w * c * d,
        w * d * d,
    ]
}

fn eval(q: &Quadric, p: [f64; 3]) -> f64 {
    let [x, y, z] = p;
    q[0] * x * x
        + 2.0 * q[1] * x * y
        + 2.0 * q[2] * x * z
        + 2.0 * q[3] * x
        + q[4] * y * y
        + 2.0 * q[5] * y * z
        + 2.0 * q[6] * y
        + q[7] * z * z
        + 2.0 * q[8] * z
        + q[9]
}

/// Smallest angle of triangle (a, b, c), degrees.
pub fn min_angle_deg(p: [[f64; 3]; 3]) -> f64 {
    (0..3)
        .map(|m| {
            let e1 = sub(p[(m + 1) % 3], p[m]);
            let e2 = sub(p[(m + 2) % 3], p[m]);
            let den = norm(e1) * norm(e2);
            if den == 0.0 {
                return 0.0;
            }
            (dot(e1, e2) / den).clamp(-1.0, 1.0).acos().to_degrees()
        })
        .fold(180.0, f64::min)
}

/// Points of a triangle on a barycentric grid of n = ⌈longest edge / spacing⌉ divisions.
pub fn samples(p: [[f64; 3]; 3], spacing: f64, mut visit: impl FnMut([f64; 3]) -> bool) -> bool {
    let longest = (0..3)
        .map(|m| norm(sub(p[(m + 1) % 3], p[m])))
        .fold(0.0, f64::max);
    let n = ((longest / spacing).ceil() as usize).max(1);
    for i in 0..=n {
        for j in 0..=n - i {
            let (a, b) = (i as f64 / n as f64, j as f64 / n as f64);
            let c = 1.0 - a - b;
            let x = std::array::from_fn(|d| a * p[0][d] + b * p[1][d] + c * p[2][d]);
            if !visit(x) {
                return false;
            }
        }
    }
    true
}

#[derive(PartialEq)]
struct Candidate {
    cost: f64,
    u: u32,
    v: u32,
    stamp_u: u32,
    stamp_v: u32,
}
impl Eq for Candidate {}
impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Candidate {
    // smallest cost first out of the max-heap
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .cost
            .total_cmp(&self.cost)
            .then_with(|| (other.u, other.v).cmp(&(self.u, self.v)))
    }
}

/// Decimates `soup` in place of a copy; `f` is the reference field (its zero set is the surface).
pub fn decimate(
    soup: &TriangleSoup,
    f: &dyn Fn([f64; 3]) -> f64,
    options: &DecimateOptions,
) -> (TriangleSoup, DecimateReport) {
    let within = |_: usize, p: [[f64; 3]; 3]| {
        samples(p, options.sample_spacing, |x| {
            f(x).abs() <= options.tolerance
        })
    };
    let rules = CollapseRules {
        may_collapse: &|_, _| true,
        keeps: &within,
        angle_may_improve: false,
    };
    let (out, report, _) = decimate_with(soup, options, &rules);
    (out, report)
}

/// What a caller adds to the built-in tests of a collapse (link condition, rim, flip and turn,
/// smallest angle); `options.tolerance` and `sample_spacing` are not used by
/// [`decimate_with`] itself, the caller's `keeps` does its own geometric test.
pub struct CollapseRules<'a> {
    /// May vertex u (removed) collapse into vertex v (kept)?
    pub may_collapse: &'a dyn Fn(u32, u32) -> bool,
    /// Is triangle `index` (of the input) acceptable at its new corner positions?
    pub keeps: &'a dyn Fn(usize, [[f64; 3]; 3]) -> bool,
    /// A new triangle below `min_angle_deg` is also accepted if its smallest angle does not
    /// fall below its old one (so collapses can clear slivers they do not fully fix).
    pub angle_may_improve: bool,
}

/// [`decimate`] with the caller's rules; also returns, for every output triangle, the index
/// of the input triangle it is (triangles keep their identity through collapses).
pub fn decimate_with(
    soup: &TriangleSoup,
    options: &DecimateOptions,
    rules: &CollapseRules,
) -> (TriangleSoup, DecimateReport, Vec<usize>) {
    let nv = soup.vertices.len();
    let pos = &soup.vertices;
    let mut tris: Vec<[u32; 3]> = soup.triangles.clone();
    let mut alive = vec![true; tris.len()];
    let mut vt: Vec<Vec<u32>> = vec![Vec::new(); nv];
    for (n, t) in tris.iter().enumerate() {
        for &v in t {
            vt[v as usize].push(n as u32);
        }
    }
    // rim vertices: on an edge used once
    let mut edge_use: HashMap<(u32, u32), u32> = HashMap::new();
    for t in &tris {
        for m in 0..3 {
            let (a, b) = (t[m], t[(m + 1) % 3]);
            *edge_use.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    let mut locked = vec![false; nv];
    for (&(a, b), &c) in &edge_use {
        if c != 2 {
            locked[a as usize] = true;
            locked[b as usize] = true;
        }
    }
    drop(edge_use);
    let mut quad: Vec<Quadric> = vec![[0.0; 10]; nv];
    for t in &tris {
        let [a, b, c] = t.map(|v| pos[v as usize]);
        let n = cross(sub(b, a), sub(c, a));
        let len = norm(n);
        if len == 0.0 {
            continue;
        }
        let un = n.map(|x| x / len);
        let q = plane_quadric(un, -dot(un, a), 0.5 * len);
        for &v in t {
            for (x, y) in quad[v as usize].iter_mut().zip(q) {
                *x += y;
            }
        }
    }
    let mut stamp = vec![0u32; nv];
    let mut heap = BinaryHeap::new();
    let neighbours = |vt: &Vec<Vec<u32>>, tris: &Vec<[u32; 3]>, u: u32| -> Vec<u32> {
        let mut out: Vec<u32> = vt[u as usize]
            .iter()
            .flat_map(|&t| tris[t as usize])
            .filter(|&w| w != u)
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    };
    let push =
        |heap: &mut BinaryHeap<Candidate>, quad: &[Quadric], stamp: &[u32], u: u32, v: u32| {
            let q: Quadric = std::array::from_fn(|i| quad[u as usize][i] + quad[v as usize][i]);
            heap.push(Candidate {
                cost: eval(&q, pos[v as usize]).max(0.0),
                u,
                v,
                stamp_u: stamp[u as usize],
                stamp_v: stamp[v as usize],
            });
        };
    for u in 0..nv as u32 {
        if locked[u as usize] {
            continue;
        }
        for v in neighbours(&vt, &tris, u) {
            push(&mut heap, &quad, &stamp, u, v);
        }
    }
    let cos_turn = options.max_turn_deg.to_radians().cos();
    let mut collapses = 0;
    while let Some(c) = heap.pop() {
        let (u, v) = (c.u as usize, c.v as usize);
        if stamp[u] != c.stamp_u
            || stamp[v] != c.stamp_v
            || locked[u]
            || vt[u].is_empty()
            || vt[v].is_empty()
            || !(rules.may_collapse)(c.u, c.v)
        {
            continue;
        }
        // triangles on edge uv and the link condition
        let shared: Vec<u32> = vt[u]
            .iter()
            .copied()
            .filter(|&t| tris[t as usize].contains(&c.v))
            .collect();
        if shared.len() != 2 {
            continue;
        }
        let apex: Vec<u32> = shared
            .iter()
            .map(|&t| {
                *tris[t as usize]
                    .iter()
                    .find(|&&w| w != c.u && w != c.v)
                    .expect("a triangle has three vertices")
            })
            .collect();
        let nu = neighbours(&vt, &tris, c.u);
        let nvv = neighbours(&vt, &tris, c.v);
        let common = nu.iter().filter(|w| nvv.binary_search(w).is_ok()).count();
        if common != 2 || apex[0] == apex[1] {
            continue;
        }
        // the surviving triangles of u, moved to v
        let mut ok = (vt[v].len() + vt[u].len()).saturating_sub(4) >= 3;
        for &t in &vt[u] {
            if !ok {
                break;
            }
            let tri = tris[t as usize];
            if tri.contains(&c.v) {
                continue;
            }
            let old = tri.map(|w| pos[w as usize]);
            let new = tri.map(|w| pos[if w == c.u { v } else { w as usize }]);
            let n0 = cross(sub(old[1], old[0]), sub(old[2], old[0]));
            let n1 = cross(sub(new[1], new[0]), sub(new[2], new[0]));
            let (l0, l1) = (norm(n0), norm(n1));
            let angle = min_angle_deg(new);
            let angle_ok = angle >= options.min_angle_deg
                || (rules.angle_may_improve && angle >= min_angle_deg(old));
            if l1 == 0.0
                || dot(n0, n1) < cos_turn * l0 * l1
                || !angle_ok
                || !(rules.keeps)(t as usize, new)
            {
                ok = false;
            }
        }
        if !ok {
            continue;
        }
        // apply
        for &t in &shared {
            alive[t as usize] = false;
            for &w in &tris[t as usize] {
                if w != c.u {
                    vt[w as usize].retain(|&s| s != t);
                }
            }
        }
        let moved: Vec<u32> = vt[u]
            .iter()
            .copied()
            .filter(|t| !shared.contains(t))
            .collect();
        for &t in &moved {
            for w in tris[t as usize].iter_mut() {
                if *w == c.u {
                    *w = c.v;
                }
            }
            vt[v].push(t);
        }
        vt[u].clear();
        let qu = quad[u];
        for (x, y) in quad[v].iter_mut().zip(qu) {
            *x += y;
        }
        collapses += 1;
        // Only v's quadric changed: its candidates are costed again. Every other candidate keeps
        // its cost and is checked against the current surface when it is popped.
        stamp[v] += 1;
        for x in neighbours(&vt, &tris, c.v) {
            if !locked[v] {
                push(&mut heap, &quad, &stamp, c.v, x);
            }
            if !locked[x as usize] {
                push(&mut heap, &quad, &stamp, x, c.v);
            }
        }
    }
    // compact
    let mut new_id = vec![u32::MAX; nv];
    let mut out = TriangleSoup::default();
    let mut kept = Vec::new();
    for (n, (t, &a)) in tris.iter().zip(&alive).enumerate() {
        if !a {
            continue;
        }
        kept.push(n);
        let t = t.map(|w| {
            if new_id[w as usize] == u32::MAX {
                new_id[w as usize] = out.vertices.len() as u32;
                out.vertices.push(pos[w as usize]);
            }
            new_id[w as usize]
        });
        out.triangles.push(t);
    }
    let report = DecimateReport {
        triangles_before: soup.triangles.len(),
        triangles_after: out.triangles.len(),
        collapses,
    };
    (out, report, kept)
}
