//! poretrap: pore-scale simulation of particle filtration in rocks, from a microCT image to the
//! deep-bed filtration coefficient λ(σ) and the damage coefficient β.

// Index loops over small fixed stencils (6 faces, 3 components) read as the equations do.
#![allow(clippy::needless_range_loop)]

pub mod coupling;
pub mod doctor;
pub mod fault;
pub mod foam;
pub mod geom;
pub mod hpc;
pub mod image;
pub mod liggghts;
pub mod manifest;
pub mod mesh;
pub mod native;
pub mod pipeline;
pub mod post;
pub mod proc;
pub mod progress;
pub mod units;
