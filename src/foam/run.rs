//! Running a rendered voxel case: blockMesh, the fluid cellSet, subsetMesh, checkMesh, simpleFoam
//! (serial, or decomposePar + mpirun + reconstructPar) stopped on flow-rate stagnation, and
//! postProcess flowRatePatch; then the flow rate, permeability and velocity read back.

use std::ffi::{OsStr, OsString};
use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::foam::case::{FoamCase, Stagnation, DEBIAN_WM_PROJECT_DIR};
use crate::foam::results::{self, ResultsError};
use crate::foam::tet_case::{patch_types, MeshRoute, DUAL_ARGS, GEO_FILE, GEO_KEEP_FILE, MSH_FILE};
use crate::geom::Vec3;
use crate::proc::limit::StepLimit;
use crate::proc::probe::find_on_path;
use crate::proc::supervise::{
    Cancel, Failure, LineAction, ProcessBuilder, ProcessError, TAIL_LINES,
};

/// The programs a voxel flow run needs.
pub const PROGRAMS: &[&str] = &[
    "blockMesh",
    "subsetMesh",
    "checkMesh",
    "simpleFoam",
    "postProcess",
];

/// Extra programs of a parallel run.
pub const PARALLEL_PROGRAMS: &[&str] = &["decomposePar", "reconstructPar", "mpirun"];

/// Environment Open MPI needs to run as root (harmless otherwise).
pub const MPI_ROOT_ENV: [(&str, &str); 2] = [
    ("OMPI_ALLOW_RUN_AS_ROOT", "1"),
    ("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1"),
];

