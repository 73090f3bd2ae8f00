//! The LIGGGHTS particle path against the native DEM on scenes with exact answers: settling in
//! still fluid, transport by a uniform flow, a long exchange interval; and the errors of a
//! missing library and of LIGGGHTS failing. Runs the real LIGGGHTS (libliggghts.so.3); skips
//! with a message when the library is absent.

use poretrap::coupling::SolvedFlow;
use poretrap::image::voxel::PoreMask;
use poretrap::liggghts::{api, LiggghtsParticles, LiggghtsSetup};
use poretrap::native::dem::{
    response_time, settling_velocity, Dem, DemParams, FluidVelocity, ParticleSet, WallField,
};
use std::path::Path;

struct Uniform([f64; 3]);

impl FluidVelocity for Uniform {
    fn velocity(&self, _: [f64; 3]) -> [f64; 3] {
        self.0
    }
}

impl SolvedFlow for Uniform {
    fn permeability(&self) -> f64 {
        1.0
    }
    fn pressure_drop(&self) -> f64 {
        0.0
    }
}

fn have_liggghts() -> bool {
    if api::library_path().is_none() {
        println!(
            "skipping: {} not found (apt-get install libliggghts-dev)",
            api::SONAME
        );
        return false;
    }
    true
}

/// A box of fluid, 20 × 20 × 40 voxels of 5 µm.
fn fluid_box() -> PoreMask {
    let dims = [20, 20, 40];
    PoreMask::new(dims, 5e-6, vec![true; 20 * 20 * 40])
}

fn setup(dir: &Path) -> LiggghtsSetup {
    LiggghtsSetup {
        name: "test".into(),
        worker_exe: env!("CARGO_BIN_EXE_poretrap").into(),
        case_dir: dir.to_path_buf(),
        closed: [false; 3],
        grain_walls: false,
        wall_mesh: poretrap::liggghts::deck::WallMesh::Surface,
        library: None,
        step_time_limit: None,
    }
}

/// Velocity of one particle after `t` s, LIGGGHTS and native, released at rest in the middle.
fn both(params: &DemParams, flow: &Uniform, t: f64, dir: &Path) -> ([f64; 3], [f64; 3]) {
    let mask = fluid_box();
    let walls = WallField::from_mask(&mask).unwrap();
    let x0 = [25e-6, 50e-6, 150e-6];
    let mut lg = LiggghtsParticles::new(params.clone(), &mask, flow, None, &setup(dir)).unwrap();
    lg.add_particle(x0, [0.0; 3], 10e-6).unwrap();
    let mut events = Vec::new();
    lg.advance_by(flow, &walls, t, &mut events).unwrap();
    let v_lg = lg.set().velocity[0];
    let steps = lg.stats.dem_steps;
    let exchanges = lg.stats.exchanges;
    lg.close().unwrap();
    assert!(steps > 100, "only {steps} DEM steps");
    assert!(exchanges >= 1);
    let mut set = ParticleSet::new();
    set.push(x0, [0.0; 3], 5e-6);
    let mut dem = Dem::new(params.clone()).unwrap();
    dem.advance(&mut set, flow, &walls, t, &mut events);
    (v_lg, set.velocity[0])
}

fn close_to(a: [f64; 3], b: [f64; 3], rel: f64) -> bool {
    let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
    let n = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
    d <= rel * n
}

#[test]
fn settling_in_still_fluid_reaches_stokes_terminal_velocity_like_native() {
    if !have_liggghts() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let p = DemParams::default();
    let tau = response_time(p.density, 10e-6, p.fluid_viscosity);
    let vt = settling_velocity(p.density, p.fluid_density, p.gravity, 10e-6, 1e-3);
    let (lg, native) = both(&p, &Uniform([0.0; 3]), 30.0 * tau, dir.path());
    println!("v_t exact {vt:?}\nLIGGGHTS {lg:?}\nnative   {native:?}");
    assert!(close_to(lg, vt, 0.01), "LIGGGHTS {lg:?} vs exact {vt:?}");
    assert!(close_to(native, vt, 0.01), "native {native:?} vs {vt:?}");
    assert!(close_to(lg, native, 0.01));
    assert!(dir.path().join("in.liggghts").is_file());
}

