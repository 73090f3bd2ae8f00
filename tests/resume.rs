//! Checkpoints: a coupled native run interrupted mid-coupling (SIGTERM from outside, which
//! checkpoints and stops cleanly; SIGKILL, SIGTERM and SIGINT at chosen points through
//! `PORETRAP_FAULT`) and resumed with `poretrap run --resume` ends with the same bytes as an
//! uninterrupted run: every file of the run folder but the timing fields and files listed in
//! [`TIMING_FILES`] and [`TIMED_TABLES`].

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::poretrap;
use sha2::Digest;

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The quickstart pack cropped to 48³, 14 µm particles at 5 %: ~155 particles over one pore
/// volume, several re-solves after painting, captures and releases.
fn manifest() -> String {
    let pack = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/quickstart/pack.mhd");
    format!(
        "version: 1
name: resume
seed: 3
image:
  path: {}
  pore_label: 0
  crop: {{ origin: [0, 0, 0], size: [48, 48, 48] }}
flow: {{ solver: native, axis: x, pressure_drop: 1 Pa }}
particles: {{ diameter: 14 um, concentration: 5 % }}
coupling: {{ darcy_velocity: 1 mm/s, pore_volumes: 1.5, flow_update: 0.0002 }}
",
        pack.display()
    )
}

fn spawn(dir: &Path, out: &str) -> Child {
    Command::new(env!("CARGO_BIN_EXE_poretrap"))
        .args([
            "--quiet",
            "run",
            "m.yaml",
            "--out",
            out,
            "--checkpoint-every",
            "0",
        ])
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start poretrap")
}