#[derive(Debug, thiserror::Error)]
pub enum FoamError {
    #[error("OpenFOAM not found: {program} is not {where_}; install Debian's openfoam package (apt-get install --no-install-recommends openfoam) or set flow.openfoam_dir")]
    NotFound { program: String, where_: String },
    #[error("mpirun is not {where_} (flow.processes > 1 needs it); install Debian's openmpi-bin package (apt-get install --no-install-recommends openmpi-bin) or set flow.processes: 1")]
    NoMpi { where_: String },
    #[error("OpenFOAM's etc/ not found (looked for {looked}/etc/controlDict); set WM_PROJECT_DIR (Debian: {DEBIAN_WM_PROJECT_DIR})")]
    NoProjectDir { looked: String },
    #[error("gmsh is not {where_} (flow.mesh: gmsh needs it); install Debian's gmsh package (apt-get install --no-install-recommends gmsh) or set flow.mesh: voxel")]
    NoGmsh { where_: String },
    #[error("step gmsh failed: gmsh could not mesh the pore surface; the case is kept in {}; the voxel route meshes any image (flow.mesh: voxel)\ngmsh's errors: {errors}\n{source}", case.display())]
    Gmsh {
        case: PathBuf,
        /// gmsh's own "Error : ..." lines from its log (the summary boilerplate left out).
        errors: String,
        #[source]
        source: Box<ProcessError>,
    },
    #[error("step gmsh failed: gmsh wrote no tetrahedra for the pore surface; the case is kept in {}; the voxel route meshes any image (flow.mesh: voxel)\n--- last lines of log.gmsh ---\n{tail}", case.display())]
    GmshNoVolume { case: PathBuf, tail: String },
    #[error("{step} was stopped: it ran past {limit}; the case is kept in {}\n{source}", case.display())]
    TimedOut {
        step: String,
        case: PathBuf,
        /// [`StepLimit::describe`] of the limit it ran past.
        limit: String,
        #[source]
        source: Box<ProcessError>,
    },
    #[error("{step} failed; the case is kept in {}\n{source}", case.display())]
    Step {
        step: String,
        case: PathBuf,
        #[source]
        source: Box<ProcessError>,
    },
    #[error("checkMesh rejected the mesh of {}; see {}/log.checkMesh\n{summary}", case.display(), case.display())]
    BadMesh {
        case: PathBuf,
        summary: Box<CheckMeshSummary>,
    },
    #[error("subsetMesh kept {found} cells of {} where the image has {expected} fluid voxels (constant/fluidCells); see {}/log.subsetMesh", case.display(), case.display())]
    CellCount {
        case: PathBuf,
        expected: usize,
        found: usize,
    },
    #[error("the outlet flow rate is {flow_rate}: no flow through {} (see log.simpleFoam)", case.display())]
    NoFlow { case: PathBuf, flow_rate: f64 },
    /// The steps exited 0 but their results cannot be read (a solver that wrote nothing): the
    /// tails of the solver's and post-processing's logs say why.
    #[error("reading the results of {}: {source}; the case is kept{logs}", case.display())]
    Results {
        case: PathBuf,
        #[source]
        source: ResultsError,
        /// "\n--- last N lines of log.X ---\n..." for each log of the case that exists.
        logs: String,
    },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Where the OpenFOAM executables are and the WM_PROJECT_DIR they need.
#[derive(Clone, Debug)]
pub struct Openfoam {
    /// Directory holding the executables (all found there).
    pub bin_dir: PathBuf,
    pub wm_project_dir: PathBuf,
    /// gmsh on PATH, if any (only the gmsh mesh route needs it).
    pub gmsh: Option<PathBuf>,
    /// Wall-clock limit of every step (the manifest's step_time_limit); `None`: each step's
    /// default from its estimate ([`step_limits`]).
    pub step_time_limit: Option<Duration>,
}

/// simpleFoam's wall time per cell and iteration, s, for the default limit: measured 2.3e-6
/// serial on the quickstart 40³ crop (22,529 cells, 195 iterations, ExecutionTime 10.06 s,
/// 2026-12-23); twice that leaves room for larger meshes' cache misses.
pub const SOLVER_S_PER_CELL_ITERATION: f64 = 5e-6;

/// A meshing or post-processing step's wall time per cell of the mesh box (blockMesh meshes
/// every voxel; gmsh's cells are counted as 10 per fluid voxel), s, plus [`STEP_START_S`]:
/// blockMesh + subsetMesh + checkMesh + postProcess took 2.4 s on the 64,000-voxel box of
/// the same crop, mostly program start.
pub const STEP_S_PER_BOX_CELL: f64 = 2e-5;
pub const STEP_START_S: f64 = 2.0;

/// The limits of `case`'s meshing/post-processing steps and of its solver.
pub fn step_limits(case: &FoamCase, set: Option<Duration>) -> (StepLimit, StepLimit) {
    let box_cells = match case.spec.mesh {
        MeshRoute::Voxel => case.dims.iter().product::<usize>(),
        MeshRoute::Gmsh(_) => 10 * case.fluid_voxels,
    } as f64;
    let cells = match case.spec.mesh {
        MeshRoute::Voxel => case.cells.len(),
        MeshRoute::Gmsh(_) => 10 * case.fluid_voxels,
    } as f64;
    let mesh = STEP_START_S + box_cells * STEP_S_PER_BOX_CELL;
    let solver = STEP_START_S
        + cells * case.spec.max_iterations as f64 * SOLVER_S_PER_CELL_ITERATION
            / case.spec.processes.max(1) as f64;
    (
        StepLimit::new(set, Duration::from_secs_f64(mesh)),
        StepLimit::new(set, Duration::from_secs_f64(solver)),
    )
}

impl Openfoam {
    /// Find every program of [`PROGRAMS`] (and [`PARALLEL_PROGRAMS`] when `parallel`) in
    /// `openfoam_dir` (flow.openfoam_dir: the folder of the executables) or on `path_var`
    /// (default: PATH). WM_PROJECT_DIR comes from the environment, else Debian's place.
    pub fn locate(
        openfoam_dir: Option<&Path>,
        path_var: Option<&OsStr>,
        parallel: bool,
    ) -> Result<Self, FoamError> {
        let search: OsString = match openfoam_dir {
            Some(d) => d.as_os_str().to_os_string(),
            None => path_var
                .map(OsStr::to_os_string)
                .or_else(|| std::env::var_os("PATH"))
                .unwrap_or_default(),
        };
        let where_ = match openfoam_dir {
            Some(d) => format!("in {}", d.display()),
            None => "on PATH".to_string(),
        };
        let mut bin_dir = None;
        let needed = PROGRAMS
            .iter()
            .chain(if parallel { PARALLEL_PROGRAMS } else { &[] });
        // simpleFoam first: it is the one users know the package by.
        for program in std::iter::once(&"simpleFoam").chain(needed) {
            // mpirun comes from Open MPI, not from the OpenFOAM folder.
            let found = if *program == "mpirun" {
                find_on_path(program, path_var)
            } else {
                find_on_path(program, Some(&search))
            };
            match found {
                Some(p) if *program == "simpleFoam" => bin_dir = p.parent().map(Path::to_path_buf),
                Some(_) => {}
                None if *program == "mpirun" => {
                    let where_ = "on PATH".to_string();
                    return Err(FoamError::NoMpi { where_ });
                }
                None => {
                    return Err(FoamError::NotFound {
                        program: program.to_string(),
                        where_,
                    })
                }
            }
        }
        let wm = std::env::var_os("WM_PROJECT_DIR")
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from(DEBIAN_WM_PROJECT_DIR));
        if !wm.join("etc/controlDict").is_file() {
            return Err(FoamError::NoProjectDir {
                looked: wm.display().to_string(),
            });
        }
        Ok(Openfoam {
            bin_dir: bin_dir.unwrap_or_default(),
            wm_project_dir: wm,
            gmsh: find_on_path("gmsh", path_var),
            step_time_limit: None,
        })
    }

    /// A step of `case`: `program args` run in the case folder, logging to `log.<step>`.
    pub fn step(&self, case: &Path, program: &str, step: &str) -> ProcessBuilder {
        let exe = if program == "mpirun" {
            find_on_path("mpirun", None).unwrap_or_else(|| self.bin_dir.join("mpirun"))
        } else {
            self.bin_dir.join(program)
        };
        ProcessBuilder::new(exe)
            .env("WM_PROJECT_DIR", &self.wm_project_dir)
            .cwd(case)
            .log_file(case.join(format!("log.{step}")))
    }
}

