//! Native DEM: spheres in Stokes flow inside the pore space of a voxel image.
//!
//! Hertz–Mindlin (or linear) contacts with Coulomb friction and restitution-calibrated damping,
//! walls from the interpolated signed distance of the solid phase, gravity and buoyancy, Stokes
//! drag integrated exactly over each step, optional Faxén correction, injection at the inlet,
//! capture detection (straining, bridging, deposition) and release. Pure numerics, no I/O.
//!
//! Time stepping models only what the scene needs (see `step.rs`): every macro step H is set by
//! the flow (and capped at `max_substeps` contact steps); a particle nothing can touch within H
//! takes one exact drag step; a particle near a wall or resting obstacle is advanced alone with
//! adaptive steps (long drag steps while the gap allows, contact steps while touching, sized by
//! the contact itself: a few δt for gentle contacts, δt for impacts; a particle pressed onto a
//! grain by the drag rolls or slides at its quasi-static steady state with steps set by the
//! flow and the wall's shape, see `rolling.rs`); only moving
//! particles that may touch each other are sub-cycled together; retained particles are frozen
//! until `Dem::release_check` finds the flow around them changed.
//!
//! δt is `contact_step_fraction` (0.15) of min(Rayleigh time, Hertz time) of the smallest
//! particle pair, with the (reduced, reported) Young's modulus in `DemParams`. Contact steps
//! are velocity Verlet with drag-exact kicks: the contact force is held constant over each
//! half-kick inside the exponential drag solution, so τ_p ≪ δt stays stable.

mod capture;
mod cells;
mod cluster_glide;
mod contact;
mod drag;
mod error;
mod inject;
mod integrate;
mod near_wall;
mod params;
mod rolling;
mod scene;
mod state;
mod step;
mod stepsize;
#[cfg(test)]
mod tests;
mod walls;

pub use capture::{
    approach_flow, assess, classify, clearance_disk, downstream_clearance, probe_directions,
    released, wall_contact_normals, Arrest, CaptureProbe,
};
pub use cells::CellList;
pub use contact::{
    calibrate_gamma, contact_step, hertz_time, rayleigh_time, restitution_of, ContactLaw,
};
pub use drag::{
    drag_coefficient, faxen_factor, response_time, rotational_response_time, settling_velocity,
};
pub use error::DemError;
pub use inject::{Injector, InjectorProgress};
pub use near_wall::{
    choose_near_wall, near_wall_fraction, near_wall_radius, NearWall, NearWallChoice,
    NEAR_WALL_FRACTION,
};
pub use params::{CaptureParams, ContactModel, DemParams, Scheme, SizeDistribution};
pub use rolling::{steady_glide, Glide};
pub use scene::{scene_numbers, Choice, SceneInputs, SceneNumbers};
pub use state::{EventKind, Mechanism, ParticleEvent, ParticleSet, ParticleState, Spring, WALL};
pub use step::{Dem, StepStats};
pub use walls::{wall_mask, wall_refinement, WallField};

/// Fluid velocity field the particles move in (the flow solver's result, or an analytic field).
pub trait FluidVelocity: Sync {
    /// Velocity, m/s, at a point x, m.
    fn velocity(&self, x: [f64; 3]) -> [f64; 3];
}
