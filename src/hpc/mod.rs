//! HPC: self-contained case folders and SLURM job scripts. poretrap schedules nothing itself:
//! `poretrap export` writes one folder per variant (plan.yaml, the image, an OpenFOAM case
//! where OpenFOAM runs, `run.sh` and `job.sbatch`) and, for a sweep, a job array over them;
//! `poretrap collect` gathers their results.json files into one table.

pub mod collect;
pub mod slurm;
pub mod sweep;

/// Resources and environment of one batch job (the manifest's `hpc` section, defaults filled).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct JobResources {
    pub nodes: u32,
    /// MPI ranks (`--ntasks`); at least flow.processes.
    pub tasks: u32,
    pub cpus_per_task: u32,
    /// SLURM time limit text, e.g. "01:00:00".
    pub time: String,
    pub partition: Option<String>,
    pub account: Option<String>,
    /// `module load` names.
    pub modules: Vec<String>,
    /// Shell lines run before poretrap.
    pub env: Vec<String>,
}

/// What the scripts of one case folder need to know.
#[derive(Clone, Debug)]
pub struct JobSpec {
    /// The manifest's name.
    pub name: String,
    /// Folder name inside a sweep (v000, ...) and the swept (key, value) pairs; `None` for a
    /// single export.
    pub variant: Option<(String, Vec<(String, String)>)>,
    pub resources: JobResources,
    /// MPI ranks of OpenFOAM (flow.processes).
    pub processes: usize,
    /// Folders of the OpenFOAM cases written beside the scripts (empty: native flow).
    pub openfoam_cases: Vec<String>,
}

/// Folder name of variant `index` of a sweep.
pub fn variant_folder(index: usize) -> String {
    format!("v{index:03}")
}