/// Progress of the solver, from its log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    pub iteration: u64,
    /// Outlet flow rate at that iteration, m³/s.
    pub flow_rate: f64,
}

/// How the steps are run.
pub struct RunOptions<'a> {
    /// Limit of each meshing and post-processing step (default [`crate::proc::limit::FLOOR`]).
    pub step_timeout: StepLimit,
    /// Limit of the solver (default: none; the iteration cap bounds it).
    pub solver_timeout: Option<StepLimit>,
    /// Called for every solver iteration.
    pub progress: Option<&'a mut (dyn FnMut(&Progress) + Send)>,
}

impl Default for RunOptions<'_> {
    fn default() -> Self {
        RunOptions {
            step_timeout: StepLimit::new(None, Duration::ZERO),
            solver_timeout: None,
            progress: None,
        }
    }
}

/// checkMesh's verdict and the numbers poretrap reports.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct CheckMeshSummary {
    pub cells: usize,
    pub faces: usize,
    /// Degrees.
    pub max_non_orthogonality: f64,
    pub max_skewness: f64,
    pub max_aspect_ratio: f64,
    /// Faces checkMesh calls highly skew ("***Max skewness = …, N highly skew faces"), 0 if none.
    pub skew_faces: usize,
    /// Faces over 90° non-orthogonal ("***Number of non-orthogonality errors: N."), 0 if none.
    pub non_orthogonal_errors: usize,
    pub ok: bool,
    /// "Failed N mesh checks." when not ok.
    pub verdict: String,
    /// checkMesh's own lines for the checks that failed (those it marks with "***"), in order.
    pub failed_checks: Vec<String>,
}

impl CheckMeshSummary {
    /// The only failed checks are skewness and non-orthogonality (> 90°), on at most one face in
    /// 10,000 together. The dual polyhedra of gmsh's tetrahedra can carry such tiny faces at
    /// the grain wall: SC cell (c = 0.125) at 24³, one face of 84,481 with skewness 7.7 (area
    /// 5e-4 voxel²); at 40³ one of 343,123 with non-orthogonality 91.5° and one with skewness
    /// 43. simpleFoam converged on both. `polyDualMesh` options did not remove them.
    pub fn only_a_few_bad_faces(&self) -> bool {
        let failed = usize::from(self.skew_faces > 0) + usize::from(self.non_orthogonal_errors > 0);
        !self.ok
            && failed > 0
            && self.verdict == format!("Failed {failed} mesh checks.")
            && (self.skew_faces + self.non_orthogonal_errors) * 10_000 <= self.faces
    }
}

impl std::fmt::Display for CheckMeshSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} cells, {} faces, max non-orthogonality {}, {}",
            self.cells, self.faces, self.max_non_orthogonality, self.verdict
        )?;
        for check in &self.failed_checks {
            write!(f, "\n  {check}")?;
        }
        Ok(())
    }
}

/// Parse the summary of a checkMesh log.
pub fn parse_check_mesh(log: &str) -> CheckMeshSummary {
    let mut s = CheckMeshSummary::default();
    for line in log.lines() {
        let t = line.trim();
        let value = |key: &str| -> Option<usize> { t.strip_prefix(key)?.trim().parse().ok() };
        if let Some(v) = value("cells:") {
            s.cells = v;
        } else if let Some(v) = value("faces:") {
            s.faces = v;
        } else if let Some(rest) = t.strip_prefix("Mesh non-orthogonality Max:") {
            if let Some(v) = rest.split_whitespace().next().and_then(|v| v.parse().ok()) {
                s.max_non_orthogonality = v;
            }
        } else if let Some(rest) = t.strip_prefix("Max skewness =") {
            if let Some(v) = rest.split_whitespace().next().and_then(|v| v.parse().ok()) {
                s.max_skewness = v;
            }
        } else if let Some(rest) = t.strip_prefix("Max aspect ratio =") {
            if let Some(v) = rest.split_whitespace().next().and_then(|v| v.parse().ok()) {
                s.max_aspect_ratio = v;
            }
        } else if let Some(check) = t.strip_prefix("***") {
            let check = check.trim();
            if let Some(rest) = check.strip_prefix("Number of non-orthogonality errors:") {
                if let Ok(n) = rest.trim().trim_end_matches('.').parse() {
                    s.non_orthogonal_errors = n;
                }
            } else if let Some(rest) = check.strip_prefix("Max skewness =") {
                let mut w = rest.split(',');
                if let Some(v) = w.next().and_then(|v| v.trim().parse().ok()) {
                    s.max_skewness = v;
                }
                if let Some(n) = w
                    .next()
                    .and_then(|n| n.split_whitespace().next()?.parse().ok())
                {
                    s.skew_faces = n;
                }
            }
            s.failed_checks.push(check.to_string());
        } else if t == "Mesh OK." {
            s.ok = true;
            s.verdict = t.to_string();
        } else if t.starts_with("Failed ") && t.ends_with("mesh checks.") {
            s.ok = false;
            s.verdict = t.to_string();
        }
    }
    if s.verdict.is_empty() {
        s.verdict = "no verdict in the log".to_string();
    }
    s
}

