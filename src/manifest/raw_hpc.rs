//! The optional `hpc` section: resources of the SLURM jobs `poretrap export` writes.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Resources and environment of a batch job (SLURM).
#[derive(Clone, Debug, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HpcSection {
    /// Nodes per job (`--nodes`). Default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nodes: Option<u32>,
    /// Tasks (MPI ranks) per job (`--ntasks`). Default: flow.processes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tasks: Option<u32>,
    /// CPUs per task (`--cpus-per-task`, rayon threads of the native solvers). Default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpus_per_task: Option<u32>,
    /// Wall-time limit (`--time`) as SLURM writes it: "MM", "HH:MM:SS" or "D-HH:MM:SS".
    /// Default "01:00:00".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<String>,
    /// Partition (`--partition`). Default: the cluster's default partition.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub partition: Option<String>,
    /// Account charged (`--account`). Default: the user's default account.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub account: Option<String>,
    /// Environment modules loaded before the run (`module load NAME` each), e.g. "openmpi".
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub modules: Vec<String>,
    /// Shell lines run before the run, e.g. "export PATH=$HOME/bin:$PATH".
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub env: Vec<String>,
}
