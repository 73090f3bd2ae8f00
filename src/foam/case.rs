//! Render an OpenFOAM case for the Stokes flow through a pore mask: the voxel hex mesh inputs
//! (blockMeshDict, the fluid cellSet), system/ and constant/ dictionaries and 0.orig/ fields from
//! `templates/openfoam/`, an `Allrun`/`Allclean` pair to rerun it by hand, and a README line.

use std::path::{Path, PathBuf};

use crate::foam::dict;
use crate::foam::template::{render, TemplateError, Vars, CASE_TEMPLATES};
use crate::foam::tet_case::{self, MeshRoute, TetCaseError};
use crate::geom::{Axis, Dims};
use crate::image::resample::upsample_mask;
use crate::image::voxel::PoreMask;
use crate::mesh::surface::SurfaceCheck;
use crate::mesh::voxel_hex::{self, SideCondition, VoxelMeshError};

/// Where Debian's openfoam package keeps OpenFOAM's etc/ (the only variable v1912 needs).
pub const DEBIAN_WM_PROJECT_DIR: &str = "/usr/share/openfoam";

/// The stop rule on the outlet flow rate Q: stop once |Q_n − Q_m| ≤ rel_tol·|Q_n| for every m
/// of the last `window` iterations, not before `min_iterations`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stagnation {
    /// Iterations compared, default 50.
    pub window: usize,
    /// Relative change of Q over the window, default 1e-5.
    pub rel_tol: f64,
    /// No stop before this iteration, default 50.
    pub min_iterations: usize,
}

impl Default for Stagnation {
    fn default() -> Self {
        Stagnation {
            window: 50,
            rel_tol: 1e-5,
            min_iterations: 50,
        }
    }
}

/// How decomposePar cuts the mesh (scotch and metis are stubs in Debian's v1912).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DecomposeMethod {
    Simple,
    Hierarchical,
}

impl DecomposeMethod {
    fn name(self) -> &'static str {
        match self {
            DecomposeMethod::Simple => "simple",
            DecomposeMethod::Hierarchical => "hierarchical",
        }
    }
}

/// Everything a flow case needs besides the image.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseSpec {
    /// Flow axis: inlet at its minimum face, outlet at its maximum.
    pub axis: Axis,
    /// Pressure drop inlet → outlet, Pa.
    pub pressure_drop: f64,
    /// Dynamic viscosity μ, Pa s (default 1e-3, water at 20 °C).
    pub viscosity: f64,
    /// Fluid density ρ, kg/m³ (default 1000).
    pub density: f64,
    /// The four faces parallel to the flow (default symmetry).
    pub sides: SideCondition,
    /// Under-relaxation of the momentum equation (default 0.95). Measured on an SC sphere cell
    /// at 24³: 0.9 stops after 603 iterations, 0.95 after 480, 0.98 after 460, 0.995
    /// oscillates; the converged flow rate moves by 1e-4 between 0.9 and 0.95 (SIMPLE's face
    /// interpolation depends on it, less as it nears 1). At 40³ 0.99 is within 0.1 % of the
    /// converged flow rate after 300 iterations (0.95: 1.4 %), but on the Berea 40³ crop it is
    /// still 1.2 % off after 100 (0.95: 0.007 %): the best value depends on the pore size in
    /// cells, so the default stays with the narrow throats of real rocks.
    pub u_relaxation: f64,
    /// Iteration cap, the controlDict endTime (default 5000; a run takes `flow.max_iterations`).
    pub max_iterations: usize,
    pub stagnation: Stagnation,
    /// MPI ranks; 1 runs serially (default 1).
    pub processes: usize,
    pub decompose: DecomposeMethod,
    /// WM_PROJECT_DIR written into Allrun as its default.
    pub wm_project_dir: PathBuf,
    /// Voxel hex mesh (default) or gmsh tetrahedra.
    pub mesh: MeshRoute,
    /// Voxel route: hex cells per voxel edge (default 1). The mask given to [`write_case`] is
    /// split into refine³ cells per voxel: the same staircase geometry on a finer mesh.
    pub refine: usize,
}

