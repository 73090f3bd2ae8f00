//! The manifest file as written by a user: serde structs, every default named and documented.
//!
//! Serialising a parsed [`Manifest`] writes every default out, which is what `plan.yaml` holds.

use super::quantity::{Density, Length, Pressure, PressureGradient, Time, Viscosity};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The manifest version this poretrap reads.
pub const MANIFEST_VERSION: u32 = 1;

/// A poretrap run: which image, which physics, which solvers.
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Manifest format version; must be 1.
    pub version: u32,
    /// Name of the scene, used in reports and output file names.
    pub name: String,
    /// Seed of every random choice (injection positions, size draws, generators). Default 1.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// The microCT image and how to segment it.
    pub image: ImageSection,
    /// The flow problem. Default: native solver, x axis, 1 Pa, water.
    #[serde(default)]
    pub flow: FlowSection,
    /// Particles injected at the inlet; absent: a flow-only run (permeability).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub particles: Option<super::raw_particles::ParticlesSection>,
    /// Coupling of particles and flow (used with `particles`).
    #[serde(default)]
    pub coupling: super::raw_particles::CouplingSection,
    /// Post-processing of the records and the core of the core-scale prediction.
    #[serde(default)]
    pub post: super::raw_post::PostSection,
    /// Which large optional outputs (the .vti flow fields) are written, and how.
    #[serde(default)]
    pub output: super::raw_output::OutputSection,
    /// Batch-job resources for `poretrap export` (SLURM); absent: one node, flow.processes tasks.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hpc: Option<super::raw_hpc::HpcSection>,
    /// Wall-clock limit of every external solver step (each OpenFOAM program, each request to
    /// LIGGGHTS), e.g. "2 h"; a step past it is stopped with its process group and the run
    /// fails naming it. Absent: each step's estimated time × 10, at least 10 min. Between 1 s
    /// and 1e7 s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_time_limit: Option<Time>,
}

fn default_seed() -> u64 {
    1
}

/// Sample type of a raw image file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema, Default)]
#[serde(rename_all = "lowercase")]
pub enum SampleTypeName {
    #[default]
    U8,
    U16,
    F32,
}

/// Byte order of multi-byte samples in a raw file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema, Default)]
#[serde(rename_all = "lowercase")]
pub enum ByteOrderName {
    #[default]
    Little,
    Big,
}

/// Which side of a grey threshold is pore.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema, Default)]
#[serde(rename_all = "lowercase")]
pub enum PorePhase {
    /// Pore is at or below the threshold (pore is dark in attenuation images). The default.
    #[default]
    Dark,
    /// Pore is above the threshold.
    Bright,
}

/// A grey threshold: a number, or `otsu` to compute one from the histogram.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum Threshold {
    Value(f64),
    Method(ThresholdMethod),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum ThresholdMethod {
    Otsu,
}

