//! Errors of the particle solver: invalid parameters and unusable inlets, with the offending value.

use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum DemError {
    /// A parameter is outside its valid range.
    #[error("invalid DEM parameter '{name}' = {value}: {why}")]
    InvalidParam {
        name: &'static str,
        value: f64,
        why: &'static str,
    },
    /// The inlet face has no pore voxel with inflow.
    #[error("inlet face {face} has no pore voxel with inflow (total flux {flux} m^3/s)")]
    NoInflow { face: String, flux: f64 },
    /// The pore mask has no voxels.
    #[error("empty pore mask (dims {dims:?})")]
    EmptyMask { dims: [usize; 3] },
    /// The pore mask cannot give a wall field (its voxels do not match its dims).
    #[error("pore mask unusable for walls: {0}")]
    BadMask(String),
}