/// Stagnation of the outlet flow rate, fed one iteration at a time.
#[derive(Clone, Debug)]
pub struct StagnationWatch {
    rule: Stagnation,
    history: Vec<f64>,
}

impl StagnationWatch {
    pub fn new(rule: Stagnation) -> Self {
        StagnationWatch {
            rule,
            history: Vec::new(),
        }
    }

    /// Record the flow rate of the next iteration; true once the rule is met: every flow rate
    /// of the last `window` iterations is within `rel_tol·|Q_n|` of Q_n. Comparing Q_n with
    /// Q_(n−window) alone is fooled by an early transient: on a 40³ Berea crop Q peaks at
    /// iteration 14 and Q_n − Q_(n−50) changes sign between iterations 58 and 59 (+4e-3 to
    /// −3e-3), so a slower transient can land within the tolerance there by chance.
    pub fn push(&mut self, q: f64) -> bool {
        self.history.push(q);
        let n = self.history.len();
        let w = self.rule.window;
        if n < self.rule.min_iterations.max(w + 1) || !q.is_finite() || q == 0.0 {
            return false;
        }
        let band = self.rule.rel_tol * q.abs();
        self.history[n - 1 - w..n - 1]
            .iter()
            .all(|&p| (q - p).abs() <= band)
    }

    pub fn iterations(&self) -> usize {
        self.history.len()
    }
}

/// What a finished run gives back.
#[derive(Clone, Debug)]
pub struct FlowResult {
    /// Outlet flow rate Q, m³/s.
    pub flow_rate: f64,
    /// k = ν Q L / (A Δp_kin), m².
    pub permeability: f64,
    /// Solver iterations run.
    pub iterations: u64,
    /// False when the solver ran to the iteration cap without meeting the stagnation rule.
    pub stagnated: bool,
    pub mesh: CheckMeshSummary,
    /// Velocity at the voxel centres (cell centres), m/s, x-fastest; zero outside the fluid.
    pub velocity: Vec<Vec3>,
    /// Kinematic pressure p/ρ at the voxel centres, m²/s² (voxel route; empty for gmsh).
    pub pressure: Vec<f64>,
    /// gmsh route: the script that meshed (pore.geo, or the fallback pore_keep_surface.geo).
    pub gmsh_script: Option<String>,
    /// Wall time of each step.
    pub timings: Vec<(String, Duration)>,
    /// (iteration, wall time since the first meshing step started in s, outlet flow rate in
    /// m³/s) for every iteration the solver log reported.
    pub flow_rate_history: Vec<(u64, f64, f64)>,
}

/// Logs whose tails explain results that cannot be read.
const RESULT_LOGS: [&str; 3] = ["log.simpleFoam", "log.reconstructPar", "log.postProcess"];

fn results_error(dir: &Path, source: ResultsError) -> FoamError {
    let mut logs = String::new();
    for name in RESULT_LOGS {
        let Ok(text) = std::fs::read_to_string(dir.join(name)) else {
            continue;
        };
        let lines: Vec<&str> = text.lines().collect();
        let tail = &lines[lines.len().saturating_sub(TAIL_LINES)..];
        logs += &format!("\n--- last {} lines of {name} ---", tail.len());
        for line in tail {
            logs += "\n";
            logs += line;
        }
    }
    FoamError::Results {
        case: dir.to_path_buf(),
        source,
        logs,
    }
}

