//! `poretrap export`: a sweep writes one self-contained folder per variant (plan.yaml with the
//! value applied, the image copied in, run.sh, job.sbatch) and a job array; a folder copied
//! elsewhere runs and gives the same permeability as running the manifest directly; bad --set
//! keys and values are refused with messages naming them.

use std::path::Path;

mod common;
use common::poretrap;

const MANIFEST: &str = "version: 1
name: sc-sweep
image: { path: sc.mhd }
flow: { solver: native, axis: x, pressure_drop: 1 Pa, sides: symmetry }
hpc: { time: '00:05:00', partition: short, modules: [openmpi], env: ['export OMP_NUM_THREADS=1'] }
";

fn setup(d: &Path) {
    let o = poretrap(
        d,
        &[
            "generate",
            "sc-array",
            "--solid-fraction",
            "0.216",
            "--cell-voxels",
            "12",
            "--cells",
            "2",
            "--out",
            "sc.mhd",
        ],
    );
    assert!(o.ok(), "{}", o.log());
    std::fs::write(d.join("m.yaml"), MANIFEST).unwrap();
}

fn files_under(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files_under(&p, out);
        } else {
            out.push(p);
        }
    }
}

#[test]
fn a_sweep_exports_self_contained_folders_that_run_anywhere() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    setup(d);
    let o = poretrap(
        d,
        &[
            "export",
            "m.yaml",
            "--to",
            "exp",
            "--set",
            "flow.axis=x,y",
            "--set",
            "flow.pressure_drop=1 Pa,2 Pa",
        ],
    );
    assert!(o.ok(), "{}", o.log());
    let exp = d.join("exp");
    assert_eq!(
        std::fs::read_to_string(exp.join("variants.tsv")).unwrap(),
        "index\tfolder\tflow.axis\tflow.pressure_drop\n0\tv000\tx\t1 Pa\n1\tv001\tx\t2 Pa\n2\tv002\ty\t1 Pa\n3\tv003\ty\t2 Pa\n"
    );
    let array = std::fs::read_to_string(exp.join("sweep.sbatch")).unwrap();
    for line in [
        "#SBATCH --array=0-3               # one task per variant, v000 .. v003",
        "#SBATCH --time=00:05:00           # hpc.time (default 01:00:00)",
        "#SBATCH --partition=short         # hpc.partition",
        "variant=$(printf 'v%03d' \"${SLURM_ARRAY_TASK_ID:?submit with sbatch: a job array task}\")",
    ] {
        assert!(array.lines().any(|l| l == line), "no line {line:?} in\n{array}");
    }
    let plan = std::fs::read_to_string(exp.join("v003/plan.yaml")).unwrap();
    assert!(
        plan.contains("  axis: y\n  pressure_drop: 2 Pa\n"),
        "{plan}"
    );
    assert!(plan.contains("  path: image/sc.mhd\n"), "{plan}");
    let run = std::fs::read_to_string(exp.join("v003/run.sh")).unwrap();
    assert!(
        run.contains("\nmodule load openmpi\nexport OMP_NUM_THREADS=1\n"),
        "{run}"
    );
    // Nothing in the folders points back at where they were written.
    let root = d.canonicalize().unwrap().display().to_string();
    let mut files = Vec::new();
    files_under(&exp, &mut files);
    for f in &files {
        let bytes = std::fs::read(f).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        assert!(!text.contains(&root), "{} names {root}", f.display());
    }

    // Move one variant folder elsewhere, remove the original tree, and run it by hand.
    let elsewhere = tempfile::tempdir().unwrap();
    let moved = elsewhere.path().join("copy-of-v002");
    let status = std::process::Command::new("cp")
        .args([
            "-r",
            exp.join("v002").to_str().unwrap(),
            moved.to_str().unwrap(),
        ])
        .status()
        .unwrap();
    assert!(status.success());
    let o = poretrap(d, &["run", "m.yaml", "--out", "direct"]);
    assert!(o.ok(), "{}", o.log());
    let direct: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("direct/results.json")).unwrap())
            .unwrap();
    drop(tmp);
    let out = std::process::Command::new("bash")
        .arg(moved.join("run.sh"))
        .env("PORETRAP", env!("CARGO_BIN_EXE_poretrap"))
        .current_dir(elsewhere.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let moved_results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(moved.join("run/results.json")).unwrap())
            .unwrap();
    // v002 is the y axis at 1 Pa: on a simple-cubic array k_y = k_x (cubic symmetry), and at
    // the same drive the run reproduces the manifest's own permeability to solver tolerance
    // (measured 1.5e-6 on the smoothed surface, whose level is stored in f32).
    let kx = direct["permeability"]["k_m2"].as_f64().unwrap();
    let ky = moved_results["permeability"]["k_m2"].as_f64().unwrap();
    assert_eq!(moved_results["permeability"]["axis"], "y");
    assert!((ky / kx - 1.0).abs() < 1e-5, "k_y {ky} vs k_x {kx}");
}

#[test]
fn bad_set_keys_and_values_are_refused_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    setup(d);
    let cases = [
        (
            "flow.axis=x,w",
            "error: m.yaml: --set flow.axis=w: flow.axis: unknown variant `w`, expected one of `x`, `y`, `z`, `all`",
        ),
        (
            "flow.pressure_drop=1",
            "error: m.yaml: --set flow.pressure_drop=1: flow.pressure_drop: expected a pressure such as '1 Pa', got '1'",
        ),
        (
            "flow.axis",
            "error: --set flow.axis: expected key=value[,value...] such as particles.diameter=8um,12um",
        ),
        (
            "hpc.tasks=0",
            "error: m.yaml: variant 0 (hpc.tasks=0): hpc.tasks: expected a positive count, got 0",
        ),
    ];
    for (set, expected) in cases {
        let o = poretrap(d, &["export", "m.yaml", "--to", "bad", "--set", set]);
        assert_eq!(o.status, Some(1), "{set}: {}", o.log());
        assert_eq!(o.stderr.trim(), expected, "{set}");
    }
    let o = poretrap(
        d,
        &["export", "m.yaml", "--to", "bad", "--set", "flow.axes=x"],
    );
    assert!(
        o.stderr
            .starts_with("error: m.yaml: --set flow.axes=x: flow.axes: unknown field `axes`, expected one of `solver`, `axis`"),
        "{}",
        o.stderr
    );
    assert!(
        !d.join("bad").exists(),
        "nothing is written for a refused sweep"
    );
}