impl Default for CaseSpec {
    fn default() -> Self {
        CaseSpec {
            axis: Axis::X,
            pressure_drop: 1.0,
            viscosity: 1e-3,
            density: 1000.0,
            sides: SideCondition::Symmetry,
            u_relaxation: 0.95,
            max_iterations: 5000,
            stagnation: Stagnation::default(),
            processes: 1,
            decompose: DecomposeMethod::Simple,
            wm_project_dir: PathBuf::from(DEBIAN_WM_PROJECT_DIR),
            mesh: MeshRoute::Voxel,
            refine: 1,
        }
    }
}

impl CaseSpec {
    /// Kinematic viscosity ν = μ/ρ, m²/s.
    pub fn nu(&self) -> f64 {
        self.viscosity / self.density
    }

    /// Kinematic pressure drop Δp/ρ, m²/s² (what incompressible OpenFOAM solvers use).
    pub fn dp_kin(&self) -> f64 {
        self.pressure_drop / self.density
    }
}

#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    #[error("cannot mesh the pore space: {0}")]
    Mesh(#[from] VoxelMeshError),
    #[error(transparent)]
    TetMesh(#[from] TetCaseError),
    #[error(transparent)]
    Template(#[from] TemplateError),
    #[error("invalid flow case: {0}")]
    Invalid(String),
    /// OpenFOAM's fileName refuses the folder (blockMesh would fail with
    /// "fileName::stripInvalid() called for invalid fileName").
    #[error("OpenFOAM cannot run in {path}: its path contains {chars:?}, which OpenFOAM refuses in file names; choose an --out folder whose path has no spaces or special characters")]
    UnusablePath { path: String, chars: String },
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// A rendered case folder and what is needed to read its results back.
#[derive(Clone, Debug)]
pub struct FoamCase {
    pub dir: PathBuf,
    /// Cells of the mesh box per axis: the image's dims × spec.refine.
    pub dims: Dims,
    /// Edge of a hex cell (the voxel size / spec.refine), m.
    pub voxel_size: f64,
    pub spec: CaseSpec,
    /// Voxel (linear index on the `dims` grid) of each cell of the final mesh, in cell order
    /// (voxel route; empty for gmsh, whose cells are found from their centres after meshing).
    pub cells: Vec<usize>,
    /// Fluid voxels of the `dims` grid that carry flow (both routes mesh these).
    pub fluid_voxels: usize,
    /// Which voxels of the `dims` grid are those fluid voxels (x fastest).
    pub flowing: Vec<bool>,
    /// The pore surface handed to gmsh (gmsh route only).
    pub surface: Option<SurfaceCheck>,
}

impl FoamCase {
    /// Sample length along the flow, m.
    pub fn length(&self) -> f64 {
        self.dims[self.spec.axis.index()] as f64 * self.voxel_size
    }

    /// Bulk cross-section normal to the flow (pore and grain), m².
    pub fn bulk_area(&self) -> f64 {
        let a = self.spec.axis.index();
        let [x, y, z] = self.dims;
        (x * y * z / self.dims[a]) as f64 * self.voxel_size * self.voxel_size
    }
}

/// Write the case for `mask` into `dir` (created; existing files are overwritten).
///
/// With `spec.refine` r > 1 every voxel of `mask` becomes r³ hex cells of edge voxel/r (voxel
/// route only): the returned case's `dims`, `voxel_size` and `cells` are those of that finer
/// grid, and the velocity read back lives on it.
pub fn write_case(dir: &Path, mask: &PoreMask, spec: &CaseSpec) -> Result<FoamCase, CaseError> {
    check_case_path(dir)?;
    validate(mask, spec)?;
    let image = mask;
    let fine;
    let mask = if spec.refine > 1 {
        fine = upsample_mask(mask, spec.refine);
        &fine
    } else {
        mask
    };
    let keep = voxel_hex::flowing_voxels(mask, spec.axis)?;
    let fluid_cells = voxel_hex::cell_order(&keep);
    let fluid_voxels = fluid_cells.len();
    let tet = match &spec.mesh {
        MeshRoute::Voxel => None,
        MeshRoute::Gmsh(t) => Some(tet_case::tet_inputs(mask, spec.axis, t)?),
    };

    let mut vars = case_vars(mask, image, spec, fluid_voxels);
    vars.set(
        "mesh_steps",
        match &tet {
            None => tet_case::voxel_mesh_steps(spec.refine),
            Some(t) => {
                tet_case::tet_mesh_steps(spec.sides, t.has_sides, t.geo_keep.is_some(), t.dual)
            }
        },
    );
    for (rel, text) in CASE_TEMPLATES {
        if *rel == "system/decomposeParDict" && spec.processes < 2 {
            continue;
        }
        let out = render(rel, text, &vars)?;
        write(&dir.join(rel), &out)?;
    }
    for script in ["Allrun", "Allclean"] {
        make_executable(&dir.join(script))?;
    }
    let cells = match &tet {
        None => {
            write(
                &dir.join("system/blockMeshDict"),
                &voxel_hex::block_mesh_dict(mask, spec.axis, spec.sides, spec.refine),
            )?;
            write(
                &dir.join("constant/fluidCells"),
                &voxel_hex::fluid_cell_set(&fluid_cells, mask.dims, spec.refine),
            )?;
            fluid_cells
        }
        Some(t) => {
            tet_case::write_tet_inputs(dir, &t.stl, &t.geo, t.geo_keep.as_deref())
                .map_err(|(path, source)| CaseError::Io { path, source })?;
            Vec::new()
        }
    };
    write(
        &dir.join("README"),
        &format!(
            "{}\nRerun by hand with ./Allrun (./Allclean first); logs are log.<step>.\n",
            vars.get("case_title").unwrap_or_default()
        ),
    )?;
    Ok(FoamCase {
        dir: dir.to_path_buf(),
        dims: mask.dims,
        voxel_size: mask.voxel_size,
        spec: spec.clone(),
        cells,
        fluid_voxels,
        flowing: keep,
        surface: tet.map(|t| t.check),
    })
}

fn validate(mask: &PoreMask, spec: &CaseSpec) -> Result<(), CaseError> {
    let bad = |m: &str| Err(CaseError::Invalid(m.to_string()));
    if mask.dims.contains(&0) || mask.pore.len() != crate::geom::volume(mask.dims) {
        return bad("the pore mask is empty or its size does not match its dims");
    }
    if !(mask.voxel_size > 0.0 && mask.voxel_size.is_finite()) {
        return bad("the voxel size must be positive");
    }
    for (name, v) in [
        ("pressure drop", spec.pressure_drop),
        ("viscosity", spec.viscosity),
        ("density", spec.density),
        ("stagnation tolerance", spec.stagnation.rel_tol),
    ] {
        if !(v > 0.0 && v.is_finite()) {
            return Err(CaseError::Invalid(format!(
                "the {name} must be positive, got {v}"
            )));
        }
    }
    if !(spec.u_relaxation > 0.0 && spec.u_relaxation <= 1.0) {
        return Err(CaseError::Invalid(format!(
            "the momentum under-relaxation must be in (0, 1], got {}",
            spec.u_relaxation
        )));
    }
    if spec.processes == 0 || spec.max_iterations == 0 || spec.stagnation.window == 0 {
        return bad("processes, max_iterations and the stagnation window must be at least 1");
    }
    if spec.refine == 0 {
        return bad("the refinement (cells per voxel edge) must be at least 1");
    }
    if spec.refine > 1 && !matches!(spec.mesh, MeshRoute::Voxel) {
        return bad("the refinement (cells per voxel edge) applies to the voxel mesh only; the gmsh route meshes the pore surface with its own cells");
    }
    Ok(())
}

/// `mask` is the grid of the mesh (`image` split by `spec.refine`).
fn case_vars(mask: &PoreMask, image: &PoreMask, spec: &CaseSpec, n_cells: usize) -> Vars {
    let [nx, ny, nz] = image.dims;
    let r = spec.refine;
    let grid = if r > 1 {
        format!(
            "voxel {} m, each voxel split into {r} x {r} x {r} hex cells of {} m (flow.refine: {r}), {n_cells} fluid cells",
            dict::num(image.voxel_size),
            dict::num(mask.voxel_size)
        )
    } else {
        format!(
            "voxel {} m, {n_cells} fluid voxels",
            dict::num(mask.voxel_size)
        )
    };
    let mut v = Vars::new();
    v.set(
        "case_title",
        format!(
            "poretrap {} flow case: Stokes flow along {} through the pore space of a {nx} x {ny} x {nz} image \
             ({grid}, {} sides), dP = {} Pa.",
            match spec.mesh {
                MeshRoute::Voxel => "voxel",
                MeshRoute::Gmsh(_) => "gmsh (tetrahedral)",
            },
            spec.axis,
            spec.sides.patch_type(),
            dict::num(spec.pressure_drop)
        ),
    );
    v.set("poretrap_version", env!("CARGO_PKG_VERSION"));
    let (schemes_note, non_orth_note) = match &spec.mesh {
        MeshRoute::Voxel => (
            "// Stokes flow on a uniform voxel hex mesh: every face is orthogonal, so plain second-order\n\
             // central schemes without non-orthogonal correction are exact enough and stable.",
            "voxel hex mesh: orthogonal",
        ),
        MeshRoute::Gmsh(t) if t.dual => (
            "// Stokes flow on the dual polyhedra of gmsh's tetrahedra (Allrun step 2b): faces are not all\n\
             // orthogonal (checkMesh: max non-orthogonality 44-62 degrees on SC cells and channels),\n\
             // so the laplacian is corrected. On the tetrahedra of a plane channel (gap 12 voxels)\n\
             // leastSquares gradients, a limited 0.5 correction or 2 non-orthogonal correctors moved k\n\
             // by 1 % or less; pointCellsLeastSquares gradients by +9 % (-9.6 % from exact; -2.6 % at a\n\
             // gap of 24), near what the dual cells give with 5 times fewer cells and iterations.",
            "the explicit correction converges with the SIMPLEC iterations (2 correctors gave the same k to 9 digits on the tetrahedra of a plane channel)",
        ),
        MeshRoute::Gmsh(_) => (
            "// Stokes flow on gmsh's tetrahedra: faces are not orthogonal, so the laplacian is corrected.\n\
             // On these tetrahedra the schemes do not converge to the Stokes flow (a plane channel of\n\
             // gap 24 voxels: k -13 % from exact; see Allrun step 2 and TetMesh::dual in poretrap).",
            "the explicit correction converges with the SIMPLEC iterations (2 correctors gave the same k to 9 digits on the tetrahedra of a plane channel)",
        ),
    };
    v.set("schemes_note", schemes_note);
    v.set("non_orth_note", non_orth_note);
    v.set("axis", spec.axis.name());
    v.set("max_iterations", spec.max_iterations.to_string());
    v.set("stagnation_rel_tol", dict::num(spec.stagnation.rel_tol));
    v.set("stagnation_window", spec.stagnation.window.to_string());
    v.set("min_iterations", spec.stagnation.min_iterations.to_string());
    v.set("u_relaxation", dict::num(spec.u_relaxation));
    v.set(
        "u_relaxation_note",
        if spec.u_relaxation == CaseSpec::default().u_relaxation {
            "poretrap's default: fewest iterations to a steady flow rate on voxel sphere packs \
             (0.9-0.98 tried); 0.99 is faster in wide pores (SC cell at 40^3) but slower in \
             narrow throats (Berea at 5.3 um)"
        } else {
            "set for this case in place of poretrap's default 0.95"
        },
    );
    v.set("mu", dict::num(spec.viscosity));
    v.set("rho", dict::num(spec.density));
    v.set("nu", dict::num(spec.nu()));
    v.set("dp", dict::num(spec.pressure_drop));
    v.set("dp_kin", dict::num(spec.dp_kin()));
    let (sides_u, sides_p) = match spec.sides {
        SideCondition::Wall => (
            "type            noSlip; // sealed sample (flow.sides: wall)",
            "type            zeroGradient;",
        ),
        SideCondition::Symmetry => (
            "type            symmetry; // mirror planes (flow.sides: symmetry)",
            "type            symmetry;",
        ),
    };
    v.set("sides_U", sides_u);
    v.set("sides_p", sides_p);
    v.set("processes", spec.processes.to_string());
    v.set("decompose_method", spec.decompose.name());
    let longest = (0..3).max_by_key(|&a| mask.dims[a]).unwrap_or(0);
    let n: Vec<String> = (0..3)
        .map(|a| if a == longest { spec.processes } else { 1 }.to_string())
        .collect();
    v.set("decompose_n", n.join(" "));
    v.set("wm_project_dir", spec.wm_project_dir.display().to_string());
    v.set("solve_steps", solve_steps(spec.processes));
    v
}

fn solve_steps(processes: usize) -> String {
    if processes < 2 {
        return "simpleFoam > log.simpleFoam 2>&1".to_string();
    }
    format!(
        "# Open MPI refuses to run as root unless told it is fine.\n\
         if [ \"$(id -u)\" = 0 ]; then\n    \
         export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1\n\
         fi\n\
         decomposePar -force > log.decomposePar 2>&1\n\
         mpirun -np {processes} simpleFoam -parallel > log.simpleFoam 2>&1\n\
         reconstructPar -latestTime > log.reconstructPar 2>&1"
    )
}

fn write(path: &Path, text: &str) -> Result<(), CaseError> {
    let io = |source| CaseError::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(io)?;
    }
    std::fs::write(path, text).map_err(io)
}

fn make_executable(path: &Path) -> Result<(), CaseError> {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755)).map_err(|source| {
        CaseError::Io {
            path: path.to_path_buf(),
            source,
        }
    })
}