/// Waits until checkpoints/x.json reports at least `solves` flow solves; returns its text.
fn wait_for_checkpoint(child: &mut Child, out: &Path, solves: usize) -> String {
    let json = out.join("checkpoints/x.json");
    let start = Instant::now();
    loop {
        if let Ok(text) = std::fs::read_to_string(&json) {
            let v: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
            if v["flow_solves"].as_u64().unwrap_or(0) >= solves as u64 {
                return text;
            }
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the run ended ({status}) before a checkpoint with {solves} flow solves");
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no checkpoint after 120 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// results.json without what legitimately differs between runs (wall times).
fn results_without_timings(out: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(out.join("results.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v.as_object_mut().unwrap().remove("timings_s");
    for f in v["flow"].as_array_mut().unwrap() {
        for t in ["time_s", "setup_s", "iterations_s"] {
            f.as_object_mut().unwrap().remove(t);
        }
    }
    // The particle solver's wall time and the rate derived from it; its step counts stay.
    let work = v["filtration"]["work"].as_object_mut().unwrap();
    work.remove("time_s");
    work.remove("particle_steps_per_s_per_thread");
    v
}

/// The particle series: vtk/particles.pvd and every frame it lists, in order.
fn particle_series(out: &Path) -> Vec<String> {
    let mut files = vec!["vtk/particles.pvd".to_string()];
    let mut frames: Vec<String> = std::fs::read_dir(out.join("vtk/particles"))
        .unwrap()
        .map(|e| format!("vtk/particles/{}", e.unwrap().file_name().to_string_lossy()))
        .collect();
    frames.sort();
    files.extend(frames);
    files
}

/// Every file under `dir`, relative, sorted.
fn files_under(dir: &Path) -> Vec<String> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.push(p.strip_prefix(root).unwrap().to_string_lossy().into_owned());
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// What legitimately differs between an interrupted-and-resumed run and an uninterrupted one:
/// results.json's timing fields (compared without them), the wall-time columns of the flow
/// tables (compared without them), and the files that describe the process rather than the
/// result: status.json (pid, start and update times), provenance.json (command, wall time,
/// `resumed`), .poretrap.lock (the pid).
const TIMING_FILES: [&str; 3] = ["status.json", "provenance.json", ".poretrap.lock"];

/// Tables with a wall-time column, by file and column name: compared without it.
const TIMED_TABLES: [(&str, &str); 2] = [
    ("tables/flow_solves_x.csv", "time_s"),
    ("tables/flow_convergence_x.csv", "elapsed_s"),
];

/// A CSV table without its `column`.
fn without_column(text: &str, column: &str) -> Vec<Vec<String>> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let drop = header.iter().position(|h| *h == column);
    assert!(drop.is_some(), "no column {column} in {header:?}");
    std::iter::once(header.join(","))
        .chain(lines.map(str::to_string))
        .map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(i, _)| Some(*i) != drop)
                .map(|(_, c)| c.to_string())
                .collect()
        })
        .collect()
}

fn assert_same_outputs(reference: &Path, resumed: &Path) {
    let series = particle_series(reference);
    let pvd = std::fs::read_to_string(reference.join("vtk/particles.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet ").count(), series.len() - 1, "{pvd}");
    let files = files_under(reference);
    assert_eq!(files, files_under(resumed), "the run folder's files");
    let mut differ = Vec::new();
    for f in &files {
        if f == "results.json" || TIMING_FILES.contains(&f.as_str()) {
            continue;
        }
        let a = std::fs::read(reference.join(f)).unwrap();
        let b = std::fs::read(resumed.join(f)).unwrap();
        if let Some((_, column)) = TIMED_TABLES.iter().find(|(t, _)| *t == f.as_str()) {
            let (a, b) = (String::from_utf8_lossy(&a), String::from_utf8_lossy(&b));
            if without_column(&a, column) != without_column(&b, column) {
                differ.push(format!("{f} (other than its {column} column)"));
            }
            continue;
        }
        if a != b {
            differ.push(format!("{f} ({} vs {} bytes)", a.len(), b.len()));
        }
    }
    assert!(
        differ.is_empty(),
        "differ after resuming: {}",
        differ.join(", ")
    );
    assert_eq!(
        results_without_timings(reference),
        results_without_timings(resumed)
    );
    assert!(
        !resumed.join("checkpoints").exists(),
        "a finished run leaves no checkpoints"
    );
}

fn resume(dir: &Path, out: &Path) -> String {
    let o = poretrap(dir, &["run", "--resume", out.to_str().unwrap()]);
    assert!(o.ok(), "resume failed:\n{}", o.log());
    o.stderr
}

#[test]
fn killed_and_terminated_runs_resume_to_bit_identical_results() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("m.yaml"), manifest()).unwrap();

    // Uninterrupted reference (default cadence: no checkpoint but the final one).
    let o = poretrap(d, &["run", "m.yaml", "--out", "ref"]);
    assert!(o.ok(), "{}", o.log());
    let reference = d.join("ref");
    let summary = results_without_timings(&reference);
    let solves = summary["filtration"]["flow_solves"].as_u64().unwrap();
    assert!(
        solves >= 4,
        "the scene should re-solve the flow, got {solves}"
    );
    assert!(!reference.join("checkpoints").exists());
    // --force clears what is listed as poretrap's: every output of a particle run must be
    for e in std::fs::read_dir(&reference).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        use poretrap::pipeline::run_folder::{LOCK_FILE, RUN_OUTPUTS};
        assert!(
            name == LOCK_FILE || RUN_OUTPUTS.contains(&name.as_str()),
            "{name} is written by a run but not in RUN_OUTPUTS"
        );
    }

    // A damaged checkpoint (twenty scattered byte flips) is refused by its checksum, with the
    // file named, before any of it is decoded (it once panicked in the velocity sampler).
    let damaged = d.join("damaged");
    let mut child = spawn(d, "damaged");
    wait_for_checkpoint(&mut child, &damaged, 2);
    child.kill().unwrap();
    child.wait().unwrap();
    let file = damaged.join("checkpoints/x.bin");
    let mut bytes = std::fs::read(&file).unwrap();
    let recorded = hex(&bytes[bytes.len() - 32..]);
    let n = bytes.len();
    for k in 1..=20 {
        bytes[k * n / 21] ^= 0x5a;
    }
    std::fs::write(&file, &bytes).unwrap();
    let actual = hex(&sha2::Sha256::digest(&bytes[..n - 32]));
    let o = poretrap(d, &["run", "--resume", "damaged"]);
    assert_eq!(o.status, Some(1), "{}", o.log());
    assert_eq!(
        o.stderr.lines().last().unwrap_or_default(),
        format!(
            "error: damaged/checkpoints/x.bin: damaged: the SHA-256 of its contents is {actual}, the checkpoint recorded {recorded} (a disk or copy error, or an edit); it cannot be resumed"
        ),
        "{}",
        o.log()
    );
    assert!(!damaged.join("results.json").exists());

    // SIGTERM: the run checkpoints at the next interval boundary and exits with status 75.
    let termed = d.join("termed");
    let mut child = spawn(d, "termed");
    wait_for_checkpoint(&mut child, &termed, 1);
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(75), "{stderr}");
    assert!(
        stderr.contains("stopped on request (SIGTERM) after coupling interval ")
            && stderr.contains("; continue with `poretrap run --resume termed`"),
        "{stderr}"
    );
    assert!(!termed.join("results.json").exists());
    resume(d, &termed);
    assert_same_outputs(&reference, &termed);

    // A fault injected at a chosen point (PORETRAP_FAULT, `src/fault.rs`): SIGKILL or SIGTERM
    // during a flow re-solve, during the DEM, inside an atomic write (temp file written, not
    // yet renamed) and while the final outputs are written (and SIGINT, Ctrl-C, once: it is
    // handled as SIGTERM). Every one resumes to the same bytes.
    let faults = ["flow_solve:2", "dem:30", "write:100", "outputs:1"]
        .into_iter()
        .flat_map(|p| [(p, "KILL"), (p, "TERM")])
        .chain([("dem:30", "INT")]);
    for (point, signal) in faults {
        let name = format!("{}_{signal}", point.replace(':', "_"));
        let out = d.join(&name);
        let o = Command::new(env!("CARGO_BIN_EXE_poretrap"))
            .args(["--quiet", "run", "m.yaml", "--out", &name])
            .args(["--checkpoint-every", "0"])
            .env("PORETRAP_FAULT", format!("{point}:{signal}"))
            .current_dir(d)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        use std::os::unix::process::ExitStatusExt;
        match (signal, point) {
            ("KILL", _) => {
                assert_eq!(o.status.signal(), Some(libc::SIGKILL), "{name}: {stderr}")
            }
            // after the last interval there is no boundary left to stop at: the run ends
            ("TERM", "outputs:1") => {
                assert!(o.status.success(), "{name}: {stderr}");
                assert_same_outputs(&reference, &out);
                continue;
            }
            _ => {
                assert_eq!(o.status.code(), Some(75), "{name}: {stderr}");
                assert!(
                    stderr.contains(&format!(
                        "stopped on request (SIG{signal}) after coupling interval "
                    )),
                    "{name}: {stderr}"
                );
            }
        }
        assert!(!out.join("results.json").exists(), "{name}: results.json");
        let status = std::fs::read_to_string(out.join("status.json")).unwrap();
        let state = if signal == "KILL" {
            "running"
        } else {
            "stopped"
        };
        assert!(
            status.contains(&format!("\"state\": \"{state}\"")),
            "{name}: {status}"
        );
        let note = resume(d, &out);
        assert!(note.contains("resuming from"), "{name}: {note}");
        assert_same_outputs(&reference, &out);
        println!("{name}: resumed to the same outputs");
    }

    // A finished run has nothing to resume.
    let o = poretrap(d, &["run", "--resume", "ref"]);
    assert_eq!(o.status, Some(1));
    assert_eq!(
        o.stderr.trim(),
        "error: ref: nothing to resume: the run finished (results.json is there and no checkpoints/ are left)"
    );
}
