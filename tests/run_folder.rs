//! A run folder belongs to one run (issue 18): a fresh run only into a new or empty folder,
//! `--force` clears poretrap's outputs first, a failed run leaves no results.json and says why
//! in status.json, a second run into a folder in use is refused, `post` refuses records of
//! another plan, and scenes that cannot run are refused by `check` with their numbers.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::poretrap;

/// The quickstart pack cropped to `n`³ (image path absolute, so the manifest can live anywhere).
fn manifest(n: usize, extra: &str) -> String {
    let pack = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/quickstart/pack.mhd");
    format!(
        "version: 1\nname: folder\nseed: 3\nimage:\n  path: {}\n  pore_label: 0\n  crop: {{ origin: [0, 0, 0], size: [{n}, {n}, {n}] }}\nflow: {{ solver: native, axis: x }}\n{extra}",
        pack.display()
    )
}

fn status(out: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(out.join("status.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn a_run_folder_is_new_forced_or_resumed_and_a_failure_leaves_no_result() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("m.yaml"), manifest(16, "")).unwrap();
    let o = poretrap(d, &["run", "m.yaml", "--out", "o"]);
    assert!(o.ok(), "{}", o.log());
    assert_eq!(status(&d.join("o"))["state"], "finished");
    // --force clears what is listed as poretrap's: every output of a flow run must be
    for e in std::fs::read_dir(d.join("o")).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        use poretrap::pipeline::run_folder::{LOCK_FILE, RUN_OUTPUTS};
        assert!(
            name == LOCK_FILE || RUN_OUTPUTS.contains(&name.as_str()),
            "{name} is written by a run but not in RUN_OUTPUTS"
        );
    }

    // The same folder again: refused, nothing touched.
    let before = std::fs::read(d.join("o/results.json")).unwrap();
    let o = poretrap(d, &["run", "m.yaml", "--out", "o"]);
    assert_eq!(o.status, Some(1));
    assert_eq!(
        o.stderr.trim(),
        "error: o: the output folder is not empty (it holds plan.yaml, provenance.json, report.md, results.json and 3 more); a run writes only into a new or empty folder: give another --out, pass --force to clear poretrap's outputs from it first, or `poretrap run --resume o` to continue the run in it"
    );
    assert_eq!(std::fs::read(d.join("o/results.json")).unwrap(), before);

    // --force clears poretrap's outputs (a stale particle record included), not the user's.
    std::fs::write(d.join("o/events.csv"), "stale").unwrap();
    std::fs::write(d.join("o/notes.txt"), "mine").unwrap();
    let o = poretrap(d, &["run", "m.yaml", "--out", "o", "--force"]);
    assert!(o.ok(), "{}", o.log());
    assert!(!d.join("o/events.csv").exists());
    assert_eq!(
        std::fs::read_to_string(d.join("o/notes.txt")).unwrap(),
        "mine"
    );

    // A run that fails (here: the solver is allowed one iteration) leaves no results.json; the
    // previous one's is gone with --force, and status.json says why.
    let slab = manifest(16, "").replace("axis: x", "axis: x, max_iterations: 1, tolerance: 1e-12");
    std::fs::write(d.join("fail.yaml"), slab).unwrap();
    let o = poretrap(d, &["run", "fail.yaml", "--out", "o", "--force"]);
    assert_eq!(o.status, Some(1), "{}", o.log());
    assert!(!d.join("o/results.json").exists());
    let s = status(&d.join("o"));
    assert_eq!(s["state"], "failed", "{s}");
    let message = s["message"].as_str().unwrap();
    let last = o.stderr.trim().lines().last().unwrap();
    assert_eq!(format!("error: {message}"), last, "{s}");
}

#[test]
fn a_folder_in_use_is_refused_and_post_refuses_another_plans_records() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let particles = "particles: { diameter: 14 um, concentration: 5 % }\ncoupling: { darcy_velocity: 1 mm/s, pore_volumes: 0.3 }\n";
    std::fs::write(d.join("m.yaml"), manifest(40, particles)).unwrap();
    let mut first = Command::new(env!("CARGO_BIN_EXE_poretrap"))
        .args(["--quiet", "run", "m.yaml", "--out", "o"])
        .current_dir(d)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !d.join("o/status.json").exists() {
        assert!(start.elapsed() < Duration::from_secs(60), "no status.json");
        std::thread::sleep(Duration::from_millis(5));
    }
    let second = poretrap(d, &["run", "m.yaml", "--out", "o", "--force"]);
    let ended = first.try_wait().unwrap().is_some();
    if !ended {
        assert_eq!(second.status, Some(1), "{}", second.log());
        assert_eq!(
            second.stderr.trim(),
            format!(
                "error: o: another poretrap run is writing into this folder (process {}); wait for it to end or give another --out",
                first.id()
            )
        );
    }
    let out = first.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!ended, "the first run ended before the second started");

    // post of the finished run works; once plan.yaml is another plan, its records are refused.
    let o = poretrap(d, &["post", "o"]);
    assert!(o.ok(), "{}", o.log());
    let plan = d.join("o/plan.yaml");
    let text = std::fs::read_to_string(&plan).unwrap();
    std::fs::write(&plan, text.replace("seed: 3", "seed: 4")).unwrap();
    let o = poretrap(d, &["post", "o"]);
    assert_eq!(o.status, Some(1));
    let stderr = o.stderr.trim();
    assert!(
        stderr.starts_with("error: o: the records (sample.json, events.csv, tables/intervals.csv) were written by a run of another plan.yaml (sha256 ")
            && stderr.ends_with("): the folder mixes two runs; run again into a new folder or with --force"),
        "{stderr}"
    );
}

