//! The OpenFOAM voxel route against exact permeabilities: square duct, plane channel, a simple
//! cubic sphere array (Zick & Homsy 1982), plus a broken case and a machine without OpenFOAM.
//! Runs the real OpenFOAM v1912; each test says why it skips when simpleFoam is missing.
//! OpenFOAM jobs run one at a time (a lock), case folders stay under CARGO_TARGET_TMPDIR.

use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

use poretrap::foam::case::{write_case, CaseSpec, FoamCase};
use poretrap::foam::results;
use poretrap::foam::run::{run_case, FlowResult, FoamError, Openfoam, Progress, RunOptions};
use poretrap::geom::{linear, volume, Axis, Dims};
use poretrap::image::voxel::PoreMask;
use poretrap::mesh::voxel_hex::SideCondition;
use poretrap::proc::supervise::{Cancel, ProcessBuilder};

/// One OpenFOAM job at a time: the test threads share two cores with other users.
static OPENFOAM: Mutex<()> = Mutex::new(());

fn openfoam(test: &str) -> Option<Openfoam> {
    match Openfoam::locate(None, None, false) {
        Ok(f) => Some(f),
        Err(e) => {
            eprintln!("skipping {test}: {e}");
            None
        }
    }
}

fn case_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("openfoam_voxel")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn mask(dims: Dims, voxel_size: f64, pore: impl Fn(usize, usize, usize) -> bool) -> PoreMask {
    let mut v = vec![false; volume(dims)];
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                v[linear(dims, i, j, k)] = pore(i, j, k);
            }
        }
    }
    PoreMask::new(dims, voxel_size, v)
}

fn solve(foam: &Openfoam, name: &str, m: &PoreMask, spec: &CaseSpec) -> (FoamCase, FlowResult) {
    let _one_at_a_time = OPENFOAM.lock().unwrap_or_else(|e| e.into_inner());
    let case = write_case(&case_dir(name), m, spec).expect("case renders");
    let mut report = |p: &Progress| {
        if p.iteration % 100 == 0 {
            eprintln!(
                "{name}: iteration {} Q = {:e} m3/s",
                p.iteration, p.flow_rate
            );
        }
    };
    // A hung solver fails the test instead of stalling the suite.
    let opts = RunOptions {
        progress: Some(&mut report),
        solver_timeout: Some(poretrap::proc::limit::StepLimit::new(
            Some(std::time::Duration::from_secs(600)),
            std::time::Duration::ZERO,
        )),
        ..RunOptions::default()
    };
    let rt = tokio::runtime::Runtime::new().unwrap();
    let t = Instant::now();
    let r = rt
        .block_on(run_case(foam, &case, opts, &Cancel::new()))
        .unwrap_or_else(|e| panic!("{e}"));
    eprintln!(
        "{name}: {} cells, {} iterations (stagnated: {}), k = {:e} m2, {:.1} s in all; steps {:?}",
        r.mesh.cells,
        r.iterations,
        r.stagnated,
        r.permeability,
        t.elapsed().as_secs_f64(),
        r.timings
            .iter()
            .map(|(s, d)| format!("{s} {:.2} s", d.as_secs_f64()))
            .collect::<Vec<_>>()
    );
    (case, r)
}

fn spec(axis: Axis, sides: SideCondition) -> CaseSpec {
    CaseSpec {
        axis,
        sides,
        pressure_drop: 1.0,
        viscosity: 1e-3,
        density: 1000.0,
        ..CaseSpec::default()
    }
}