impl<'de> Deserialize<'de> for Threshold {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = Threshold;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a grey value such as 87, or 'otsu'")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Threshold, E> {
                Ok(Threshold::Value(v))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Threshold, E> {
                Ok(Threshold::Value(v as f64))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Threshold, E> {
                Ok(Threshold::Value(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Threshold, E> {
                match v.trim() {
                    "otsu" => Ok(Threshold::Method(ThresholdMethod::Otsu)),
                    other => Err(E::custom(format!(
                        "expected a grey value such as 87, or 'otsu', got '{other}'"
                    ))),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// A sub-volume, in voxels of the stored image.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Crop {
    /// First voxel (x y z) of the box.
    pub origin: [usize; 3],
    /// Voxels of the box along x y z.
    pub size: [usize; 3],
}

/// The image: file, layout of raw files, voxel size, segmentation, crop.
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ImageSection {
    /// Image file, relative to the manifest's folder: .raw/.raw.gz (needs dims), .mhd/.mha,
    /// .tif/.tiff stack (one page per z slice), .vti/.vtk, or a .zip holding one of these.
    pub path: String,
    /// Voxels along x y z, x fastest on disk. Raw files only (other formats state it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dims: Option<[usize; 3]>,
    /// Sample type of a raw file. Default u8.
    #[serde(default)]
    pub sample_type: SampleTypeName,
    /// Byte order of a raw file with 16- or 32-bit samples. Default little.
    #[serde(default)]
    pub byte_order: ByteOrderName,
    /// Bytes to skip at the start of a raw file. Default 0.
    #[serde(default)]
    pub header_bytes: usize,
    /// Edge of a cubic voxel, e.g. "5.345 um". Required unless the file states it;
    /// when given it overrides the file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub voxel_size: Option<Length>,
    /// Sample value of pore voxels in a segmented image. Default 0 when no threshold is set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pore_label: Option<f64>,
    /// Grey threshold for unsegmented images: a number or `otsu`. Excludes pore_label.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub threshold: Option<Threshold>,
    /// Which side of the threshold is pore. Default dark (at or below the threshold).
    #[serde(default)]
    pub pore_phase: PorePhase,
    /// Sub-volume to keep, in stored voxels. Default: the whole image.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crop: Option<Crop>,
    /// Integer coarsening factor applied after the crop (a coarse voxel is pore when at least
    /// half of its voxels are). Default 1.
    #[serde(default = "default_downsample")]
    pub downsample: usize,
}

fn default_downsample() -> usize {
    1
}

/// Which flow solver runs the flow.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema, Default)]
#[serde(rename_all = "lowercase")]
pub enum FlowSolverName {
    /// The built-in voxel Stokes solver (the default).
    #[default]
    Native,
    /// OpenFOAM's simpleFoam on a mesh of the pore space.
    Openfoam,
}

/// How OpenFOAM's mesh of the pore space is made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema, Default)]
#[serde(rename_all = "lowercase")]
pub enum FlowMeshName {
    /// One hex cell per pore voxel (blockMesh + subsetMesh), the default and the reference.
    #[default]
    Voxel,
    /// gmsh tetrahedra inside the smoothed marching-cubes surface of the pore space.
    Gmsh,
}

/// The pore surface the flow sees.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema, Default)]
#[serde(rename_all = "snake_case")]
pub enum SurfaceName {
    /// The smoothed surface (`image::smooth::SURFACE_SMOOTHING_VOXELS`), walls inside the voxels.
    #[default]
    Smoothed,
    /// The voxel faces of the binary image.
    Staircase,
}

/// The native solver's no-slip closure at the walls.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema, Default)]
#[serde(rename_all = "snake_case")]
pub enum WallClosureName {
    /// Wall coefficients from the exact Poiseuille flow of the local rectangular gap: plane
    /// channels and ducts exact at any width, so 1-4-voxel throats are resolved at one cell per
    /// voxel (the default).
    #[default]
    LocalDuct,
    /// The standard ghost value (a linear profile to the wall): right for resolved boundary
    /// layers, far too conductive in throats a few voxels across (kept for comparison).
    Linear,
}

/// Flow axis, or `all` for the three diagonal permeabilities.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema, Default)]
#[serde(rename_all = "lowercase")]
pub enum AxisChoice {
    #[default]
    X,
    Y,
    Z,
    All,
}

/// Boundary condition on the faces parallel to the flow.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema, Default)]
#[serde(rename_all = "lowercase")]
pub enum SidesName {
    /// No-slip walls: a sample sealed in a core holder (the default).
    #[default]
    Wall,
    /// Free-slip symmetry planes: a cell cut out of a mirror-symmetric medium.
    Symmetry,
    /// Periodic: a cell cut out of a periodic medium.
    Periodic,
}

/// Fluid properties.
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FluidSection {
    /// Dynamic viscosity. Default "1 mPa s" (water at 20 °C).
    #[serde(default = "default_viscosity")]
    pub viscosity: Viscosity,
    /// Density. Default "1000 kg/m3".
    #[serde(default = "default_density")]
    pub density: Density,
}

impl Default for FluidSection {
    fn default() -> Self {
        FluidSection {
            viscosity: default_viscosity(),
            density: default_density(),
        }
    }
}

fn default_viscosity() -> Viscosity {
    Viscosity::default_of("1 mPa s")
}

fn default_density() -> Density {
    Density::default_of("1000 kg/m3")
}

/// The flow problem.
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FlowSection {
    /// native (default) or openfoam.
    #[serde(default)]
    pub solver: FlowSolverName,
    /// Flow axis x, y, z, or all. Default x.
    #[serde(default)]
    pub axis: AxisChoice,
    /// Pressure drop between inlet and outlet faces. Default "1 Pa". Ignored when body_force is set.
    #[serde(default = "default_pressure_drop")]
    pub pressure_drop: Pressure,
    /// Drive the flow by a uniform body force (Pa/m) on a periodic sample instead of a pressure drop.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body_force: Option<PressureGradient>,
    /// Faces parallel to the flow: wall (default), symmetry or periodic.
    #[serde(default)]
    pub sides: SidesName,
    /// The fluid. Default water.
    #[serde(default)]
    pub fluid: FluidSection,
    /// Converged when the flow rate changes by less than this, relative. Default 1e-6.
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// Give up (with an error) after this many solver iterations. Default 20000.
    #[serde(default = "default_max_iterations")]
    pub max_iterations: usize,
    /// MPI ranks for OpenFOAM (decomposePar + mpirun). Default 1 (serial).
    #[serde(default = "default_processes")]
    pub processes: usize,
    /// Folder holding OpenFOAM's programs (default: found on PATH).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub openfoam_dir: Option<String>,
    /// OpenFOAM's mesh: voxel (default) or gmsh.
    #[serde(default)]
    pub mesh: FlowMeshName,
    /// Flow cells per voxel edge: every voxel of the (cropped, downsampled) image is split into
    /// refine³ cells of the flow grid, for both solvers (OpenFOAM: voxel mesh only). The pore
    /// geometry stays the voxels'; the finer grid only shrinks the discretisation error of
    /// the no-slip walls at voxel steps, so k converges to the voxel geometry's own value.
    /// Flow-only runs. Default 1.
    #[serde(default = "default_refine", deserialize_with = "deserialize_refine")]
    #[schemars(range(min = 1))]
    pub refine: usize,
    /// The native solver's no-slip closure: local_duct (default) or linear.
    #[serde(default)]
    pub wall_closure: WallClosureName,
    /// The pore surface the flow is solved in: `smoothed` (default: the ½-level set of the
    /// larger of the pore indicator smoothed by a Gaussian of 0.45 voxel and the unsmoothed one,
    /// `image::smooth::smoothed_surface`; the native solver places its walls on it inside the
    /// voxels, OpenFOAM's voxel mesh is its staircase at the flow grid) or `staircase` (the
    /// binary image's voxel faces).
    #[serde(default)]
    pub surface: SurfaceName,
    /// Probe sub-volumes on which k's discretisation error is estimated (each solved at refine
    /// r, 2r and 3r; 0 = no estimate). Default 3.
    #[serde(default = "default_resolution_probes")]
    #[schemars(range(max = 16))]
    pub resolution_probes: usize,
    /// `run` warns when k's estimated discretisation error exceeds this, relative. Default 0.03.
    #[serde(default = "default_resolution_tolerance")]
    pub resolution_tolerance: f64,
}

fn default_resolution_probes() -> usize {
    3
}

fn default_resolution_tolerance() -> f64 {
    0.03
}

fn default_refine() -> usize {
    1
}

/// flow.refine: a whole number (0 passes here and is refused by validation with the rule).
fn deserialize_refine<'de, D: serde::Deserializer<'de>>(d: D) -> Result<usize, D::Error> {
    struct V;
    impl serde::de::Visitor<'_> for V {
        type Value = usize;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a whole number of flow cells per voxel edge (1, 2, 3, ...)")
        }
        fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<usize, E> {
            usize::try_from(v).map_err(|_| E::custom(format!("{v} is too large")))
        }
        fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<usize, E> {
            usize::try_from(v).map_err(|_| {
                E::custom(format!(
                    "expected a whole number of flow cells per voxel edge (1, 2, 3, ...), got {v}"
                ))
            })
        }
        fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<usize, E> {
            // {v:?}: 2.0 shows as 2.0, not as a whole number
            Err(E::custom(format!(
                "expected a whole number of flow cells per voxel edge (1, 2, 3, ...), got {v:?}"
            )))
        }
        fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<usize, E> {
            Err(E::custom(format!(
                "expected a whole number of flow cells per voxel edge (1, 2, 3, ...), got '{v}'"
            )))
        }
    }
    d.deserialize_any(V)
}

fn default_processes() -> usize {
    1
}

impl Default for FlowSection {
    fn default() -> Self {
        FlowSection {
            solver: FlowSolverName::default(),
            axis: AxisChoice::default(),
            pressure_drop: default_pressure_drop(),
            body_force: None,
            sides: SidesName::default(),
            fluid: FluidSection::default(),
            tolerance: default_tolerance(),
            max_iterations: default_max_iterations(),
            processes: default_processes(),
            openfoam_dir: None,
            mesh: FlowMeshName::default(),
            refine: default_refine(),
            wall_closure: WallClosureName::default(),
            surface: SurfaceName::default(),
            resolution_probes: default_resolution_probes(),
            resolution_tolerance: default_resolution_tolerance(),
        }
    }
}

fn default_pressure_drop() -> Pressure {
    Pressure::default_of("1 Pa")
}

fn default_tolerance() -> f64 {
    1e-6
}

fn default_max_iterations() -> usize {
    20000
}