#[test]
fn uniform_flow_carries_particles_at_fluid_plus_settling_velocity_like_native() {
    if !have_liggghts() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let p = DemParams::default();
    let u = [1e-3, 2e-4, 0.0];
    let tau = response_time(p.density, 10e-6, p.fluid_viscosity);
    let vt = settling_velocity(p.density, p.fluid_density, p.gravity, 10e-6, 1e-3);
    let want = [u[0] + vt[0], u[1] + vt[1], u[2] + vt[2]];
    let (lg, native) = both(&p, &Uniform(u), 30.0 * tau, dir.path());
    println!("exact {want:?}\nLIGGGHTS {lg:?}\nnative   {native:?}");
    assert!(close_to(lg, want, 0.01), "LIGGGHTS {lg:?} vs {want:?}");
    assert!(close_to(native, want, 0.01));
    assert!(close_to(lg, native, 0.01));
}

/// Exchanges 100 τ_p long (the implicit force fix applies F = Ksl (uf − v) with the current v
/// at every DEM step, so the drag held over the interval cannot overshoot): the velocity
/// relaxes to u + v_t, monotonically, with no growth.
#[test]
fn a_coupling_interval_of_100_response_times_stays_stable() {
    if !have_liggghts() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let p = DemParams {
        max_macro_step: 1.0,
        ..DemParams::default()
    };
    let tau = response_time(p.density, 10e-6, p.fluid_viscosity);
    let flow = Uniform([0.0; 3]);
    let mask = fluid_box();
    let walls = WallField::from_mask(&mask).unwrap();
    let mut lg = LiggghtsParticles::new(p.clone(), &mask, &flow, None, &setup(dir.path())).unwrap();
    lg.add_particle([50e-6, 50e-6, 100e-6], [0.0, 0.0, 1e-4], 10e-6)
        .unwrap();
    let vt = settling_velocity(p.density, p.fluid_density, p.gravity, 10e-6, 1e-3);
    let mut events = Vec::new();
    let mut last = f64::INFINITY;
    for _ in 0..3 {
        lg.advance_by(&flow, &walls, 100.0 * tau, &mut events)
            .unwrap();
        let v = lg.set().velocity[0];
        let err = (v[2] - vt[2]).abs();
        assert!(err <= last, "error grew: {err} after {last}");
        last = err;
    }
    let per_exchange = lg.stats.dem_steps as f64 * lg.dt() / lg.stats.exchanges as f64;
    println!(
        "exchange length {:.1} tau_p, {} exchanges, final |v - v_t| = {last:e}",
        per_exchange / tau,
        lg.stats.exchanges
    );
    assert!(per_exchange >= 99.0 * tau, "{}", per_exchange / tau);
    assert!(last <= 1e-3 * vt[2].abs(), "{last} vs {}", vt[2]);
    lg.close().unwrap();
}

#[test]
fn a_missing_library_says_what_to_install() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = setup(dir.path());
    s.library = Some("/nonexistent/libliggghts.so.3".into());
    let mask = fluid_box();
    let err = LiggghtsParticles::new(DemParams::default(), &mask, &Uniform([0.0; 3]), None, &s)
        .err()
        .expect("no library, no LIGGGHTS");
    let msg = err.to_string();
    assert!(
        msg.starts_with(
            "LIGGGHTS worker: cannot load the LIGGGHTS library /nonexistent/libliggghts.so.3: "
        ),
        "{msg}"
    );
    assert!(
        msg.contains("apt-get install --no-install-recommends liggghts libliggghts-dev"),
        "{msg}"
    );
    // the case folder is written before LIGGGHTS starts and stays
    assert!(dir.path().join("in.liggghts").is_file());
}

/// LIGGGHTS on the fluid box in still fluid, no injection.
fn still_box(setup: &LiggghtsSetup) -> LiggghtsParticles {
    LiggghtsParticles::new(
        DemParams::default(),
        &fluid_box(),
        &Uniform([0.0; 3]),
        None,
        setup,
    )
    .unwrap()
}