/// Square duct of side s = 10 voxels, 20 long, one solid voxel layer around:
/// k = 0.0351443 s² over the duct's own area (PHYSICS.md §2).
#[test]
fn square_duct_matches_the_exact_permeability() {
    let Some(foam) = openfoam("square_duct") else {
        return;
    };
    let (s, h) = (10usize, 1e-6);
    let m = mask([20, s + 2, s + 2], h, |_, j, k| {
        (1..=s).contains(&j) && (1..=s).contains(&k)
    });
    let (case, r) = solve(
        &foam,
        "square_duct",
        &m,
        &spec(Axis::X, SideCondition::Wall),
    );
    assert!(r.stagnated, "stopped on the iteration cap");
    assert!(r.mesh.ok && r.mesh.cells == 20 * s * s);
    assert_eq!(r.mesh.max_non_orthogonality, 0.0);
    let side = s as f64 * h;
    let k_duct = r.permeability * case.bulk_area() / (side * side);
    let exact = 0.0351443 * side * side;
    let err = k_duct / exact - 1.0;
    eprintln!(
        "square duct, 10 cells across: k/s^2 = {:.6}, exact 0.0351443, error {:+.2} %",
        k_duct / side / side,
        100.0 * err
    );
    // Second-order FV with the wall half a cell away over-predicts by O((1/N)^2): +3.8 % at N = 10.
    assert!(err > 0.0 && err < 0.05, "error {err}");

    // The velocity lands on the right voxels: zero in the wall layer, largest on the axis,
    // symmetric across the duct, and the cell centres of the mesh are the voxel centres.
    let u = &r.velocity;
    let d = m.dims;
    assert_eq!(u[linear(d, 10, 0, 5)], [0.0; 3]);
    let centre = u[linear(d, 10, 5, 5)][0];
    assert!(centre > 0.0);
    assert!(u[linear(d, 10, 1, 5)][0] < 0.35 * centre);
    let mirror = u[linear(d, 10, 10 - 4, 5)][0] / u[linear(d, 10, 5, 5)][0];
    assert!((mirror - 1.0).abs() < 1e-6, "{mirror}");
    let a = u[linear(d, 10, 2, 7)][0];
    let b = u[linear(d, 10, 7, 2)][0];
    assert!((a / b - 1.0).abs() < 1e-6, "{a} vs {b}");
    check_cell_centres(&foam, &case);
}

/// Runs writeCellCentres on the final mesh and checks cell c sits at the centre of voxel
/// `case.cells[c]`.
fn check_cell_centres(foam: &Openfoam, case: &FoamCase) {
    let p = foam
        .step(&case.dir, "postProcess", "writeCellCentres")
        .args(["-func", "writeCellCentres", "-latestTime"]);
    let rt = tokio::runtime::Runtime::new().unwrap();
    rt.block_on(p.run(&Cancel::new()))
        .unwrap_or_else(|e| panic!("{e}"));
    let t = results::newest_time_dir(&case.dir).unwrap();
    let c = results::read_vector_field(&t.join("C"), case.cells.len()).unwrap();
    for (cell, &voxel) in case.cells.iter().enumerate() {
        let ijk = poretrap::geom::unlinear(case.dims, voxel);
        for a in 0..3 {
            let want = (ijk[a] as f64 + 0.5) * case.voxel_size;
            assert!(
                (c[cell][a] - want).abs() < 1e-3 * case.voxel_size,
                "cell {cell}"
            );
        }
    }
}

/// Plane channel of gap h = 10 voxels between solid layers, symmetry planes on the open sides:
/// k = h²/12 over the gap's area.
#[test]
fn plane_channel_matches_h2_over_12() {
    let Some(foam) = openfoam("plane_channel") else {
        return;
    };
    let (g, h) = (10usize, 1e-6);
    let m = mask([20, 4, g + 2], h, |_, _, k| (1..=g).contains(&k));
    let (case, r) = solve(
        &foam,
        "plane_channel",
        &m,
        &spec(Axis::X, SideCondition::Symmetry),
    );
    assert!(r.stagnated);
    let gap = g as f64 * h;
    let k_gap = r.permeability * case.bulk_area() / (4.0 * h * gap);
    let err = k_gap / (gap * gap / 12.0) - 1.0;
    eprintln!(
        "plane channel, 10 cells across: error {:+.3} % against h^2/12",
        100.0 * err
    );
    // Central differences are exact on the parabola inside; the one-sided wall gradient
    // (u_P - 0)/(dx/2) lifts the profile by G dx^2/(8 mu) and the midpoint sum of the cells
    // adds dx^2/12 more: k is high by exactly 2/N^2 (+2 % at N = 10).
    assert!((err - 2.0 / (g * g) as f64).abs() < 1e-4, "error {err}");
}