/// Run every step of `case`. On any failure the case folder is left as it is for inspection.
pub async fn run_case(
    foam: &Openfoam,
    case: &FoamCase,
    mut opts: RunOptions<'_>,
    cancel: &Cancel,
) -> Result<FlowResult, FoamError> {
    let dir = case.dir.as_path();
    let started = std::time::Instant::now();
    let mut timings = Vec::new();
    let t = opts.step_timeout;
    let solver_limit = opts.solver_timeout;
    let step_err = |step: &str, source: ProcessError| match source.failure {
        Failure::Timeout(_) => FoamError::TimedOut {
            step: step.to_string(),
            case: dir.to_path_buf(),
            limit: match solver_limit {
                Some(l) if step == "simpleFoam" => l.describe(),
                _ => t.describe(),
            },
            source: Box::new(source),
        },
        _ => FoamError::Step {
            step: step.to_string(),
            case: dir.to_path_buf(),
            source: Box::new(source),
        },
    };

    let run = |p: ProcessBuilder, step: &'static str| async move {
        p.timeout(t.limit)
            .run(cancel)
            .await
            .map(|f| (step.to_string(), f.elapsed))
    };

    clean_outputs(dir)?;
    let mut gmsh_script = None;
    match &case.spec.mesh {
        MeshRoute::Voxel => {
            timings.push(
                run(foam.step(dir, "blockMesh", "blockMesh"), "blockMesh")
                    .await
                    .map_err(|e| step_err("blockMesh", e))?,
            );
            // blockMesh clears constant/polyMesh (sets included), so the cellSet is copied in
            // after it.
            let sets = dir.join("constant/polyMesh/sets");
            io(std::fs::create_dir_all(&sets), &sets)?;
            io(
                std::fs::copy(dir.join("constant/fluidCells"), sets.join("fluid")).map(|_| ()),
                &sets.join("fluid"),
            )?;
            timings.push(
                run(
                    foam.step(dir, "subsetMesh", "subsetMesh").args([
                        "fluid",
                        "-patch",
                        "grains",
                        "-overwrite",
                    ]),
                    "subsetMesh",
                )
                .await
                .map_err(|e| step_err("subsetMesh", e))?,
            );
        }
        MeshRoute::Gmsh(tet) => {
            let gmsh = foam.gmsh.clone().ok_or_else(|| FoamError::NoGmsh {
                where_: "on PATH".into(),
            })?;
            // pore.geo remeshes the surface; if gmsh cannot, pore_keep_surface.geo (when the case
            // has it) meshes inside the marching-cubes triangles as they are.
            let scripts: Vec<(&str, &'static str)> =
                [(GEO_FILE, "gmsh"), (GEO_KEEP_FILE, "gmsh_keep_surface")]
                    .into_iter()
                    .filter(|(f, _)| dir.join(f).is_file())
                    .collect();
            for (n, &(script, step)) in scripts.iter().enumerate() {
                let last = n + 1 == scripts.len();
                let gmsh_step = ProcessBuilder::new(&gmsh)
                    .args(["-3", "-format", "msh22", "-o", MSH_FILE, script])
                    .cwd(dir)
                    .log_file(dir.join(format!("log.{step}")));
                match run(gmsh_step, step).await {
                    Ok(t) => timings.push(t),
                    Err(e) if last => {
                        return Err(FoamError::Gmsh {
                            case: dir.to_path_buf(),
                            errors: gmsh_errors(&dir.join(format!("log.{step}"))),
                            source: Box::new(e),
                        })
                    }
                    Err(_) => continue,
                }
                // gmsh 4.8 can exit with status 0 after "Error : ..." lines and no volume mesh.
                let msh = dir.join(MSH_FILE);
                let tets =
                    count_msh22_tetrahedra(&std::fs::read_to_string(&msh).unwrap_or_default());
                if tets > 0 {
                    gmsh_script = Some(script.to_string());
                    break;
                }
                if last {
                    return Err(FoamError::GmshNoVolume {
                        case: dir.to_path_buf(),
                        tail: log_tail(&dir.join(format!("log.{step}")), 20),
                    });
                }
            }
            timings.push(
                run(
                    foam.step(dir, "gmshToFoam", "gmshToFoam").arg(MSH_FILE),
                    "gmshToFoam",
                )
                .await
                .map_err(|e| step_err("gmshToFoam", e))?,
            );
            let boundary =
                std::fs::read_to_string(dir.join("constant/polyMesh/boundary")).unwrap_or_default();
            for (patch, ty) in patch_types(case.spec.sides) {
                if !boundary.contains(&format!("    {patch}\n")) {
                    continue;
                }
                let step: &'static str = if patch == "grains" {
                    "foamDictionary.grains"
                } else {
                    "foamDictionary.sides"
                };
                timings.push(
                    run(
                        foam.step(dir, "foamDictionary", step).args([
                            "constant/polyMesh/boundary",
                            "-entry",
                            &format!("entry0/{patch}/type"),
                            "-set",
                            ty,
                        ]),
                        step,
                    )
                    .await
                    .map_err(|e| step_err(step, e))?,
                );
            }
            if tet.dual {
                timings.push(
                    run(
                        foam.step(dir, "polyDualMesh", "polyDualMesh")
                            .args(DUAL_ARGS),
                        "polyDualMesh",
                    )
                    .await
                    .map_err(|e| step_err("polyDualMesh", e))?,
                );
            }
        }
    }
    reset_initial_fields(dir)?;
    timings.push(
        run(foam.step(dir, "checkMesh", "checkMesh"), "checkMesh")
            .await
            .map_err(|e| step_err("checkMesh", e))?,
    );
    let log = dir.join("log.checkMesh");
    let mesh = parse_check_mesh(&io(std::fs::read_to_string(&log), &log)?);
    let voxel = matches!(case.spec.mesh, MeshRoute::Voxel);
    let dual = matches!(&case.spec.mesh, MeshRoute::Gmsh(t) if t.dual);
    if !(mesh.ok || (dual && mesh.only_a_few_bad_faces())) {
        return Err(FoamError::BadMesh {
            case: dir.to_path_buf(),
            summary: Box::new(mesh),
        });
    }
    if voxel && mesh.cells != case.cells.len() {
        return Err(FoamError::CellCount {
            case: dir.to_path_buf(),
            expected: case.cells.len(),
            found: mesh.cells,
        });
    }

    let parallel = case.spec.processes > 1;
    if parallel {
        timings.push(
            run(
                foam.step(dir, "decomposePar", "decomposePar").arg("-force"),
                "decomposePar",
            )
            .await
            .map_err(|e| step_err("decomposePar", e))?,
        );
    }
    let mut solver = foam.step(dir, "simpleFoam", "simpleFoam");
    if parallel {
        solver = foam.step(dir, "mpirun", "simpleFoam");
        for (k, v) in MPI_ROOT_ENV {
            solver = solver.env(k, v);
        }
        solver = solver.args([
            "-np",
            &case.spec.processes.to_string(),
            "simpleFoam",
            "-parallel",
        ]);
    }
    if let Some(st) = opts.solver_timeout {
        solver = solver.timeout(st.limit);
    }
    let mut watch = StagnationWatch::new(case.spec.stagnation);
    let control_dict = dir.join("system").join("controlDict");
    let mut iteration = 0u64;
    let mut history = Vec::new();
    let mut signalled = false;
    let progress = &mut opts.progress;
    let fin = solver
        .run_with(cancel, |line| {
            if let Some(i) = results::iteration_in_log_line(line) {
                iteration = i;
            } else if let Some(q) = results::flow_rate_in_log_line(line) {
                history.push((iteration, started.elapsed().as_secs_f64(), q));
                if let Some(p) = progress.as_mut() {
                    p(&Progress {
                        iteration,
                        flow_rate: q,
                    });
                }
                if watch.push(q) && !signalled {
                    signalled = true;
                    if parallel {
                        // A signal reaches the ranks at different iterations and they deadlock
                        // in the next reduction (seen with mpirun -np 2). Setting stopAt in
                        // controlDict instead is read by the master and broadcast, so every
                        // rank stops at the same time step (runTimeModifiable true).
                        stop_at_write_now(&control_dict);
                        return LineAction::Continue;
                    }
                    // stopAtWriteNowSignal 10 in controlDict: write and stop after this iteration.
                    return LineAction::Signal(libc::SIGUSR1);
                }
            }
            LineAction::Continue
        })
        .await
        .map_err(|e| step_err("simpleFoam", e))?;
    timings.push(("simpleFoam".to_string(), fin.elapsed));
    if parallel {
        timings.push(
            run(
                foam.step(dir, "reconstructPar", "reconstructPar")
                    .arg("-latestTime"),
                "reconstructPar",
            )
            .await
            .map_err(|e| step_err("reconstructPar", e))?,
        );
    }
    timings.push(
        run(
            foam.step(dir, "postProcess", "postProcess").args([
                "-latestTime",
                "-func",
                "flowRatePatch(name=outlet)",
            ]),
            "postProcess",
        )
        .await
        .map_err(|e| step_err("postProcess", e))?,
    );

    let res = |source| results_error(dir, source);
    let flow_rate = results::read_flow_rate(dir).map_err(res)?;
    if !(flow_rate.is_finite() && flow_rate > 0.0) {
        return Err(FoamError::NoFlow {
            case: dir.to_path_buf(),
            flow_rate,
        });
    }
    let time_dir = results::newest_time_dir(dir).ok_or_else(|| {
        res(ResultsError::Parse {
            path: dir.to_path_buf(),
            message: "no time directory written".into(),
        })
    })?;
    let mut pressure = Vec::new();
    let velocity = if voxel {
        let u = results::read_vector_field(&time_dir.join("U"), case.cells.len()).map_err(res)?;
        let p = results::read_scalar_field(&time_dir.join("p"), case.cells.len()).map_err(res)?;
        pressure = vec![0.0; crate::geom::volume(case.dims)];
        for (&voxel, &v) in case.cells.iter().zip(&p) {
            pressure[voxel] = v;
        }
        results::to_voxels(case.dims, &case.cells, &u)
    } else {
        // Tetrahedra: U onto the voxels by cell centre (written by writeCellCentres as C).
        timings.push(
            run(
                foam.step(dir, "postProcess", "writeCellCentres").args([
                    "-latestTime",
                    "-func",
                    "writeCellCentres",
                ]),
                "writeCellCentres",
            )
            .await
            .map_err(|e| step_err("writeCellCentres", e))?,
        );
        let u = results::read_vector_field(&time_dir.join("U"), mesh.cells).map_err(res)?;
        let c = results::read_vector_field(&time_dir.join("C"), mesh.cells).map_err(res)?;
        let (mut grid, mut filled) =
            results::to_voxels_by_centre(case.dims, case.voxel_size, &c, &u);
        results::fill_empty_pore_voxels(case.dims, &mut grid, &mut filled, &case.flowing, 3);
        grid
    };
    let spec = &case.spec;
    Ok(FlowResult {
        flow_rate,
        permeability: results::permeability(
            spec.nu(),
            flow_rate,
            case.length(),
            case.bulk_area(),
            spec.dp_kin(),
        ),
        iterations: iteration,
        stagnated: signalled,
        mesh,
        velocity,
        pressure,
        gmsh_script,
        timings,
        flow_rate_history: history,
    })
}

