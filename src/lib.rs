//! poretrap: pore-scale simulation of particle filtration in rocks, from a microCT image to the
//! deep-bed filtration coefficient λ(σ) and the damage coefficient β.

pub mod doctor;
pub mod foam;
pub mod geom;
pub mod image;
pub mod manifest;
pub mod mesh;
pub mod native;
pub mod pipeline;
pub mod post;
pub mod proc;
pub mod progress;
pub mod units;