/// Simple cubic cell with a centred sphere, solid fraction c; a voxel is solid when its centre
/// is inside the sphere. Flow along x, symmetry sides.
fn sc_cell(n: usize, c: f64, voxel: f64) -> (PoreMask, f64) {
    let a = (3.0 * c / (4.0 * std::f64::consts::PI)).cbrt() * n as f64;
    let half = n as f64 / 2.0;
    let m = mask([n, n, n], voxel, |i, j, k| {
        let r2 = [i, j, k]
            .iter()
            .map(|&x| (x as f64 + 0.5 - half).powi(2))
            .sum::<f64>();
        r2 > a * a
    });
    (m, a * voxel)
}

/// Zick & Homsy (1982), SC, c = 0.125: K = 4.292, k = 2a²/(9cK).
#[test]
fn sc_sphere_array_matches_zick_and_homsy() {
    let Some(foam) = openfoam("sc_sphere_array") else {
        return;
    };
    let (n, c) = (24, 0.125);
    let (m, a) = sc_cell(n, c, 1e-6);
    let t = Instant::now();
    let (_, r) = solve(
        &foam,
        "sc_c0.125_24",
        &m,
        &spec(Axis::X, SideCondition::Symmetry),
    );
    let wall = t.elapsed().as_secs_f64();
    let k_zh = 2.0 * a * a / (9.0 * c * 4.292);
    let err = r.permeability / k_zh - 1.0;
    eprintln!(
        "SC c = 0.125 at {n}^3 (voxel solid fraction {:.4}): k = {:e} m2, Zick & Homsy {:e} m2, error {:+.2} %, {:.1} s wall",
        1.0 - m.porosity(),
        r.permeability,
        k_zh,
        100.0 * err,
        wall
    );
    assert!(r.stagnated);
    assert!(err.abs() < 0.05, "error {err}");
}

/// A corrupted fvSolution: the error names the command and shows the log tail, and the case
/// folder stays for inspection.
#[test]
fn a_broken_case_reports_command_and_log_tail() {
    let Some(foam) = openfoam("broken_case") else {
        return;
    };
    let _one_at_a_time = OPENFOAM.lock().unwrap_or_else(|e| e.into_inner());
    let m = mask([8, 6, 6], 1e-6, |_, j, k| {
        (1..5).contains(&j) && (1..5).contains(&k)
    });
    let dir = case_dir("broken_case");
    let case = write_case(&dir, &m, &spec(Axis::X, SideCondition::Wall)).unwrap();
    let fv = dir.join("system/fvSolution");
    let text = std::fs::read_to_string(&fv).unwrap();
    std::fs::write(&fv, text.replace("GAMG", "noSuchLinearSolver")).unwrap();
    let rt = tokio::runtime::Runtime::new().unwrap();
    let err = rt
        .block_on(run_case(
            &foam,
            &case,
            RunOptions::default(),
            &Cancel::new(),
        ))
        .unwrap_err();
    let msg = err.to_string();
    eprintln!("{msg}");
    assert!(matches!(err, FoamError::Step { ref step, .. } if step == "simpleFoam"));
    assert!(msg.contains("simpleFoam"), "{msg}");
    assert!(msg.contains(&format!("(in {})", dir.display())), "{msg}");
    assert!(msg.contains("exited with status 1"), "{msg}");
    assert!(
        msg.contains("noSuchLinearSolver"),
        "the log tail names the bad entry: {msg}"
    );
    assert!(msg.contains("log.simpleFoam"), "{msg}");
    assert!(dir.join("log.simpleFoam").is_file() && dir.join("system/controlDict").is_file());
}

/// No OpenFOAM on PATH: a message that says what to install.
#[test]
fn missing_openfoam_says_what_to_install() {
    let empty = tempfile::tempdir().unwrap();
    let err = Openfoam::locate(None, Some(empty.path().as_os_str()), false).unwrap_err();
    assert_eq!(
        err.to_string(),
        "OpenFOAM not found: simpleFoam is not on PATH; install Debian's openfoam package \
         (apt-get install --no-install-recommends openfoam) or set flow.openfoam_dir"
    );
}