/// Tetrahedra (element type 4) in a gmsh 2.2 ASCII mesh.
pub fn count_msh22_tetrahedra(msh: &str) -> usize {
    let Some(start) = msh.find("$Elements") else {
        return 0;
    };
    msh[start..]
        .lines()
        .skip(2)
        .take_while(|l| !l.starts_with("$EndElements"))
        .filter(|l| l.split_whitespace().nth(1) == Some("4"))
        .count()
}

/// gmsh's distinct "Error : ..." messages in its log, joined by "; ", without the closing
/// summary ("Mesh generation error summary", counts, rules).
fn gmsh_errors(log: &Path) -> String {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let mut seen: Vec<String> = Vec::new();
    for line in text.lines() {
        let Some(msg) = line.strip_prefix("Error") else {
            continue;
        };
        let msg = msg.trim_start().trim_start_matches(':').trim();
        let boilerplate = msg.starts_with("---")
            || msg.starts_with("Mesh generation error summary")
            || msg.starts_with("Check the full log")
            || msg
                .split_whitespace()
                .next()
                .is_some_and(|w| w.parse::<u64>().is_ok());
        if !msg.is_empty() && !boilerplate && !seen.iter().any(|s| s == msg) {
            seen.push(msg.to_string());
        }
    }
    if seen.is_empty() {
        "(none in the log)".to_string()
    } else {
        seen.join("; ")
    }
}

