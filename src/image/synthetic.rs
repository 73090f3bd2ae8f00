//! Synthetic pore geometries for tests and demos: sphere lattices, ducts, tubes, channels, packs.
//!
//! Every generator returns a [`PoreMask`] (pore = true) with lengths in voxel units and a voxel
//! size in m. A voxel is solid when its centre (i + 0.5, j + 0.5, k + 0.5) lies inside (or on) a
//! sphere. Random generators are deterministic for a seed (`ChaCha8Rng::seed_from_u64`).
//! Voxelisation error: the voxelised solid fraction differs from the analytic one by less than
//! 0.01 absolute (about 2% relative) for sphere radii of 3.5 voxels or more (lattices at 30 voxels
//! per cell, packs with radius 3–8 voxels in the tests here).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use thiserror::Error;

use crate::geom::{volume, Dims};
use crate::image::components::MAX_VOXELS;
use crate::image::voxel::PoreMask;

/// A generator's parameters that cannot produce a geometry.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SyntheticError {
    #[error("{what} must be positive, got {value}")]
    NotPositive { what: &'static str, value: f64 },
    #[error(
        "solid fraction {requested} exceeds the touching limit {limit:.4} of the {lattice} lattice"
    )]
    AboveTouching {
        lattice: &'static str,
        requested: f64,
        limit: f64,
    },
    #[error("{what} must lie in (0, 1), got {value}")]
    NotAFraction { what: &'static str, value: f64 },
    #[error("image of {dims:?} voxels is too large (limit {MAX_VOXELS} voxels)")]
    TooLarge { dims: Dims },
    #[error("sphere diameter {diameter} voxels must be smaller than the box side {side}")]
    SphereTooLarge { diameter: f64, side: usize },
    #[error("{count:.3e} spheres needed: too many (limit {MAX_SPHERES}); use larger radii")]
    TooManySpheres { count: f64 },
    #[error("radius range [{min}, {max}] is invalid (need 0 < min <= max)")]
    BadRadii { min: f64, max: f64 },
    #[error(
        "random sequential addition stalled at solid fraction {reached:.4} after {attempts} \
         attempts (target {target}; equal spheres jam near 0.38)"
    )]
    Stalled {
        reached: f64,
        target: f64,
        attempts: u64,
    },
}

/// Most spheres a random generator places.
pub const MAX_SPHERES: usize = 50_000_000;

/// Cubic sphere lattices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Lattice {
    /// One sphere per cell, at the cell centre.
    SimpleCubic,
    /// Two per cell: cell corner and cell centre.
    BodyCentredCubic,
    /// Four per cell: cell corner and the three face centres through it.
    FaceCentredCubic,
}

impl Lattice {
    pub fn name(self) -> &'static str {
        match self {
            Lattice::SimpleCubic => "simple-cubic",
            Lattice::BodyCentredCubic => "body-centred-cubic",
            Lattice::FaceCentredCubic => "face-centred-cubic",
        }
    }

    /// Sphere centres in a unit cell, fractions of the cell side.
    pub fn basis(self) -> &'static [[f64; 3]] {
        match self {
            Lattice::SimpleCubic => &[[0.5, 0.5, 0.5]],
            Lattice::BodyCentredCubic => &[[0.0, 0.0, 0.0], [0.5, 0.5, 0.5]],
            Lattice::FaceCentredCubic => &[
                [0.0, 0.0, 0.0],
                [0.5, 0.5, 0.0],
                [0.5, 0.0, 0.5],
                [0.0, 0.5, 0.5],
            ],
        }
    }

    /// Solid fraction at which neighbouring spheres touch: π/6, π√3/8, π/(3√2).
    pub fn touching_solid_fraction(self) -> f64 {
        match self {
            Lattice::SimpleCubic => PI / 6.0,
            Lattice::BodyCentredCubic => PI * 3f64.sqrt() / 8.0,
            Lattice::FaceCentredCubic => PI / (3.0 * 2f64.sqrt()),
        }
    }

    /// Sphere radius in units of the cell side for solid fraction c:
    /// a = (3c / (4π n))^(1/3) with n spheres per cell.
    pub fn radius_for(self, solid_fraction: f64) -> f64 {
        let n = self.basis().len() as f64;
        (3.0 * solid_fraction / (4.0 * PI * n)).cbrt()
    }
}

