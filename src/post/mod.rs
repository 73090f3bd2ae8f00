//! Post-processing: from deposition records to λ, λ(σ), β, and a core-scale prediction.

pub mod analysis;
pub mod charts;
pub mod compare;
pub mod compare_series;
pub mod convergence;
pub mod dbf_analytic;
pub mod dbf_solver;
pub mod fit;
pub mod found;
pub mod history;
pub mod lambda;
pub mod plots;
pub mod records;
pub mod report;
pub mod sample;
pub mod vtk_field;
#[cfg(test)]
pub(crate) mod vtk_field_check;
pub mod vtk_polydata;
pub mod windows;