/// The last `n` lines of a log file ("(no log)" if it cannot be read).
fn log_tail(path: &Path, n: usize) -> String {
    match std::fs::read_to_string(path) {
        Ok(text) => {
            let lines: Vec<&str> = text.lines().collect();
            lines[lines.len().saturating_sub(n)..].join("\n")
        }
        Err(e) => format!("(cannot read {}: {e})", path.display()),
    }
}

/// What `Allclean` removes: results of an earlier run (time and processor folders,
/// postProcessing/), so that the latest time read back is this run's.
fn clean_outputs(dir: &Path) -> Result<(), FoamError> {
    for e in io(std::fs::read_dir(dir), dir)? {
        let e = io(e, dir)?;
        let name = e.file_name();
        let name = name.to_string_lossy();
        let is_time = name.parse::<f64>().is_ok_and(|t| t > 0.0);
        if e.path().is_dir()
            && (is_time || name.starts_with("processor") || name == "postProcessing")
        {
            io(std::fs::remove_dir_all(e.path()), &e.path())?;
        }
    }
    Ok(())
}

/// `0/` ← `0.orig/` (subsetMesh rewrites fields it finds; the rendered ones stay pristine).
fn reset_initial_fields(dir: &Path) -> Result<(), FoamError> {
    let zero = dir.join("0");
    if zero.exists() {
        io(std::fs::remove_dir_all(&zero), &zero)?;
    }
    io(std::fs::create_dir_all(&zero), &zero)?;
    let orig = dir.join("0.orig");
    for e in io(std::fs::read_dir(&orig), &orig)? {
        let e = io(e, &orig)?;
        io(
            std::fs::copy(e.path(), zero.join(e.file_name())).map(|_| ()),
            &e.path(),
        )?;
    }
    Ok(())
}