/// A voxelised sphere lattice.
#[derive(Clone, Debug)]
pub struct SphereArray {
    pub mask: PoreMask,
    pub lattice: Lattice,
    /// Sphere radius, voxels.
    pub radius_voxels: f64,
    /// Cell side, voxels.
    pub cell_voxels: usize,
    /// Cells along each axis.
    pub cells: usize,
    /// Requested (analytic) solid fraction.
    pub solid_fraction: f64,
    /// Solid voxels / all voxels.
    pub voxelised_solid_fraction: f64,
}

/// A sphere lattice of `cells`³ cells of `cell_voxels`³ voxels, solid fraction `solid_fraction`
/// (exact sphere radius from it, see [`Lattice::radius_for`]). Cells tile periodically, so the
/// image is periodic on every axis.
pub fn sphere_array(
    lattice: Lattice,
    solid_fraction: f64,
    cell_voxels: usize,
    cells: usize,
    voxel_size: f64,
) -> Result<SphereArray, SyntheticError> {
    positive("voxel size", voxel_size)?;
    positive("cell voxels", cell_voxels as f64)?;
    positive("cells", cells as f64)?;
    if !(solid_fraction > 0.0 && solid_fraction < 1.0) {
        return Err(SyntheticError::NotAFraction {
            what: "solid fraction",
            value: solid_fraction,
        });
    }
    let limit = lattice.touching_solid_fraction();
    if solid_fraction > limit {
        return Err(SyntheticError::AboveTouching {
            lattice: lattice.name(),
            requested: solid_fraction,
            limit,
        });
    }
    let side = cell_voxels
        .checked_mul(cells)
        .ok_or(SyntheticError::TooLarge {
            dims: [usize::MAX; 3],
        })?;
    let dims = checked_dims([side, side, side])?;
    let a = lattice.radius_for(solid_fraction) * cell_voxels as f64;
    let a2 = a * a;
    let l = cell_voxels as f64;
    let basis = lattice.basis();
    // Offsets of voxel centres inside a cell are the same in every cell.
    let pore = fill(dims, |i, j, k| {
        let u = [
            ((i % cell_voxels) as f64 + 0.5) / l,
            ((j % cell_voxels) as f64 + 0.5) / l,
            ((k % cell_voxels) as f64 + 0.5) / l,
        ];
        !basis.iter().any(|b| {
            let mut r2 = 0.0;
            for t in 0..3 {
                let mut d = u[t] - b[t];
                d -= d.round();
                r2 += d * d;
            }
            r2 * l * l <= a2
        })
    });
    let mask = PoreMask::new(dims, voxel_size, pore);
    let voxelised = 1.0 - mask.porosity();
    Ok(SphereArray {
        mask,
        lattice,
        radius_voxels: a,
        cell_voxels,
        cells,
        solid_fraction,
        voxelised_solid_fraction: voxelised,
    })
}

/// A square duct along x: `side` × `side` pore voxels across, `length` voxels long, inside a
/// one-voxel solid wall (dims `[length, side + 2, side + 2]`), open at both x faces.
pub fn square_duct(
    side: usize,
    length: usize,
    voxel_size: f64,
) -> Result<PoreMask, SyntheticError> {
    positive("voxel size", voxel_size)?;
    positive("duct side", side as f64)?;
    positive("duct length", length as f64)?;
    let dims = checked_dims([length, side + 2, side + 2])?;
    let pore = fill(dims, |_, j, k| j >= 1 && j <= side && k >= 1 && k <= side);
    Ok(PoreMask::new(dims, voxel_size, pore))
}

