//! The built-in solvers: voxel Stokes flow and the Stokes-drag DEM. Pure numerics, no I/O.

pub mod dem;
pub mod stokes;
