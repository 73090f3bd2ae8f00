//! Post-processing: from deposition records to λ, λ(σ), β, and a core-scale prediction.

pub mod dbf_analytic;
pub mod dbf_solver;
pub mod fit;
pub mod lambda;
pub mod plots;
pub mod vtk_field;