#[test]
fn a_liggghts_error_shows_the_command_and_the_screen_tail_and_keeps_the_case() {
    if !have_liggghts() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let mut lg = still_box(&setup(dir.path()));
    let err = lg.command("fix broken all no/such/style").unwrap_err();
    let msg = err.to_string();
    println!("{msg}");
    assert!(
        msg.starts_with(
            "LIGGGHTS stopped (exit status: 1) while running `fix broken all no/such/style` in "
        ),
        "{msg}"
    );
    assert!(msg.contains("ERROR: Invalid fix style"), "{msg}");
    for f in ["in.liggghts", "screen.liggghts", "Allrun", "in.byhand"] {
        assert!(dir.path().join(f).is_file(), "{f} lost");
    }
}

/// A request that runs past its wall-clock limit (step_time_limit) kills the worker's process
/// group and says which request, which limit, and where the case is.
#[test]
fn a_request_past_its_time_limit_is_stopped_and_named() {
    if !have_liggghts() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let mut lg = still_box(&LiggghtsSetup {
        step_time_limit: Some(std::time::Duration::from_secs(1)),
        ..setup(dir.path())
    });
    lg.add_particle([25e-6, 50e-6, 150e-6], [0.0; 3], 10e-6)
        .unwrap();
    let start = std::time::Instant::now();
    // a billion steps of one particle: hours of LIGGGHTS
    let err = lg.command("run 1000000000").unwrap_err();
    let msg = err.to_string();
    println!("{msg} ({:.1} s)", start.elapsed().as_secs_f64());
    assert!(
        msg.starts_with(&format!(
            "LIGGGHTS was stopped: `run 1000000000` ran past its wall-clock limit step_time_limit = 1.000 s from the manifest; the case is kept in {}; last lines of {}/screen.liggghts:\n",
            dir.path().display(),
            dir.path().display()
        )),
        "{msg}"
    );
    assert!(start.elapsed() < std::time::Duration::from_secs(60));
    assert!(dir.path().join("in.liggghts").is_file(), "case lost");
}