fn io<T>(r: std::io::Result<T>, path: &Path) -> Result<T, FoamError> {
    r.map_err(|source| FoamError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Rewrite the `stopAt` entry of a running case's controlDict to `writeNow` (atomically, so
/// the solver never reads half a file).
fn stop_at_write_now(control_dict: &Path) {
    let Ok(text) = std::fs::read_to_string(control_dict) else {
        return;
    };
    let edited: String = text
        .lines()
        .map(|l| {
            if l.trim_start().starts_with("stopAt ") {
                "stopAt          writeNow; // set by poretrap: the flow rate stagnated".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let tmp = control_dict.with_extension("poretrap-tmp");
    if std::fs::write(&tmp, edited + "\n").is_ok() {
        let _ = std::fs::rename(&tmp, control_dict);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_that_cannot_be_read_show_the_solver_log_tail() {
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path();
        let log: String = (1..=30).map(|i| format!("line {i}\n")).collect();
        std::fs::write(d.join("log.simpleFoam"), log).unwrap();
        std::fs::write(d.join("log.postProcess"), "").unwrap();
        let e = results_error(
            d,
            ResultsError::Parse {
                path: d.join("postProcessing/surfaceFieldValue.dat"),
                message: "line 6: not `time value`".into(),
            },
        );
        let tail: String = (11..=30).map(|i| format!("\nline {i}")).collect();
        assert_eq!(
            e.to_string(),
            format!(
                "reading the results of {0}: {0}/postProcessing/surfaceFieldValue.dat: line 6: not `time value`; the case is kept\n--- last 20 lines of log.simpleFoam ---{tail}\n--- last 0 lines of log.postProcess ---",
                d.display()
            )
        );
    }

    #[test]
    fn check_mesh_summary() {
        let log = "Mesh stats\n    points:           2541\n    faces:            6720\n    internal faces:   5480\n    cells:            2000\n\nChecking geometry...\n    Max aspect ratio = 13.3191178403 OK.\n    Mesh non-orthogonality Max: 0 average: 0\n    Non-orthogonality check OK.\n    Max skewness = 0.875040846996 OK.\n\nMesh OK.\n\nEnd\n";
        let s = parse_check_mesh(log);
        assert_eq!(s.cells, 2000);
        assert_eq!(s.faces, 6720);
        assert!(s.ok);
        assert_eq!(s.max_non_orthogonality, 0.0);
        assert_eq!(s.max_skewness, 0.875040846996);
        assert_eq!(s.max_aspect_ratio, 13.3191178403);
        // The lines of a failing checkMesh (v1912) that matter: each failed check starts "***".
        let bad = parse_check_mesh(
            "    cells:            3\n    faces:            12\nChecking geometry...\n    Mesh non-orthogonality Max: 12.5 average: 3.1\n    Non-orthogonality check OK.\n ***Zero or negative cell volume detected.  Minimum negative volume: -1.2e-20, Number of negative volume cells: 1\n  ***Max skewness = 5.2, 7 highly skew faces detected which may impair the quality of the results\n\nFailed 2 mesh checks.\n",
        );
        assert!(!bad.ok);
        assert_eq!(bad.verdict, "Failed 2 mesh checks.");
        assert_eq!(
            bad.failed_checks,
            [
                "Zero or negative cell volume detected.  Minimum negative volume: -1.2e-20, Number of negative volume cells: 1",
                "Max skewness = 5.2, 7 highly skew faces detected which may impair the quality of the results",
            ]
        );
        assert_eq!(
            bad.to_string(),
            "3 cells, 12 faces, max non-orthogonality 12.5, Failed 2 mesh checks.\n  Zero or negative cell volume detected.  Minimum negative volume: -1.2e-20, Number of negative volume cells: 1\n  Max skewness = 5.2, 7 highly skew faces detected which may impair the quality of the results"
        );
        assert!(s.failed_checks.is_empty());
        assert!(!bad.only_a_few_bad_faces());
        // The dual mesh of the SC 24³ cell (log.checkMesh, trimmed).
        let dual = "    faces:            84481\n    cells:            12321\n \
             ***Max skewness = 7.70583073293, 1 highly skew faces detected which may impair the quality of the results\n\
             \nFailed 1 mesh checks.\n";
        let d = parse_check_mesh(dual);
        assert_eq!((d.skew_faces, d.max_skewness), (1, 7.70583073293));
        assert!(d.only_a_few_bad_faces());
        let worse = dual.replace(", 1 highly", ", 9 highly");
        assert!(!parse_check_mesh(&worse).only_a_few_bad_faces());
        let two = dual.replace("Failed 1 mesh", "Failed 2 mesh");
        assert!(!parse_check_mesh(&two).only_a_few_bad_faces());
        // 40³: a non-orthogonal face too (then the verdict counts two failed checks).
        let both = two.replace(
            " ***Max",
            " ***Number of non-orthogonality errors: 1.\n ***Max",
        );
        let b = parse_check_mesh(&both);
        assert_eq!((b.non_orthogonal_errors, b.skew_faces), (1, 1));
        assert!(b.only_a_few_bad_faces());
    }

    #[test]
    fn stagnation_needs_the_window_and_the_tolerance() {
        let mut w = StagnationWatch::new(Stagnation {
            window: 3,
            rel_tol: 1e-3,
            min_iterations: 5,
        });
        let qs = [1.0, 1.5, 1.8, 1.9, 1.95, 1.999, 2.0, 2.0, 2.0, 2.0];
        let first = qs.iter().position(|&q| w.push(q));
        assert_eq!(first, Some(8));
        // A transient that crosses its start value: Q_7 = Q_3, but Q went up in between.
        let mut w = StagnationWatch::new(Stagnation {
            window: 4,
            rel_tol: 1e-3,
            min_iterations: 4,
        });
        let qs = [0.5, 0.8, 1.0, 1.2, 1.3, 1.25, 1.1, 1.2, 1.2, 1.2, 1.2, 1.2];
        let first = qs.iter().position(|&q| w.push(q));
        assert_eq!(first, Some(11));
    }

    #[test]
    fn gmsh_errors_leave_out_the_summary() {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("log.gmsh");
        std::fs::write(
            &log,
            "Info    : Meshing 2D...\nError   : Wrong topology of boundary mesh for parametrization\n\
             Error   : Wrong topology of boundary mesh for parametrization\nWarning : No tetrahedra in region 1\n\
             Error   : No elements in volume 1 \nError   : ------------------------------\n\
             Error   : Mesh generation error summary\nError   :     1 warning\nError   :     1 error\n\
             Error   : Check the full log for details\n",
        )
        .unwrap();
        assert_eq!(
            gmsh_errors(&log),
            "Wrong topology of boundary mesh for parametrization; No elements in volume 1"
        );
    }

    #[test]
    fn missing_openfoam_is_explained() {
        let empty = tempfile::tempdir().unwrap();
        let e = Openfoam::locate(None, Some(empty.path().as_os_str()), false).unwrap_err();
        assert_eq!(
            e.to_string(),
            "OpenFOAM not found: simpleFoam is not on PATH; install Debian's openfoam package \
             (apt-get install --no-install-recommends openfoam) or set flow.openfoam_dir"
        );
    }
}