/// A circular tube along x of radius `radius` voxels: a voxel is pore when its centre lies
/// strictly within `radius` of the axis, which runs through the middle of the y-z cross-section;
/// dims `[length, n, n]` with n = 2 ceil(radius) + 2 (at least one solid voxel all around).
pub fn circular_tube(
    radius: f64,
    length: usize,
    voxel_size: f64,
) -> Result<PoreMask, SyntheticError> {
    positive("voxel size", voxel_size)?;
    positive("tube radius", radius)?;
    positive("tube length", length as f64)?;
    if radius > 1e6 {
        return Err(SyntheticError::TooLarge {
            dims: [length, usize::MAX, usize::MAX],
        });
    }
    let n = 2 * radius.ceil() as usize + 2;
    let dims = checked_dims([length, n, n])?;
    let c = n as f64 / 2.0;
    let r2 = radius * radius;
    let pore = fill(dims, |_, j, k| {
        let y = j as f64 + 0.5 - c;
        let z = k as f64 + 0.5 - c;
        y * y + z * z < r2
    });
    Ok(PoreMask::new(dims, voxel_size, pore))
}

/// A plane channel of gap `gap` pore voxels between two one-voxel solid walls normal to y
/// (dims `[nx, gap + 2, nz]`); flow along x, open in x and z.
pub fn plane_channel(
    gap: usize,
    nx: usize,
    nz: usize,
    voxel_size: f64,
) -> Result<PoreMask, SyntheticError> {
    positive("voxel size", voxel_size)?;
    positive("channel gap", gap as f64)?;
    positive("channel nx", nx as f64)?;
    positive("channel nz", nz as f64)?;
    let dims = checked_dims([nx, gap + 2, nz])?;
    let pore = fill(dims, |_, j, _| j >= 1 && j <= gap);
    Ok(PoreMask::new(dims, voxel_size, pore))
}

/// Radii of the spheres of a random medium, voxels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum RadiusDistribution {
    Constant(f64),
    /// Uniform in [min, max].
    Uniform {
        min: f64,
        max: f64,
    },
}

impl RadiusDistribution {
    fn check(self) -> Result<(f64, f64), SyntheticError> {
        let (lo, hi) = match self {
            RadiusDistribution::Constant(r) => (r, r),
            RadiusDistribution::Uniform { min, max } => (min, max),
        };
        if !(lo > 0.0 && lo <= hi && hi.is_finite()) {
            return Err(SyntheticError::BadRadii { min: lo, max: hi });
        }
        Ok((lo, hi))
    }

    fn sample(self, rng: &mut ChaCha8Rng) -> f64 {
        match self {
            RadiusDistribution::Constant(r) => r,
            RadiusDistribution::Uniform { min, max } if max > min => rng.gen_range(min..=max),
            RadiusDistribution::Uniform { min, .. } => min,
        }
    }

    /// E[r³].
    fn mean_cube(self) -> f64 {
        match self {
            RadiusDistribution::Constant(r) => r * r * r,
            RadiusDistribution::Uniform { min, max } if max > min => {
                (max.powi(4) - min.powi(4)) / (4.0 * (max - min))
            }
            RadiusDistribution::Uniform { min, .. } => min * min * min,
        }
    }
}

/// One sphere, voxel units (centre in continuous coordinates: voxel i spans [i, i + 1)).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sphere {
    pub centre: [f64; 3],
    pub radius: f64,
}

/// A random sphere medium.
#[derive(Clone, Debug)]
pub struct SpherePack {
    pub mask: PoreMask,
    pub spheres: Vec<Sphere>,
    /// Solid fraction from the sphere volumes (non-overlapping pack) or 1 − exp(−n V)
    /// (Boolean model), as targeted.
    pub solid_fraction: f64,
    /// Solid voxels / all voxels.
    pub voxelised_solid_fraction: f64,
}

