//! The `output` section: which of the large optional outputs a run writes, and how.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A cell array of vtk/flow_<axis>.vti.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum FlowFieldName {
    /// `U`: velocity at voxel centres, m/s (native: the mean of the two faces of each
    /// component), 0 in solid.
    Velocity,
    /// `p`: pressure, Pa, 0 in solid (native solver only; OpenFOAM's stays in its case).
    Pressure,
    /// `fluid`: 1 in the percolating pore voxels the flow was solved in, 0 elsewhere.
    Fluid,
}

/// How the binary data of the .vti files is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema, Default)]
#[serde(rename_all = "lowercase")]
pub enum VtkCompressionName {
    /// zlib blocks (ParaView reads them as written by VTK itself): solid voxels cost almost
    /// nothing. The default.
    #[default]
    Zlib,
    /// Uncompressed: 4 bytes per value per voxel of the image (a 400³ image with U, p and
    /// fluid: 1.3 GB), written a little faster.
    None,
}

/// Optional outputs (all optional).
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Arrays of vtk/flow_<axis>.vti, in this order. Default [velocity, pressure, fluid]; `[]`
    /// writes no .vti. The file is written slice by slice from the solver's own field, so the
    /// choice changes the file's size and write time, not the run's memory.
    #[serde(default = "default_flow_fields")]
    pub flow_fields: Vec<FlowFieldName>,
    /// zlib (default) or none.
    #[serde(default)]
    pub vtk_compression: VtkCompressionName,
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection {
            flow_fields: default_flow_fields(),
            vtk_compression: VtkCompressionName::default(),
        }
    }
}

fn default_flow_fields() -> Vec<FlowFieldName> {
    vec![
        FlowFieldName::Velocity,
        FlowFieldName::Pressure,
        FlowFieldName::Fluid,
    ]
}
