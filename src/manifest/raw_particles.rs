//! The `particles` and `coupling` sections: what is injected and how the particle and flow
//! solvers are coupled.

use super::quantity::{Density, Fraction, Length, Modulus, Time, Velocity};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Which particle solver moves the particles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema, Default)]
#[serde(rename_all = "lowercase")]
pub enum ParticleSolverName {
    /// The built-in DEM with exact Stokes drag (the default).
    #[default]
    Native,
    /// LIGGGHTS 3.8.0 through libliggghts.so.3 (Debian: liggghts, libliggghts-dev), with the
    /// drag exchanged every coupling interval; its deck stays in `cases/liggghts/`.
    Liggghts,
}

/// The wall mesh LIGGGHTS is given.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema, Default)]
#[serde(rename_all = "lowercase")]
pub enum LiggghtsWallsName {
    /// The native DEM's wall (zero level set of its signed distance, marching cubes), decimated
    /// to within 0.1 voxel of it (the default).
    #[default]
    Surface,
    /// The voxel staircase (every pore/solid voxel face; coplanar faces merged).
    Voxel,
}

/// The wall correction of the drag (`native::dem::near_wall`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema, Default)]
#[serde(rename_all = "lowercase")]
pub enum NearWallName {
    /// Faxén's correction when more than a tenth of the volume a particle centre can reach is
    /// within one radius of a wall (`poretrap plan` prints the fraction); the default.
    #[default]
    Auto,
    /// Stokes drag everywhere.
    None,
    /// Faxén's correction with the centre–wall distance (native DEM only).
    Faxen,
}

/// The injected particles.
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ParticlesSection {
    /// native (default) or liggghts.
    #[serde(default)]
    pub solver: ParticleSolverName,
    /// With `solver: liggghts`: its wall mesh, surface (default) or voxel.
    #[serde(default)]
    pub liggghts_walls: LiggghtsWallsName,
    /// Particle diameter (the median when `diameter_sigma_ln` is set), e.g. "10 um". Required
    /// unless `size_classes` is set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diameter: Option<Length>,
    /// A discrete size distribution instead of `diameter`: classes of one diameter each, with
    /// the fraction of the injected particles (by number) in that class; the fractions sum to 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size_classes: Option<Vec<SizeClass>>,
    /// Standard deviation of ln d for a lognormal size distribution; absent: one size.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diameter_sigma_ln: Option<f64>,
    /// Particle density. Default "2650 kg/m3" (quartz).
    #[serde(default = "default_particle_density")]
    pub density: Density,
    /// Injected volume concentration c, e.g. "0.5 %".
    pub concentration: Fraction,
    /// Young's modulus used for contacts, reduced from the real ~70 GPa so the contact step is
    /// affordable (PHYSICS.md §4). Default "5 MPa".
    #[serde(default = "default_modulus")]
    pub youngs_modulus: Modulus,
    /// Poisson's ratio. Default 0.3.
    #[serde(default = "default_poisson")]
    pub poisson: f64,
    /// Coefficient of restitution. Default 0.5.
    #[serde(default = "default_restitution")]
    pub restitution: f64,
    /// Coulomb friction coefficient. Default 0.5.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// Gravity along −z (9.81 m/s²) with buoyancy. Default true.
    #[serde(default = "default_true")]
    pub gravity: bool,
    /// The native DEM's contact step δt as a fraction of the shortest contact time
    /// (min of Rayleigh and Hertz times, PHYSICS.md §4); `poretrap plan` prints the step it
    /// gives, `poretrap convergence --study dem-step` refines it. Default 0.15.
    #[serde(default = "default_contact_step_fraction")]
    pub contact_step_fraction: f64,
    /// The particles' walls on a grid this many times finer than the image (1 to 8), built from
    /// the flow's pore surface (`flow.surface`) so that particles near the voxel size do not rest
    /// on the voxel staircase; 1 is the image grid itself. Absent: the refinement the straining
    /// threshold is reported at (4, less where the fine grid would exceed 2²⁸ voxels, 1 GiB),
    /// so that the walls are the geometry `inspect` and `plan` report; results.json reports it as
    /// `filtration.work.wall_refine`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_refine: Option<usize>,
    /// Wall correction of the drag: "auto" (default), "none" or "faxen" (Faxén's parallel-wall
    /// law with the centre–wall distance; native DEM only).
    #[serde(default)]
    pub near_wall: NearWallName,
}

fn default_contact_step_fraction() -> f64 {
    crate::native::dem::DemParams::default().contact_step_fraction
}

/// One class of a discrete size distribution.
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SizeClass {
    /// Diameter of the particles of this class, e.g. "2 um".
    pub diameter: Length,
    /// Fraction of the injected particles, by number, in this class (0 to 1).
    pub number_fraction: f64,
}

fn default_particle_density() -> Density {
    Density::default_of("2650 kg/m3")
}
fn default_modulus() -> Modulus {
    Modulus::default_of("5 MPa")
}
fn default_poisson() -> f64 {
    0.3
}
fn default_restitution() -> f64 {
    0.5
}
fn default_friction() -> f64 {
    0.5
}
fn default_true() -> bool {
    true
}

/// How the flow and the particles are advanced together.
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CouplingSection {
    /// Darcy (superficial) velocity of the injection, constant rate: the Stokes field is scaled
    /// to it. Default "0.1 mm/s".
    #[serde(default = "default_darcy_velocity")]
    pub darcy_velocity: Velocity,
    /// Pore volumes of suspension to inject. Default 1.
    #[serde(default = "default_pore_volumes")]
    pub pore_volumes: f64,
    /// Coupling interval: particles advance this long between exchanges. Default: 1/50 of
    /// the time to inject one pore volume.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interval: Option<Time>,
    /// Retained particle volume, as a fraction of the pore volume, that triggers painting the
    /// retained particles into the pore space and re-solving the flow. Default 0.001.
    #[serde(default = "default_flow_update")]
    pub flow_update: f64,
}

impl Default for CouplingSection {
    fn default() -> Self {
        CouplingSection {
            darcy_velocity: default_darcy_velocity(),
            pore_volumes: default_pore_volumes(),
            interval: None,
            flow_update: default_flow_update(),
        }
    }
}

fn default_darcy_velocity() -> Velocity {
    Velocity::default_of("0.1 mm/s")
}
fn default_pore_volumes() -> f64 {
    1.0
}
fn default_flow_update() -> f64 {
    1e-3
}