/// Random sequential addition of non-overlapping spheres, periodic in all three axes (a sphere
/// crossing a face reappears on the opposite face; overlap tests use the minimum image). Spheres
/// are drawn (radius from `radii`, centre uniform) and kept when they overlap no kept sphere,
/// until the sphere volume reaches `solid_fraction` of the box (the last sphere may overshoot by
/// one sphere volume). Errors when this stalls (RSA of equal spheres jams near 0.38): after
/// 200 000 consecutive rejections.
pub fn random_sphere_pack(
    dims: Dims,
    voxel_size: f64,
    solid_fraction: f64,
    radii: RadiusDistribution,
    seed: u64,
) -> Result<SpherePack, SyntheticError> {
    let (_, rmax) = check_random(dims, voxel_size, solid_fraction, radii)?;
    let box_volume = volume(dims) as f64;
    let expected = solid_fraction * box_volume / (4.0 / 3.0 * PI * radii.mean_cube());
    if expected > MAX_SPHERES as f64 {
        return Err(SyntheticError::TooManySpheres { count: expected });
    }
    let size = [dims[0] as f64, dims[1] as f64, dims[2] as f64];
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Neighbour grid with cells at least 2 rmax wide.
    let g: [usize; 3] = std::array::from_fn(|t| ((size[t] / (2.0 * rmax)).floor() as usize).max(1));
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); g[0] * g[1] * g[2]];
    let cell_of = |c: &[f64; 3]| -> [usize; 3] {
        std::array::from_fn(|t| (((c[t] / size[t]) * g[t] as f64) as usize).min(g[t] - 1))
    };
    let mut spheres: Vec<Sphere> = Vec::new();
    let mut solid = 0.0;
    let mut attempts: u64 = 0;
    let mut rejected_in_a_row = 0u32;
    while solid / box_volume < solid_fraction {
        attempts += 1;
        let r = radii.sample(&mut rng);
        let c = [
            rng.gen_range(0.0..size[0]),
            rng.gen_range(0.0..size[1]),
            rng.gen_range(0.0..size[2]),
        ];
        let cc = cell_of(&c);
        let mut neighbours: Vec<usize> = Vec::with_capacity(27);
        for dz in -1i64..=1 {
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let w =
                        |v: usize, d: i64, n: usize| (v as i64 + d).rem_euclid(n as i64) as usize;
                    let (x, y, z) = (w(cc[0], dx, g[0]), w(cc[1], dy, g[1]), w(cc[2], dz, g[2]));
                    neighbours.push(x + g[0] * (y + g[1] * z));
                }
            }
        }
        neighbours.sort_unstable();
        neighbours.dedup();
        let overlaps = neighbours.iter().any(|&cell| {
            grid[cell].iter().any(|&s| {
                let o = &spheres[s as usize];
                let mut d2 = 0.0;
                for t in 0..3 {
                    let mut d = c[t] - o.centre[t];
                    d -= size[t] * (d / size[t]).round();
                    d2 += d * d;
                }
                d2 < (r + o.radius) * (r + o.radius)
            })
        });
        if overlaps {
            rejected_in_a_row += 1;
            if rejected_in_a_row >= 200_000 {
                return Err(SyntheticError::Stalled {
                    reached: solid / box_volume,
                    target: solid_fraction,
                    attempts,
                });
            }
            continue;
        }
        rejected_in_a_row = 0;
        let [x, y, z] = cc;
        grid[x + g[0] * (y + g[1] * z)].push(spheres.len() as u32);
        spheres.push(Sphere {
            centre: c,
            radius: r,
        });
        solid += 4.0 / 3.0 * PI * r * r * r;
    }
    let mask = PoreMask::new(dims, voxel_size, paint_periodic(dims, &spheres));
    let voxelised = 1.0 - mask.porosity();
    Ok(SpherePack {
        mask,
        spheres,
        solid_fraction: solid / box_volume,
        voxelised_solid_fraction: voxelised,
    })
}

