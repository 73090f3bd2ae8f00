//! The run pipeline: image → pore space → flow → particles → post-processing, driven by a [`Plan`].

pub mod checkpoint;
pub mod compare;
pub mod constitutive;
pub mod convergence;
pub mod export;
pub mod flow_stage;
pub mod flow_vti;
pub mod inspect;
pub mod load;
pub mod output;
pub mod particle_frames;
pub mod particle_stage;
pub mod plan;
pub mod post_stage;
pub mod provenance;
pub mod resolution;
pub mod run;
pub mod run_checks;
pub mod run_folder;
pub mod scene_bounds;
pub mod scene_plan;
pub mod sweep;

pub use plan::Plan;
