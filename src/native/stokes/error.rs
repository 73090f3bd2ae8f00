//! Errors of the voxel Stokes solver.

use thiserror::Error;

/// Why a Stokes solve could not produce a field.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StokesError {
    /// The mask, the parameters or the warm start do not describe a solvable problem.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// No face-connected pore path joins the inlet to the outlet (or, for a periodic body force,
    /// no pore cluster wraps around the periodic axis).
    #[error(
        "no percolating pore path along {axis}: {pore} pore voxels, none connects {what}; \
         nothing can flow (k = 0)"
    )]
    NotPercolating {
        axis: String,
        pore: usize,
        what: String,
    },
    /// The iteration produced a non-finite number or the preconditioner lost definiteness.
    #[error("numerical breakdown after {iterations} iterations: {reason}")]
    Breakdown { iterations: usize, reason: String },
}