/// Boolean model of overlapping spherical grains, periodic in all three axes: centres uniform
/// (a Poisson process), radii from `radii`, with number density n from φ = exp(−n E[V]),
/// E[V] = (4/3)π E[r³], so the expected porosity is `porosity`. The sphere count is
/// round(n × box volume) rather than a Poisson draw.
pub fn boolean_spheres(
    dims: Dims,
    voxel_size: f64,
    porosity: f64,
    radii: RadiusDistribution,
    seed: u64,
) -> Result<SpherePack, SyntheticError> {
    if !(porosity > 0.0 && porosity < 1.0) {
        return Err(SyntheticError::NotAFraction {
            what: "porosity",
            value: porosity,
        });
    }
    check_random(dims, voxel_size, 1.0 - porosity, radii)?;
    let size = [dims[0] as f64, dims[1] as f64, dims[2] as f64];
    let mean_volume = 4.0 / 3.0 * PI * radii.mean_cube();
    let density = -porosity.ln() / mean_volume;
    let expected = density * volume(dims) as f64;
    if expected > MAX_SPHERES as f64 {
        return Err(SyntheticError::TooManySpheres { count: expected });
    }
    let count = expected.round() as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let spheres: Vec<Sphere> = (0..count)
        .map(|_| {
            let radius = radii.sample(&mut rng);
            let centre = [
                rng.gen_range(0.0..size[0]),
                rng.gen_range(0.0..size[1]),
                rng.gen_range(0.0..size[2]),
            ];
            Sphere { centre, radius }
        })
        .collect();
    let mask = PoreMask::new(dims, voxel_size, paint_periodic(dims, &spheres));
    let voxelised = 1.0 - mask.porosity();
    Ok(SpherePack {
        mask,
        spheres,
        solid_fraction: 1.0 - porosity,
        voxelised_solid_fraction: voxelised,
    })
}

fn check_random(
    dims: Dims,
    voxel_size: f64,
    solid_fraction: f64,
    radii: RadiusDistribution,
) -> Result<(f64, f64), SyntheticError> {
    positive("voxel size", voxel_size)?;
    for d in dims {
        positive("box side", d as f64)?;
    }
    checked_dims(dims)?;
    if !(solid_fraction > 0.0 && solid_fraction < 1.0) {
        return Err(SyntheticError::NotAFraction {
            what: "solid fraction",
            value: solid_fraction,
        });
    }
    let (lo, hi) = radii.check()?;
    let side = *dims.iter().min().unwrap_or(&0);
    if 2.0 * hi >= side as f64 {
        return Err(SyntheticError::SphereTooLarge {
            diameter: 2.0 * hi,
            side,
        });
    }
    Ok((lo, hi))
}

/// Pore mask with every voxel whose centre lies in a sphere (periodic images) set solid.
/// Spheres must be smaller than the box (checked by the callers), so each voxel sees at most
/// one image of each sphere. Parallel over z slices; each slice scans the spheres it meets.
fn paint_periodic(dims: Dims, spheres: &[Sphere]) -> Vec<bool> {
    let [nx, ny, nz] = dims;
    let mut pore = vec![true; volume(dims)];
    let wrap = |d: f64, n: usize| d - n as f64 * (d / n as f64).round();
    // Spheres bucketed by the z slices they cover.
    let mut by_slice: Vec<Vec<u32>> = vec![Vec::new(); nz];
    for (s, sp) in spheres.iter().enumerate() {
        let lo = (sp.centre[2] - sp.radius - 0.5).floor() as i64;
        let hi = (sp.centre[2] + sp.radius - 0.5).ceil() as i64;
        for k in lo..=hi {
            by_slice[k.rem_euclid(nz as i64) as usize].push(s as u32);
        }
    }
    pore.par_chunks_mut(nx * ny)
        .zip(by_slice.par_iter())
        .enumerate()
        .for_each(|(k, (slice, list))| {
            for &s in list {
                let sp = &spheres[s as usize];
                let dz = wrap(k as f64 + 0.5 - sp.centre[2], nz);
                let rem_z = sp.radius * sp.radius - dz * dz;
                if rem_z < 0.0 {
                    continue;
                }
                let ry = rem_z.sqrt();
                let j0 = (sp.centre[1] - ry - 0.5).floor() as i64;
                let j1 = (sp.centre[1] + ry - 0.5).ceil() as i64;
                for jj in j0..=j1 {
                    let j = jj.rem_euclid(ny as i64) as usize;
                    let dy = wrap(j as f64 + 0.5 - sp.centre[1], ny);
                    let rem_y = rem_z - dy * dy;
                    if rem_y < 0.0 {
                        continue;
                    }
                    let rx = rem_y.sqrt();
                    let i0 = (sp.centre[0] - rx - 0.5).floor() as i64;
                    let i1 = (sp.centre[0] + rx - 0.5).ceil() as i64;
                    for ii in i0..=i1 {
                        let i = ii.rem_euclid(nx as i64) as usize;
                        let dx = wrap(i as f64 + 0.5 - sp.centre[0], nx);
                        if dx * dx <= rem_y {
                            slice[i + nx * j] = false;
                        }
                    }
                }
            }
        });
    pore
}