#[test]
fn check_refuses_scenes_that_would_inject_nothing_or_do_not_fit() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let cases = [
        (
            "particles: { diameter: 5 mm, concentration: 1 % }\n",
            "particles.diameter: 5.0000e-3 m is not smaller than the sample's cross-section (2.0000e-4 m on its short side, 40 voxels of 5.0000e-6 m): no particle fits through the inlet face",
        ),
        (
            "particles: { diameter: 10 um, concentration: 1e-300 }\n",
            "particles: the run would inject 5.405e-297 particles (concentration 1e-300 x porosity 0.3538 x bulk volume 8.0000e-12 m3 x 1 pore volumes / particle volume 5.2360e-16 m3); raise particles.concentration or coupling.pore_volumes, or take a larger sample",
        ),
    ];
    for (extra, message) in cases {
        std::fs::write(d.join("m.yaml"), manifest(40, extra)).unwrap();
        let o = poretrap(d, &["check", "m.yaml"]);
        assert_eq!(o.status, Some(1), "{}", o.log());
        assert_eq!(
            o.stderr.trim(),
            format!("error: m.yaml: {message}"),
            "{}",
            o.log()
        );
        let o = poretrap(d, &["run", "m.yaml", "--out", "o"]);
        assert_eq!(o.status, Some(1), "{}", o.log());
        assert!(o.stderr.contains(message), "{}", o.log());
        assert!(!d.join("o/results.json").exists());
        std::fs::remove_dir_all(d.join("o")).unwrap();
    }
}

#[test]
fn an_error_quoting_its_cause_prints_it_once() {
    let tmp = tempfile::tempdir().unwrap();
    let o = poretrap(tmp.path(), &["check", "missing.yaml"]);
    assert_eq!(o.status, Some(1));
    assert_eq!(
        o.stderr.trim(),
        "error: missing.yaml: cannot read the manifest: No such file or directory (os error 2)"
    );
}

/// Unmounts the tmpfs when the test ends, passed or not.
struct Mounted(std::path::PathBuf);

impl Drop for Mounted {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_filesystem_fails_the_run_cleanly() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let fs = d.join("tiny");
    std::fs::create_dir(&fs).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=2m", "tmpfs"])
        .arg(&fs)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        println!("skipping: cannot mount a 2 MB tmpfs here (needs root)");
        return;
    }
    let _guard = Mounted(fs.clone());
    // 64³ uncompressed: the flow field (~3 MB) does not fit in 2 MB
    let m = manifest(64, "output: { vtk_compression: none }\n")
        .replace("axis: x }", "axis: x, resolution_probes: 0 }");
    std::fs::write(d.join("m.yaml"), m).unwrap();
    let o = poretrap(d, &["run", "m.yaml", "--out", "tiny/o"]);
    assert_eq!(o.status, Some(1), "{}", o.log());
    assert_eq!(
        o.stderr.trim(),
        "error: writing tiny/o/vtk/flow_x.vti: No space left on device (os error 28)"
    );
    let out = fs.join("o");
    assert!(!out.join("results.json").exists());
    assert_eq!(status(&out)["state"], "failed");
    let left: Vec<String> = std::fs::read_dir(out.join("vtk"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(left.is_empty(), "no half-written file is left: {left:?}");
}