/// Refuse a case folder whose absolute path holds characters OpenFOAM strips from file names
/// (spaces, quotes, most punctuation), before anything is written or run.
fn check_case_path(dir: &Path) -> Result<(), CaseError> {
    let absolute = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
    let text = absolute.display().to_string();
    let mut chars = String::new();
    for c in text.chars() {
        let allowed = c.is_ascii_alphanumeric() || "/._-+:,=@%".contains(c);
        if !allowed && !chars.contains(c) {
            chars.push(c);
        }
    }
    if chars.is_empty() {
        Ok(())
    } else {
        Err(CaseError::UnusablePath { path: text, chars })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_openfoam_refuses_is_refused_before_anything_is_written() {
        let mask = PoreMask::new([6, 4, 4], 2e-6, vec![true; 96]);
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("sc c=0.2 40^3");
        let err = write_case(&dir, &mask, &CaseSpec::default()).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!(
                "OpenFOAM cannot run in {}: its path contains \" ^\", which OpenFOAM refuses in file names; choose an --out folder whose path has no spaces or special characters",
                dir.display()
            )
        );
        assert!(!dir.exists());
    }

    #[test]
    fn a_case_renders_completely() {
        let dims = [6, 4, 4];
        let mask = PoreMask::new(dims, 2e-6, vec![true; 96]);
        let dir = tempfile::tempdir().unwrap();
        let spec = CaseSpec {
            processes: 2,
            ..CaseSpec::default()
        };
        let case = write_case(dir.path(), &mask, &spec).unwrap();
        assert_eq!(case.cells.len(), 96);
        assert!((case.length() - 12e-6).abs() < 1e-18);
        assert!((case.bulk_area() - 64e-12).abs() < 1e-24);
        for f in [
            "system/controlDict",
            "system/fvSchemes",
            "system/fvSolution",
            "system/decomposeParDict",
            "system/blockMeshDict",
            "constant/transportProperties",
            "constant/turbulenceProperties",
            "constant/fluidCells",
            "0.orig/U",
            "0.orig/p",
            "Allrun",
            "Allclean",
            "README",
        ] {
            let text = std::fs::read_to_string(dir.path().join(f)).unwrap();
            assert!(!text.contains("{{"), "{f} has an unfilled placeholder");
        }
        let p = std::fs::read_to_string(dir.path().join("0.orig/p")).unwrap();
        assert!(
            p.contains("value           uniform 0.001; // = dP/rho = 1 Pa / 1000 kg/m3"),
            "{p}"
        );
        let nu = std::fs::read_to_string(dir.path().join("constant/transportProperties")).unwrap();
        assert!(nu.contains("nu              1e-06;"), "{nu}");
        let allrun = std::fs::read_to_string(dir.path().join("Allrun")).unwrap();
        assert!(allrun.contains("mpirun -np 2 simpleFoam -parallel"));
        let d = std::fs::read_to_string(dir.path().join("system/decomposeParDict")).unwrap();
        assert!(d.contains("n               (2 1 1);"), "{d}");
    }
}
