//! Post-processing: from deposition records to λ, λ(σ), β, and a core-scale prediction.

pub mod agreement;
pub mod analysis;
pub mod charts;
pub mod closure;
pub mod compare;
pub mod compare_series;
pub mod constitutive;
pub mod constitutive_report;
pub mod constitutive_verdict;
pub mod convergence;
pub mod dbf_analytic;
pub mod dbf_solver;
pub mod fit;
pub mod flow_report;
pub mod found;
pub mod history;
pub mod lambda;
pub mod overdispersion;
pub mod path_length;
pub mod plots;
pub mod poisson;
pub mod profile_scatter;
pub mod rate_estimate;
pub mod records;
pub mod report;
pub mod sample;
pub mod student_t;
pub mod travel;
pub mod vtk_field;
#[cfg(test)]
pub(crate) mod vtk_field_check;
pub mod vtk_polydata;
pub mod windows;