/// The Allrun script alone reruns the case and gives the same flow rate (serial).
#[test]
fn allrun_reruns_the_case_by_hand() {
    let Some(foam) = openfoam("allrun") else {
        return;
    };
    let _one_at_a_time = OPENFOAM.lock().unwrap_or_else(|e| e.into_inner());
    let m = mask([10, 6, 6], 1e-6, |_, j, k| {
        (1..5).contains(&j) && (1..5).contains(&k)
    });
    let dir = case_dir("allrun");
    let mut s = spec(Axis::X, SideCondition::Wall);
    s.max_iterations = 300;
    write_case(&dir, &m, &s).unwrap();
    let p = ProcessBuilder::new(dir.join("Allrun"))
        .cwd(&dir)
        .env("WM_PROJECT_DIR", &foam.wm_project_dir)
        .log_file(dir.join("log.Allrun"));
    let rt = tokio::runtime::Runtime::new().unwrap();
    rt.block_on(p.run(&Cancel::new()))
        .unwrap_or_else(|e| panic!("{e}"));
    let q = results::read_flow_rate(&dir).unwrap();
    assert!(q > 0.0);
    assert!(dir.join("300/U").is_file());
}

/// Parallel run: decomposePar (simple) + mpirun -np 2 + reconstructPar gives the serial k.
#[test]
fn parallel_run_matches_serial() {
    let Ok(foam) = Openfoam::locate(None, None, true) else {
        eprintln!("skipping parallel_run: OpenFOAM or mpirun missing");
        return;
    };
    let m = mask([16, 8, 8], 1e-6, |_, j, k| {
        (1..7).contains(&j) && (1..7).contains(&k)
    });
    let serial = spec(Axis::X, SideCondition::Wall);
    let parallel = CaseSpec {
        processes: 2,
        ..serial.clone()
    };
    let (_, a) = solve(&foam, "duct_serial", &m, &serial);
    let (_, b) = solve(&foam, "duct_np2", &m, &parallel);
    assert!(b.stagnated);
    // The parallel stop (stopAt writeNow written into controlDict) takes effect a few
    // iterations after the serial one's signal (measured: 181 and 184), not at the iteration cap
    // (5000, where it ran before fileModificationSkew 0); 50 leaves room for a loaded machine,
    // where poretrap reads the log some iterations late.
    assert!(
        b.iterations <= a.iterations + 50,
        "serial stopped after {} iterations, parallel after {} (cap {})",
        a.iterations,
        b.iterations,
        parallel.max_iterations
    );
    let rel = (b.permeability / a.permeability - 1.0).abs();
    assert!(
        rel < 1e-4,
        "serial {} parallel {}",
        a.permeability,
        b.permeability
    );
}

