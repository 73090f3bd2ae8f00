//! How far a triangle surface lies from a reference wall, two ways:
//! - [`field_deviation`]: |f| sampled over the triangles, f the reference signed distance (0 on
//!   the reference wall);
//! - [`offset_deviation`]: for points p on the reference's offset surface f = a, the distance
//!   from p to the triangles minus a. A sphere of radius a centred at p touches the reference
//!   wall (overlap a − f(p) = 0); it touches the triangles when their distance is a. The
//!   difference is how much deeper (negative) or shallower (positive) a particle of radius a
//!   sits against the triangles than against the reference wall.
//!
//! Closest point on a triangle: Ericson, "Real-Time Collision Detection" (2005), §5.1.5.

use crate::geom::{dot, sub};
use crate::mesh::decimate::samples;
use crate::mesh::marching::TriangleSoup;
use std::collections::HashMap;

fn axpy(p: [f64; 3], s: f64, d: [f64; 3]) -> [f64; 3] {
    [p[0] + s * d[0], p[1] + s * d[1], p[2] + s * d[2]]
}

/// Closest point to `p` on triangle (a, b, c).
pub fn closest_point(p: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    let (ab, ac, ap) = (sub(b, a), sub(c, a), sub(p, a));
    let (d1, d2) = (dot(ab, ap), dot(ac, ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = sub(p, b);
    let (d3, d4) = (dot(ab, bp), dot(ac, bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return axpy(a, d1 / (d1 - d3), ab);
    }
    let cp = sub(p, c);
    let (d5, d6) = (dot(ab, cp), dot(ac, cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return axpy(a, d2 / (d2 - d6), ac);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return axpy(b, (d4 - d3) / ((d4 - d3) + (d5 - d6)), sub(c, b));
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    axpy(axpy(a, v, ab), w, ac)
}

/// Triangles binned on a uniform grid of `cell` for distance queries.
pub struct TriangleBins<'a> {
    soup: &'a TriangleSoup,
    cell: f64,
    bins: HashMap<[i64; 3], Vec<u32>>,
}

impl<'a> TriangleBins<'a> {
    pub fn new(soup: &'a TriangleSoup, cell: f64) -> Self {
        let mut bins: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
        for (n, t) in soup.triangles.iter().enumerate() {
            let p = t.map(|v| soup.vertices[v as usize]);
            let lo: [i64; 3] =
                std::array::from_fn(|d| (p[0][d].min(p[1][d]).min(p[2][d]) / cell).floor() as i64);
            let hi: [i64; 3] =
                std::array::from_fn(|d| (p[0][d].max(p[1][d]).max(p[2][d]) / cell).floor() as i64);
            for i in lo[0]..=hi[0] {
                for j in lo[1]..=hi[1] {
                    for k in lo[2]..=hi[2] {
                        bins.entry([i, j, k]).or_default().push(n as u32);
                    }
                }
            }
        }
        TriangleBins { soup, cell, bins }
    }

    /// Distance from `p` to the nearest triangle within `reach` (None: none that close).
    pub fn distance(&self, p: [f64; 3], reach: f64) -> Option<f64> {
        let lo: [i64; 3] = std::array::from_fn(|d| ((p[d] - reach) / self.cell).floor() as i64);
        let hi: [i64; 3] = std::array::from_fn(|d| ((p[d] + reach) / self.cell).floor() as i64);
        let mut best = f64::INFINITY;
        for i in lo[0]..=hi[0] {
            for j in lo[1]..=hi[1] {
                for k in lo[2]..=hi[2] {
                    let Some(list) = self.bins.get(&[i, j, k]) else {
                        continue;
                    };
                    for &t in list {
                        let [a, b, c] =
                            self.soup.triangles[t as usize].map(|v| self.soup.vertices[v as usize]);
                        let q = closest_point(p, a, b, c);
                        let d = sub(p, q);
                        best = best.min(dot(d, d));
                    }
                }
            }
        }
        (best.sqrt() <= reach).then(|| best.sqrt())
    }
}

/// Summary of a deviation sample.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Deviation {
    pub samples: usize,
    /// Mean of the signed values.
    pub mean: f64,
    /// Root mean square.
    pub rms: f64,
    /// Largest magnitude.
    pub max_abs: f64,
    /// Samples with no triangle within reach (offset deviation only).
    pub unreached: usize,
}

fn summarise(values: impl Iterator<Item = f64>) -> Deviation {
    let mut d = Deviation::default();
    let (mut s, mut s2) = (0.0, 0.0);
    for v in values {
        d.samples += 1;
        s += v;
        s2 += v * v;
        d.max_abs = d.max_abs.max(v.abs());
    }
    if d.samples > 0 {
        d.mean = s / d.samples as f64;
        d.rms = (s2 / d.samples as f64).sqrt();
    }
    d
}

/// f over the triangles of `soup`, on a barycentric grid of `spacing`.
pub fn field_deviation(
    soup: &TriangleSoup,
    f: &dyn Fn([f64; 3]) -> f64,
    spacing: f64,
) -> Deviation {
    let mut values = Vec::new();
    for t in &soup.triangles {
        let p = t.map(|v| soup.vertices[v as usize]);
        samples(p, spacing, |x| {
            values.push(f(x));
            true
        });
    }
    summarise(values.into_iter())
}

/// Distance from each of `points` (on the reference's f = a surface) to `soup`, minus `a`.
pub fn offset_deviation(soup: &TriangleSoup, points: &[[f64; 3]], a: f64) -> Deviation {
    let reach = 2.0 * a + 2.0;
    let bins = TriangleBins::new(soup, reach.max(1.0));
    let mut unreached = 0;
    let values: Vec<f64> = points
        .iter()
        .filter_map(|&p| match bins.distance(p, reach) {
            Some(d) => Some(d - a),
            None => {
                unreached += 1;
                None
            }
        })
        .collect();
    let mut d = summarise(values.into_iter());
    d.unreached = unreached;
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_point_regions() {
        let (a, b, c) = ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        let q = closest_point([0.2, 0.2, 3.0], a, b, c);
        assert!((q[0] - 0.2).abs() < 1e-12 && (q[1] - 0.2).abs() < 1e-12 && q[2] == 0.0);
        assert_eq!(closest_point([-1.0, -1.0, 0.0], a, b, c), a);
        assert_eq!(closest_point([2.0, -1.0, 0.0], a, b, c), b);
        assert_eq!(closest_point([0.5, -2.0, 1.0], a, b, c), [0.5, 0.0, 0.0]);
        let q = closest_point([1.0, 1.0, 0.0], a, b, c);
        assert!((q[0] - 0.5).abs() < 1e-12 && (q[1] - 0.5).abs() < 1e-12);
    }
}
