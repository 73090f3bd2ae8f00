//! Signals and external solvers (issue 18): SIGTERM ends a run that cannot checkpoint (here a
//! flow-only OpenFOAM run) at once with exit status 143 and status.json "terminated", and
//! neither SIGTERM nor SIGKILL of poretrap leaves the solver running (proc::orphan).

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The pid of a live `name` process whose parent is `parent`, from /proc.
fn child_named(parent: u32, name: &str) -> Option<u32> {
    for entry in std::fs::read_dir("/proc").ok()?.flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            continue;
        };
        // pid (comm) state ppid ...
        let Some((comm, rest)) = stat.split_once(") ") else {
            continue;
        };
        let fields: Vec<&str> = rest.split(' ').collect();
        if comm.ends_with(name) && fields.get(1) == Some(&parent.to_string().as_str()) {
            return Some(pid);
        }
    }
    None
}

/// True once `pid` has exited (gone, or a zombie waiting for its new parent to reap it).
fn ended(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Err(_) => true,
        Ok(stat) => stat
            .split_once(") ")
            .is_some_and(|(_, rest)| rest.starts_with('Z') || rest.starts_with('X')),
    }
}

fn wait_for(what: &str, limit: Duration, mut f: impl FnMut() -> bool) {
    let start = Instant::now();
    while !f() {
        assert!(start.elapsed() < limit, "{what}: not within {limit:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn foam_manifest(dir: &Path, extra: &str) {
    let pack = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/quickstart/pack.mhd");
    std::fs::write(
        dir.join("m.yaml"),
        format!(
            "version: 1\nname: signals\nimage:\n  path: {}\n  pore_label: 0\n  crop: {{ origin: [0, 0, 0], size: [40, 40, 40] }}\nflow: {{ solver: openfoam, axis: x }}\n{extra}",
            pack.display()
        ),
    )
    .unwrap();
}

#[test]
fn sigterm_and_sigkill_never_leave_the_solver_running() {
    if Command::new("simpleFoam").arg("-help").output().is_err() {
        println!("skipping: simpleFoam not found");
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    foam_manifest(d, "");
    for signal in [libc::SIGTERM, libc::SIGINT, libc::SIGKILL] {
        let out = format!("o{signal}");
        let run = Command::new(env!("CARGO_BIN_EXE_poretrap"))
            .args(["--quiet", "run", "m.yaml", "--out", &out])
            .current_dir(d)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut solver = None;
        wait_for("simpleFoam started", Duration::from_secs(120), || {
            solver = child_named(run.id(), "simpleFoam");
            solver.is_some()
        });
        let solver = solver.unwrap();
        unsafe { libc::kill(run.id() as libc::pid_t, signal) };
        let output = run.wait_with_output().unwrap();
        wait_for("simpleFoam ended", Duration::from_secs(10), || {
            ended(solver)
        });
        if signal != libc::SIGKILL {
            let stderr = String::from_utf8_lossy(&output.stderr);
            let (code, name) = if signal == libc::SIGTERM {
                (143, "SIGTERM")
            } else {
                (130, "SIGINT")
            };
            assert_eq!(output.status.code(), Some(code), "{stderr}");
            assert_eq!(
                stderr.trim(),
                format!("error: {out}: terminated by {name}; this run cannot checkpoint (only native flow + native particle runs do): start it again")
            );
            let status = std::fs::read_to_string(d.join(&out).join("status.json")).unwrap();
            assert!(status.contains("\"state\": \"terminated\""), "{status}");
            assert!(!status.contains("\"started_unix_s\": 0,"), "{status}");
        }
        assert!(!d.join(&out).join("results.json").exists());
    }
}

/// step_time_limit: a solver past it is stopped with its process group, the error names the
/// step, the limit and the kept case, and the run folder says it failed.
#[test]
fn a_step_past_its_time_limit_is_stopped_and_named() {
    if Command::new("simpleFoam").arg("-help").output().is_err() {
        println!("skipping: simpleFoam not found");
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    // simpleFoam needs about 10 s on this crop; the meshing steps well under 1 s each
    foam_manifest(d, "step_time_limit: 3 s\n");
    let start = std::time::Instant::now();
    let output = Command::new(env!("CARGO_BIN_EXE_poretrap"))
        .args(["--quiet", "run", "m.yaml", "--out", "o"])
        .current_dir(d)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    println!("{stderr}({:.1} s)", start.elapsed().as_secs_f64());
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    let case = d.join("o/cases/openfoam_x");
    assert!(
        stderr.contains(&format!(
            "error: flow (OpenFOAM, axis x): simpleFoam was stopped: it ran past its wall-clock limit step_time_limit = 3.000 s from the manifest; the case is kept in o/cases/openfoam_x\nprocess didn't exit successfully: `WM_PROJECT_DIR={} {}` (in o/cases/openfoam_x) timed out after 3 s and was killed\n--- last 20 lines of o/cases/openfoam_x/log.simpleFoam ---\n",
            "/usr/share/openfoam", "/usr/bin/simpleFoam"
        )),
        "{stderr}"
    );
    assert!(case.join("log.simpleFoam").is_file());
    assert!(!d.join("o/results.json").exists());
    let status = std::fs::read_to_string(d.join("o/status.json")).unwrap();
    assert!(status.contains("\"state\": \"failed\""), "{status}");
    // no simpleFoam is left running in the case
    let left = std::fs::read_dir("/proc").unwrap().flatten().any(|e| {
        let p = e.path();
        std::fs::read_to_string(p.join("comm")).is_ok_and(|c| c.trim() == "simpleFoam")
            && std::fs::read_link(p.join("cwd")).is_ok_and(|c| c == case)
    });
    assert!(!left, "a simpleFoam is left running in {}", case.display());
}