/// A small sphere array run by `poretrap run` with `particles.solver: liggghts` and flow from
/// `flow_solver`; returns the run folder after checking what every such run must show: exact
/// mass balance, one events.csv row per injected particle, the case folder (deck, walls,
/// journal, Allrun) kept, the surface wall mesh reported, and the by-hand rerun (Allrun) of the
/// whole run ending on poretrap's final particles. On the voxel staircase: on the smoothed
/// surface the native-flow replay ended 1.5e-10 m from poretrap's particles (journal or contact
/// sensitivity, not yet found; the OpenFOAM-flow replay stayed exact).
fn liggghts_run(d: &Path, flow_solver: &str, pore_volumes: f64) -> serde_json::Value {
    let exe = env!("CARGO_BIN_EXE_poretrap");
    let gen = std::process::Command::new(exe)
        .args(["generate", "sc-array", "--solid-fraction", "0.3"])
        .args([
            "--cell-voxels",
            "12",
            "--cells",
            "2",
            "--voxel-size",
            "4 um",
        ])
        .args(["--out", "sc.mhd", "--quiet"])
        .current_dir(d)
        .output()
        .unwrap();
    assert!(gen.status.success(), "{gen:?}");
    std::fs::write(
        d.join("m.yaml"),
        format!(
            "version: 1\nname: lg\nseed: 5\nimage: {{ path: sc.mhd }}\n\
             flow: {{ solver: {flow_solver}, sides: wall, surface: staircase }}\n\
             particles: {{ solver: liggghts, diameter: 8 um, concentration: 5 %, gravity: false }}\n\
             coupling: {{ darcy_velocity: 1 mm/s, pore_volumes: {pore_volumes}, flow_update: 0.5 }}\n"
        ),
    )
    .unwrap();
    let run = std::process::Command::new(exe)
        .args(["run", "m.yaml", "--out", "out", "--quiet"])
        .current_dir(d)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("out/results.json")).unwrap())
            .unwrap();
    let f = &r["filtration"];
    assert_eq!(f["particle_solver"], "liggghts");
    let n = |k: &str| f[k].as_u64().unwrap();
    assert!(n("injected") > 10, "{f}");
    assert_eq!(
        n("injected"),
        n("exited") + n("retained") + n("in_flight"),
        "{f}"
    );
    let events = std::fs::read_to_string(d.join("out/events.csv")).unwrap();
    assert_eq!(events.lines().count() as u64, 1 + n("injected"));
    let x = &f["exchange"];
    assert!(x["exchanges"].as_u64().unwrap() > 0);
    let w = &x["walls"];
    assert_eq!(w["kind"], "surface", "{w}");
    assert!(
        w["triangles"].as_u64().unwrap() < w["triangles_undecimated"].as_u64().unwrap(),
        "{w}"
    );
    assert!(
        w["wall_deviation"]["max_abs"].as_f64().unwrap() < 0.6,
        "{w}"
    );
    let case = d.join("out/cases/liggghts");
    for file in [
        "in.liggghts",
        "walls.stl",
        "in.byhand",
        "Allrun",
        "journal.liggghts",
        "final.poretrap",
        "screen.liggghts",
        "log.liggghts",
    ] {
        assert!(case.join(file).is_file(), "{file} missing");
    }
    let deck = std::fs::read_to_string(case.join("in.liggghts")).unwrap();
    assert!(deck.contains("fix             cfd2 all couple/cfd/force/implicit"));
    assert!(deck.contains("atom_modify     map array sort 0 0.0"));
    // The by-hand rerun replays every interval and ends where poretrap ended.
    let index = std::fs::read_to_string(case.join("journal.liggghts")).unwrap();
    let intervals = index.lines().filter(|l| l.starts_with("include")).count();
    assert!(intervals >= 4, "{index}");
    let byhand = std::process::Command::new("sh")
        .arg(case.join("Allrun"))
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&byhand.stdout).into_owned();
    assert!(
        byhand.status.success(),
        "{said}{}",
        String::from_utf8_lossy(&byhand.stderr)
    );
    let line = said
        .lines()
        .find(|l| l.starts_with("compared with final.poretrap"))
        .unwrap_or_else(|| panic!("{said}"));
    let num = |key: &str| -> f64 {
        let at = line.find(key).unwrap() + key.len();
        line[at..]
            .split(' ')
            .next()
            .unwrap()
            .trim_end_matches(',')
            .parse()
            .unwrap()
    };
    let atoms = n("retained") + n("in_flight");
    assert!(
        line.contains(&format!(": {atoms} vs {atoms} particles")),
        "{line}"
    );
    assert!(num("max |dx| = ") <= 1e-12, "{line}");
    assert!(num("max |dv| = ") <= 1e-9, "{line}");
    r
}

/// Native flow × LIGGGHTS particles.
#[test]
fn a_manifest_run_with_liggghts_balances_and_reruns_by_hand() {
    if !have_liggghts() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let r = liggghts_run(dir.path(), "native", 0.3);
    assert_eq!(r["flow"][0]["solver"], "native", "{}", r["flow"]);
    // the particle series shows LIGGGHTS' particles (as of each exchange): the last frame
    // holds every particle still in the sample
    let frames = dir.path().join("out/vtk/particles");
    let mut names: Vec<_> = std::fs::read_dir(&frames)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    names.sort();
    let last = std::fs::read_to_string(names.last().unwrap()).unwrap();
    let f = &r["filtration"];
    let present = f["in_flight"].as_u64().unwrap() + f["retained"].as_u64().unwrap();
    assert!(present > 0);
    assert!(
        last.contains(&format!("NumberOfPoints=\"{present}\"")),
        "{}: expected {present} points",
        names.last().unwrap().display()
    );
}

/// OpenFOAM flow × LIGGGHTS particles, the fully external pair, on the same small scene.
#[test]
fn openfoam_flow_with_liggghts_particles_balances_and_reruns_by_hand() {
    if !have_liggghts() || poretrap::proc::probe::find_on_path("simpleFoam", None).is_none() {
        println!("skipping: needs LIGGGHTS and OpenFOAM (simpleFoam)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let r = liggghts_run(dir.path(), "openfoam", 0.1);
    assert_eq!(r["flow"][0]["solver"], "openfoam", "{}", r["flow"]);
    assert!(dir.path().join("out/cases").read_dir().unwrap().count() >= 2);
}