fn positive(what: &'static str, value: f64) -> Result<(), SyntheticError> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(SyntheticError::NotPositive { what, value })
    }
}

fn checked_dims(dims: Dims) -> Result<Dims, SyntheticError> {
    let n = dims
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .ok_or(SyntheticError::TooLarge { dims })?;
    if n > MAX_VOXELS {
        return Err(SyntheticError::TooLarge { dims });
    }
    Ok(dims)
}

/// x-fastest mask from a per-voxel predicate, parallel over z slices.
fn fill(dims: Dims, pore: impl Fn(usize, usize, usize) -> bool + Sync) -> Vec<bool> {
    let [nx, ny, _] = dims;
    let mut out = vec![false; volume(dims)];
    if nx * ny == 0 {
        return out;
    }
    out.par_chunks_mut(nx * ny)
        .enumerate()
        .for_each(|(k, slice)| {
            for j in 0..ny {
                for i in 0..nx {
                    slice[i + nx * j] = pore(i, j, k);
                }
            }
        });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattices_hit_their_solid_fraction() {
        for lattice in [
            Lattice::SimpleCubic,
            Lattice::BodyCentredCubic,
            Lattice::FaceCentredCubic,
        ] {
            for c in [0.027, 0.125, 0.343, 0.5] {
                let a = sphere_array(lattice, c, 30, 2, 1e-6).unwrap();
                let err = (a.voxelised_solid_fraction - c).abs();
                println!(
                    "{} c {c}: voxelised {:.5}",
                    lattice.name(),
                    a.voxelised_solid_fraction
                );
                assert!(
                    err < 0.01,
                    "{} c {c}: {}",
                    lattice.name(),
                    a.voxelised_solid_fraction
                );
            }
            let lim = lattice.touching_solid_fraction();
            assert!(matches!(
                sphere_array(lattice, lim + 1e-3, 20, 1, 1e-6),
                Err(SyntheticError::AboveTouching { .. })
            ));
        }
        let a = sphere_array(Lattice::SimpleCubic, 0.125, 20, 2, 1e-6).unwrap();
        let m = &a.mask;
        // The cell centre is solid, the cell corner is pore.
        assert!(!m.is_pore(10, 10, 10));
        assert!(m.is_pore(0, 0, 0));
        assert_eq!(m.dims, [40, 40, 40]);
        assert!(sphere_array(Lattice::SimpleCubic, 1.5, 20, 2, 1e-6).is_err());
        assert!(sphere_array(Lattice::SimpleCubic, 0.1, 0, 2, 1e-6).is_err());
    }

    #[test]
    fn ducts_tubes_channels() {
        let d = square_duct(4, 10, 1e-6).unwrap();
        assert_eq!(d.dims, [10, 6, 6]);
        assert_eq!(d.porosity(), 16.0 / 36.0);
        assert!(d.is_pore(0, 1, 4) && !d.is_pore(0, 0, 2) && !d.is_pore(9, 5, 2));
        let t = circular_tube(10.0, 4, 1e-6).unwrap();
        let area = t.pore.iter().filter(|&&p| p).count() as f64 / 4.0;
        assert!((area - PI * 100.0).abs() / (PI * 100.0) < 0.02, "{area}");
        assert!(!t.is_pore(0, 0, 0));
        let c = plane_channel(5, 8, 3, 1e-6).unwrap();
        assert_eq!(c.dims, [8, 7, 3]);
        assert!(!c.is_pore(3, 0, 1) && c.is_pore(3, 1, 1) && c.is_pore(3, 5, 1));
        assert!(!c.is_pore(3, 6, 1));
        assert!(square_duct(0, 10, 1e-6).is_err());
        assert!(circular_tube(f64::NAN, 10, 1e-6).is_err());
        assert!(plane_channel(3, 3, 3, -1.0).is_err());
    }

    #[test]
    fn random_pack_is_deterministic_and_non_overlapping() {
        let dims = [60, 60, 60];
        let p = random_sphere_pack(dims, 1e-6, 0.3, RadiusDistribution::Constant(6.0), 7).unwrap();
        let q = random_sphere_pack(dims, 1e-6, 0.3, RadiusDistribution::Constant(6.0), 7).unwrap();
        assert_eq!(p.spheres, q.spheres);
        assert_eq!(p.mask, q.mask);
        let r = random_sphere_pack(dims, 1e-6, 0.3, RadiusDistribution::Constant(6.0), 8).unwrap();
        assert_ne!(p.spheres, r.spheres);
        for (a, s) in p.spheres.iter().enumerate() {
            for o in &p.spheres[a + 1..] {
                let mut d2 = 0.0;
                for t in 0..3 {
                    let mut d = s.centre[t] - o.centre[t];
                    d -= 60.0 * (d / 60.0).round();
                    d2 += d * d;
                }
                assert!(d2 >= 144.0 - 1e-9);
            }
        }
        println!(
            "RSA: target 0.3, spheres {:.4}, voxelised {:.4}",
            p.solid_fraction, p.voxelised_solid_fraction
        );
        assert!(p.solid_fraction >= 0.3 && p.solid_fraction < 0.31);
        assert!((p.voxelised_solid_fraction - p.solid_fraction).abs() < 0.01);
        let u = random_sphere_pack(
            dims,
            1e-6,
            0.25,
            RadiusDistribution::Uniform { min: 3.0, max: 8.0 },
            1,
        )
        .unwrap();
        assert!((u.voxelised_solid_fraction - u.solid_fraction).abs() < 0.01);
        assert!(matches!(
            random_sphere_pack(
                [30, 30, 30],
                1e-6,
                0.6,
                RadiusDistribution::Constant(4.0),
                1
            ),
            Err(SyntheticError::Stalled { .. })
        ));
        assert!(
            random_sphere_pack(dims, 1e-6, 0.3, RadiusDistribution::Constant(30.0), 1).is_err()
        );
    }

    #[test]
    fn boolean_model_porosity() {
        for (phi, radii) in [
            (0.2, RadiusDistribution::Constant(5.0)),
            (0.5, RadiusDistribution::Uniform { min: 3.0, max: 7.0 }),
        ] {
            let b = boolean_spheres([80, 80, 80], 1e-6, phi, radii, 3).unwrap();
            let got = b.mask.porosity();
            println!("Boolean: target {phi}, voxelised porosity {got:.4}");
            assert!((got - phi).abs() < 0.02, "{phi}: {got}");
        }
        assert!(
            boolean_spheres([8, 8, 8], 1e-6, 1.0, RadiusDistribution::Constant(1.0), 1).is_err()
        );
    }
}
