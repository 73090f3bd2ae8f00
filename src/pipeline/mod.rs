//! The run pipeline: image → pore space → flow → particles → post-processing, driven by a [`Plan`].

pub mod plan;

pub use plan::Plan;
