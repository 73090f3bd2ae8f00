//! Pore walls as the signed distance to the solid phase, interpolated trilinearly (smooth walls).
//!
//! φ(x) > 0 in the pore, < 0 in the solid, in m, stored at voxel centres. The pore/solid interface
//! lies at the voxel faces: a pore voxel centre next to a solid one has φ = +h/2, the solid one
//! −h/2. The wall normal is ∇φ/|∇φ| of the interpolant (points into the pore); the overlap of a
//! sphere of radius a with the wall is a − φ(centre).

use crate::geom::{linear, Axis, Dims};
use crate::image::voxel::PoreMask;

/// Signed distance field of the solid phase on the voxel grid of a pore mask.
#[derive(Clone, Debug)]
pub struct WallField {
    pub dims: Dims,
    /// Voxel edge, m.
    pub voxel_size: f64,
    /// φ at voxel centres, m, x fastest.
    pub phi: Vec<f32>,
}

impl WallField {
    /// Signed distance from a pore mask with an exact EDT; outside the image counts as pore (no
    /// walls at the box faces). Use [`WallField::from_mask_closed`] for walled sides.
    pub fn from_mask(mask: &PoreMask) -> WallField {
        Self::build(mask, [false; 3])
    }

    /// As [`WallField::from_mask`], with solid beyond the four box faces normal to the axes other
    /// than `open_axis` (the flow axis keeps open inlet and outlet faces).
    pub fn from_mask_closed(mask: &PoreMask, open_axis: Axis) -> WallField {
        let mut closed = [true; 3];
        closed[open_axis.index()] = false;
        Self::build(mask, closed)
    }

    fn build(mask: &PoreMask, closed: [bool; 3]) -> WallField {
        let d = mask.dims;
        let pad: [usize; 3] = std::array::from_fn(|k| closed[k] as usize);
        let pd: Dims = std::array::from_fn(|k| d[k] + 2 * pad[k]);
        let n = pd[0] * pd[1] * pd[2];
        let mut pore = vec![false; n];
        for k in 0..d[2] {
            for j in 0..d[1] {
                for i in 0..d[0] {
                    pore[linear(pd, i + pad[0], j + pad[1], k + pad[2])] = mask.is_pore(i, j, k);
                }
            }
        }
        let to_solid = squared_edt(pd, &pore, false);
        let to_pore = squared_edt(pd, &pore, true);
        let h = mask.voxel_size;
        let cap = (pd[0] + pd[1] + pd[2]) as f64;
        let mut phi = vec![0f32; d[0] * d[1] * d[2]];
        for k in 0..d[2] {
            for j in 0..d[1] {
                for i in 0..d[0] {
                    let m = linear(pd, i + pad[0], j + pad[1], k + pad[2]);
                    let s = if pore[m] {
                        to_solid[m].sqrt().min(cap) - 0.5
                    } else {
                        -(to_pore[m].sqrt().min(cap) - 0.5)
                    };
                    phi[linear(d, i, j, k)] = (s * h) as f32;
                }
            }
        }
        WallField {
            dims: d,
            voxel_size: h,
            phi,
        }
    }

    /// Box size, m.
    pub fn extent(&self) -> [f64; 3] {
        std::array::from_fn(|k| self.dims[k] as f64 * self.voxel_size)
    }

    /// Value at the centre of voxel (i, j, k), m.
    pub fn at_voxel(&self, i: usize, j: usize, k: usize) -> f64 {
        self.phi[linear(self.dims, i, j, k)] as f64
    }