/// Measurement, not a check: SC c = 0.216 at N³ (PORETRAP_SC_N, default 40), symmetry sides.
/// cargo test --release --test openfoam_voxel -- --ignored --nocapture sc_cell_c0216
#[test]
#[ignore = "a measurement of several seconds to minutes"]
fn sc_cell_c0216_timing() {
    let Some(foam) = openfoam("sc_cell_c0216_timing") else {
        return;
    };
    let n: usize = std::env::var("PORETRAP_SC_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(40);
    let c = 0.216;
    let (m, a) = sc_cell(n, c, 1e-6);
    let t = Instant::now();
    let (_, r) = solve(
        &foam,
        &format!("sc_c0.216_{n}"),
        &m,
        &spec(Axis::X, SideCondition::Symmetry),
    );
    let solver = r
        .timings
        .iter()
        .find(|(s, _)| s == "simpleFoam")
        .map(|(_, d)| d.as_secs_f64())
        .unwrap_or_default();
    // Zick & Homsy tabulate the drag factor K = 2a²/(9 c k).
    let k_over_a2 = r.permeability / (a * a);
    eprintln!(
        "SC c = 0.216 at {n}^3: {} cells, {} iterations, simpleFoam {solver:.1} s, all {:.1} s, k = {:e} m2, k/a^2 = {k_over_a2:.6}, K = 2a^2/(9ck) = {:.4}",
        r.mesh.cells,
        r.iterations,
        t.elapsed().as_secs_f64(),
        r.permeability,
        2.0 / (9.0 * c * k_over_a2)
    );
}

/// Native and OpenFOAM on throats one and two voxels wide (`zigzag`: a 2 x 2 duct that steps
/// one voxel sideways every `3 r` voxels, refined by r).
fn native_k(m: &PoreMask) -> f64 {
    use poretrap::native::stokes::{solve, Drive, Sides, StokesParams, WallClosure};
    // the linear closure: the discretisation OpenFOAM's voxel route shares
    let params = StokesParams {
        wall_closure: WallClosure::Linear,
        axis: Axis::X,
        drive: Drive::PressureDrop { pa: 1.0 },
        sides: Sides::Wall,
        viscosity: 1e-3,
        tolerance: 1e-9,
        max_iterations: 20_000,
        ..StokesParams::default()
    };
    let f = solve(m, &params, None, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"));
    assert!(f.converged);
    f.permeability_m2
}

fn zigzag(r: usize, h: f64) -> PoreMask {
    mask([12 * r, 8 * r, 4 * r], h / r as f64, |i, j, k| {
        let (i, j, k) = (i / r, j / r, k / r);
        (1..=2).contains(&k) && (1 + i / 3..=2 + i / 3).contains(&j)
    })
}

/// The two solvers put the pressure drop over the same length and the walls at the same place:
/// on a straight 2 x 2 duct (no tangential flow at the inlet and outlet) both give the discrete
/// value h²/16 exactly (one cell row each side of the axis: u = G h²/(4μ); the continuum duct
/// is 0.0351443 (2h)² / (4h)², so both are 78 % high at two voxels). Where a throat turns at a
/// voxel step they differ: the staggered native grid has no viscous stress on the velocity
/// normal to a wall face, OpenFOAM's cell-centred noSlip applies the full wall gradient to every
/// component, so OpenFOAM's throat is more resistive. Measured: +11.8 % native over OpenFOAM on
/// the zigzag at r = 1, +5.6 % at r = 2 (+2.3 % at r = 4): a discretisation difference that
/// halves with each refinement, not a convention mismatch.
#[test]
fn narrow_throats_straight_agree_exactly_steps_differ_by_discretisation() {
    let Some(foam) = openfoam("narrow_throats") else {
        return;
    };
    let h = 1e-6;
    let duct = mask([8, 4, 4], h, |_, j, k| {
        (1..=2).contains(&j) && (1..=2).contains(&k)
    });
    let (_, r) = solve(&foam, "duct2", &duct, &spec(Axis::X, SideCondition::Wall));
    let discrete = h * h / 16.0;
    let kn = native_k(&duct);
    eprintln!(
        "2 x 2 duct: OpenFOAM {:e}, native {kn:e}, discrete h^2/16 = {discrete:e}",
        r.permeability
    );
    assert!((r.permeability / discrete - 1.0).abs() < 1e-6);
    assert!((kn / discrete - 1.0).abs() < 1e-6);
    let mut diff = Vec::new();
    for refine in [1, 2] {
        let m = zigzag(refine, h);
        let (_, r) = solve(
            &foam,
            &format!("zigzag_r{refine}"),
            &m,
            &spec(Axis::X, SideCondition::Wall),
        );
        assert!(r.stagnated);
        let kn = native_k(&m);
        let d = kn / r.permeability - 1.0;
        eprintln!(
            "zigzag r = {refine}: native {kn:e}, OpenFOAM {:e}, native/OpenFOAM - 1 = {:+.2} %",
            r.permeability,
            100.0 * d
        );
        diff.push(d);
    }
    assert!(diff[0] > 0.05, "{diff:?}");
    assert!(diff[1] > 0.0 && diff[1] < 0.6 * diff[0], "{diff:?}");
}
