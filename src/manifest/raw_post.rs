//! The `post` section: how a run's records are post-processed, and the core of the core-scale
//! prediction.

use super::quantity::{Length, Velocity};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Post-processing of the records (all optional).
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PostSection {
    /// Slices of the retention profile σ(x) along the flow axis. Default 10.
    #[serde(default = "default_slices")]
    pub slices: usize,
    /// Bins of injected pore volumes in the effluent history. Default 20.
    #[serde(default = "default_effluent_bins")]
    pub effluent_bins: usize,
    /// Windows of injected volume over which λ(σ) is measured. Default 5.
    #[serde(default = "default_windows")]
    pub windows: usize,
    /// Length of the core in the core-scale prediction. Default "5 cm".
    #[serde(default = "default_core_length")]
    pub core_length: Length,
    /// Darcy velocity of the core flood. Default: the run's `coupling.darcy_velocity`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub core_darcy_velocity: Option<Velocity>,
    /// Pore volumes of suspension injected into the core. Default 5.
    #[serde(default = "default_core_pore_volumes")]
    pub core_pore_volumes: f64,
    /// Grid cells of the deep-bed filtration solver along the core. Default 200.
    #[serde(default = "default_core_cells")]
    pub core_cells: usize,
}

impl Default for PostSection {
    fn default() -> Self {
        PostSection {
            slices: default_slices(),
            effluent_bins: default_effluent_bins(),
            windows: default_windows(),
            core_length: default_core_length(),
            core_darcy_velocity: None,
            core_pore_volumes: default_core_pore_volumes(),
            core_cells: default_core_cells(),
        }
    }
}

fn default_slices() -> usize {
    10
}
fn default_effluent_bins() -> usize {
    20
}
fn default_windows() -> usize {
    5
}
fn default_core_length() -> Length {
    Length::default_of("5 cm")
}
fn default_core_pore_volumes() -> f64 {
    5.0
}
fn default_core_cells() -> usize {
    200
}
