//! Whether a scene needs the wall correction of the drag (`particles.near_wall`).
//!
//! Stokes drag 6πμa(v − u) holds far from walls. A sphere whose centre is h from a plane wall,
//! moving parallel to it, feels the Faxén drag F/F₀ = [1 − 9/16 λ + 1/8 λ³ − 45/256 λ⁴ −
//! 1/16 λ⁵]⁻¹ with λ = a/h (Happel & Brenner 1965, eq. 7-4.28; `drag::faxen_factor`): 1.39 at a
//! gap of one radius (h = 2a), 1.16 at h = 4a, 3.08 in contact. The correction matters for
//! capture when the particles spend a good part of their travel within a radius of a wall, which
//! is a property of the pore space seen at the particle's size.
//!
//! The measure used: of the pore volume a particle centre can reach (signed distance to the
//! solid φ ≥ a, the image's own distance map: φ = (d − ½) voxels, d to the nearest solid voxel
//! centre, the walls `inspect`'s percolation diameter uses), the fraction where the gap φ − a
//! is below one radius (φ < 2a). `auto` switches the correction on above
//! [`NEAR_WALL_FRACTION`]. It is a volume fraction, not a flux-weighted one: particles that
//! are captured are exactly those that are carried into the slow near-wall layers, so the
//! layers count by their volume.

use super::drag::faxen_factor;
use super::params::SizeDistribution;

/// Near-wall volume fraction above which `auto` switches the Faxén correction on: one tenth of
/// the reachable volume at a drag at least 1.39 times Stokes's.
pub const NEAR_WALL_FRACTION: f64 = 0.1;

/// `particles.near_wall`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NearWall {
    /// Stokes drag everywhere.
    None,
    /// Faxén's wall correction with the centre–wall distance φ.
    Faxen,
    /// Faxén when the near-wall fraction exceeds [`NEAR_WALL_FRACTION`].
    Auto,
}

/// What a run (and `plan`) decided, with the number behind it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct NearWallChoice {
    /// The manifest's setting: "none", "faxen" or "auto".
    pub setting: &'static str,
    /// Whether the Faxén correction is on.
    pub faxen: bool,
    /// Fraction of the reachable pore volume within one radius of a wall (None: no pore voxel
    /// can hold the particle centre).
    pub near_wall_fraction: Option<f64>,
    /// The particle radius the fraction is for, m.
    pub radius_m: f64,
    pub decision: String,
}

/// The radius the near-wall fraction is taken at: half the geometric mean of the smallest and
/// largest diameter (the median of a lognormal), m.
pub fn near_wall_radius(sizes: &SizeDistribution) -> f64 {
    let (lo, hi) = sizes.range();
    0.5 * (lo * hi).sqrt()
}

/// Fraction of the reachable volume (φ ≥ a) where φ < 2a, from the pore distance map
/// `distance_voxels` (voxel units from each pore voxel centre to the nearest solid voxel
/// centre; solid voxels 0) of voxels of edge `voxel_size` (m), for radius `a` (m). `None` when
/// no voxel is reachable.
pub fn near_wall_fraction(distance_voxels: &[f32], voxel_size: f64, a: f64) -> Option<f64> {
    let (mut reach, mut near) = (0usize, 0usize);
    for &d in distance_voxels {
        if d <= 0.0 {
            continue;
        }
        let phi = (f64::from(d) - 0.5) * voxel_size;
        if phi >= a {
            reach += 1;
            if phi < 2.0 * a {
                near += 1;
            }
        }
    }
    (reach > 0).then(|| near as f64 / reach as f64)
}

/// The decision for `setting` given the near-wall `fraction` at radius `a` (m).
pub fn choose_near_wall(setting: NearWall, fraction: Option<f64>, a: f64) -> NearWallChoice {
    let at_gap = faxen_factor(a, 2.0 * a);
    let share = match fraction {
        Some(f) => format!(
            "{:.0} % of the volume a particle centre can reach is within one radius of a wall (drag there ≥ {at_gap:.2} × Stokes)",
            100.0 * f
        ),
        None => "no pore voxel can hold a particle centre".to_string(),
    };
    let (name, faxen, decision) = match setting {
        NearWall::None => (
            "none",
            false,
            format!("Stokes drag everywhere (near_wall: none); {share}"),
        ),
        NearWall::Faxen => (
            "faxen",
            true,
            format!("Faxén wall correction on (near_wall: faxen); {share}"),
        ),
        NearWall::Auto => match fraction {
            Some(f) if f > NEAR_WALL_FRACTION => (
                "auto",
                true,
                format!(
                    "Faxén wall correction on: {share}, above {:.0} %",
                    100.0 * NEAR_WALL_FRACTION
                ),
            ),
            _ => (
                "auto",
                false,
                format!(
                    "Stokes drag: {share}, at most {:.0} %",
                    100.0 * NEAR_WALL_FRACTION
                ),
            ),
        },
    };
    NearWallChoice {
        setting: name,
        faxen,
        near_wall_fraction: fraction,
        radius_m: a,
        decision,
    }
}