    /// Interpolated signed distance φ(x), m, and the unit wall normal ∇φ/|∇φ| (zero where the
    /// gradient vanishes, e.g. on a symmetric ridge). Outside the voxel centres the field is
    /// extended constantly along each axis.
    #[inline]
    pub fn distance_and_normal(&self, x: [f64; 3]) -> (f64, [f64; 3]) {
        let inv = 1.0 / self.voxel_size;
        let mut i0 = [0usize; 3];
        let mut f = [0.0f64; 3];
        let mut st = [0usize; 3];
        let strides = [1, self.dims[0], self.dims[0] * self.dims[1]];
        for k in 0..3 {
            let n = self.dims[k];
            let g = x[k] * inv - 0.5;
            if n < 2 {
                continue;
            }
            // floor without a libm call
            let mut ii = g as isize;
            if (ii as f64) > g {
                ii -= 1;
            }
            let mut fr = g - ii as f64;
            if ii < 0 {
                ii = 0;
                fr = 0.0;
            } else if ii as usize >= n - 1 {
                ii = n as isize - 2;
                fr = 1.0;
            }
            i0[k] = ii as usize;
            f[k] = fr;
            st[k] = strides[k];
        }
        let b = i0[0] + strides[1] * i0[1] + strides[2] * i0[2];
        let p = &self.phi;
        let c = |o: usize| p[b + o] as f64;
        let (sx, sy, sz) = (st[0], st[1], st[2]);
        let c000 = c(0);
        let c100 = c(sx);
        let c010 = c(sy);
        let c110 = c(sx + sy);
        let c001 = c(sz);
        let c101 = c(sx + sz);
        let c011 = c(sy + sz);
        let c111 = c(sx + sy + sz);
        let (fx, fy, fz) = (f[0], f[1], f[2]);
        // Bilinear in (y, z) at x = 0 and x = 1 faces, then along x.
        let c00 = c000 + (c100 - c000) * fx;
        let c10 = c010 + (c110 - c010) * fx;
        let c01 = c001 + (c101 - c001) * fx;
        let c11 = c011 + (c111 - c011) * fx;
        let c0 = c00 + (c10 - c00) * fy;
        let c1 = c01 + (c11 - c01) * fy;
        let val = c0 + (c1 - c0) * fz;
        let gz = c1 - c0;
        let gy = (c10 - c00) * (1.0 - fz) + (c11 - c01) * fz;
        let dx0 = (c100 - c000) * (1.0 - fy) + (c110 - c010) * fy;
        let dx1 = (c101 - c001) * (1.0 - fy) + (c111 - c011) * fy;
        let gx = dx0 * (1.0 - fz) + dx1 * fz;
        let g = [
            if sx == 0 { 0.0 } else { gx },
            if sy == 0 { 0.0 } else { gy },
            if sz == 0 { 0.0 } else { gz },
        ];
        let norm = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        if norm > 1e-12 * self.voxel_size {
            (val, [g[0] / norm, g[1] / norm, g[2] / norm])
        } else {
            (val, [0.0; 3])
        }
    }
}

/// Squared Euclidean distance (voxel units) from every voxel to the nearest voxel whose
/// `pore` value equals `feature_is_pore`; exact, separable (Felzenszwalb & Huttenlocher 2012).
fn squared_edt(d: Dims, pore: &[bool], feature_is_pore: bool) -> Vec<f64> {
    const INF: f64 = 1e20;
    let mut g: Vec<f64> = pore
        .iter()
        .map(|&p| if p == feature_is_pore { 0.0 } else { INF })
        .collect();
    let strides = [1, d[0], d[0] * d[1]];
    let maxn = d[0].max(d[1]).max(d[2]);
    let (mut f, mut out, mut v, mut z) = (
        vec![0.0; maxn],
        vec![0.0; maxn],
        vec![0usize; maxn],
        vec![0.0; maxn + 1],
    );
    for axis in 0..3 {
        let n = d[axis];
        let s = strides[axis];
        let (o1, o2) = ((axis + 1) % 3, (axis + 2) % 3);
        for b in 0..d[o2] {
            for a in 0..d[o1] {
                let base = a * strides[o1] + b * strides[o2];
                for i in 0..n {
                    f[i] = g[base + i * s];
                }
                lower_envelope(&f[..n], &mut out[..n], &mut v, &mut z);
                for i in 0..n {
                    g[base + i * s] = out[i];
                }
            }
        }
    }
    g
}

/// 1D squared distance transform: out[q] = min_p (q − p)² + f[p] over the finite f[p]
/// (values ≥ 1e20 mean "no feature"; a line without features stays at 1e20).
fn lower_envelope(f: &[f64], out: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    const INF: f64 = 1e20;
    let n = f.len();
    let mut k: isize = -1;
    for q in 0..n {
        if f[q] >= INF {
            continue;
        }
        if k < 0 {
            k = 0;
            v[0] = q;
            z[0] = f64::NEG_INFINITY;
            z[1] = f64::INFINITY;
            continue;
        }
        loop {
            let ku = k as usize;
            let p = v[ku];
            let s =
                ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
            if s <= z[ku] {
                k -= 1; // z[0] = −∞, so k never drops below 0 here
                continue;
            }
            let kn = ku + 1;
            v[kn] = q;
            z[kn] = s;
            z[kn + 1] = f64::INFINITY;
            k = kn as isize;
            break;
        }
    }
    if k < 0 {
        out.iter_mut().for_each(|o| *o = INF);
        return;
    }
    let mut k = 0usize;
    for (q, o) in out.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let dq = q as f64 - p as f64;
        *o = dq * dq + f[p];
    }
}
