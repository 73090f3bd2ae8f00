//! A real scheduler: scripts/slurm-local.sh starts a single-node SLURM on loopback, an exported
//! 4-variant sweep (flow only, 24³ simple-cubic array, flow.axis × image.downsample) is
//! submitted as a job array, every task must end COMPLETED, and `poretrap collect` must give
//! the four permeabilities with the swept values as columns. Skips (saying why) only where the
//! machine cannot run slurmd.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

mod common;
use common::poretrap;

const MANIFEST: &str = "version: 1
name: sc-slurm
image: { path: sc.mhd }
flow: { solver: native, axis: x, pressure_drop: 1 Pa, sides: symmetry }
hpc: { time: '00:05:00' }
";

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/slurm-local.sh")
}

/// Stops the local cluster when the test ends, however it ends.
struct Cluster {
    dir: PathBuf,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new("bash")
            .arg(script())
            .arg("stop")
            .env("PORETRAP_SLURM_DIR", &self.dir)
            .status();
    }
}

fn slurm(cluster: &Cluster, program: &str, args: &[&str], cwd: &Path) -> String {
    let out = Command::new(program)
        .args(args)
        .current_dir(cwd)
        .env("SLURM_CONF", cluster.dir.join("slurm.conf"))
        .env("PORETRAP", env!("CARGO_BIN_EXE_poretrap"))
        .output()
        .unwrap_or_else(|e| panic!("{program}: {e}"));
    assert!(
        out.status.success(),
        "{program} {args:?}: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn a_sweep_runs_as_a_slurm_job_array_and_is_collected() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let cluster = Cluster {
        dir: std::env::temp_dir().join(format!("poretrap-slurm-test-{}", std::process::id())),
    };
    let start = Command::new("bash")
        .arg(script())
        .arg("start")
        .env("PORETRAP_SLURM_DIR", &cluster.dir)
        .output()
        .unwrap();
    if start.status.code() == Some(2) {
        println!(
            "skipping: this machine cannot run slurmd: {}",
            String::from_utf8_lossy(&start.stderr).trim()
        );
        return;
    }
    assert!(
        start.status.success(),
        "slurm-local.sh start: {}",
        String::from_utf8_lossy(&start.stderr)
    );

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
    let o = poretrap(
        d,
        &[
            "export",
            "m.yaml",
            "--to",
            "sweep",
            "--set",
            "flow.axis=x,y",
            "--set",
            "image.downsample=1,2",
        ],
    );
    assert!(o.ok(), "{}", o.log());
    let sweep = d.join("sweep");
    let job = slurm(&cluster, "sbatch", &["--parsable", "sweep.sbatch"], &sweep);
    let job = job.trim().split(';').next().unwrap().to_string();

    // Wait for the array to leave the queue, then read every task's final state.
    let t0 = Instant::now();
    while !slurm(&cluster, "squeue", &["-h", "-j", &job], &sweep)
        .trim()
        .is_empty()
    {
        assert!(
            t0.elapsed() < Duration::from_secs(90),
            "job array {job} still queued after 90 s"
        );
        std::thread::sleep(Duration::from_millis(500));
    }
    let show = slurm(&cluster, "scontrol", &["show", "job", &job, "-o"], &sweep);
    let states: Vec<&str> = show
        .lines()
        .filter_map(|l| l.split_whitespace().find(|w| w.starts_with("JobState=")))
        .collect();
    assert_eq!(states, vec!["JobState=COMPLETED"; 4], "{show}");
    println!(
        "job array {job}: 4 tasks COMPLETED in {:.1} s",
        t0.elapsed().as_secs_f64()
    );

    let o = poretrap(d, &["collect", "sweep"]);
    assert!(o.ok(), "{}", o.log());
    assert_eq!(
        o.stdout.trim(),
        format!(
            "4 of 4 variants have results; table in {0}/collected.csv and {0}/collected.json",
            "sweep"
        )
    );
    let csv = std::fs::read_to_string(sweep.join("collected.csv")).unwrap();
    println!("{csv}");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        header[..4],
        ["variant", "flow.axis", "image.downsample", "status"]
    );
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (k, axis) = (col("permeability.k_m2"), col("permeability.axis"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let swept: Vec<(&str, &str, &str, &str)> =
        rows.iter().map(|r| (r[0], r[1], r[2], r[3])).collect();
    assert_eq!(
        swept,
        vec![
            ("v000", "x", "1", "done"),
            ("v001", "x", "2", "done"),
            ("v002", "y", "1", "done"),
            ("v003", "y", "2", "done"),
        ]
    );
    for r in &rows {
        assert_eq!(r[axis], r[1], "the run solved along the swept axis");
    }
    let kv: Vec<f64> = rows.iter().map(|r| r[k].parse().unwrap()).collect();
    // Cubic symmetry: k_x = k_y at each resolution, to solver tolerance (1.5e-6 measured).
    assert!((kv[0] / kv[2] - 1.0).abs() < 1e-5, "{kv:?}");
    assert!((kv[1] / kv[3] - 1.0).abs() < 1e-5, "{kv:?}");
    // Coarsening by 2 (a coarse voxel is pore when half its voxels are) opens the throats.
    assert!(kv[1] > kv[0], "{kv:?}");
    // The same manifest run directly gives v000's permeability bit for bit.
    let o = poretrap(d, &["run", "m.yaml", "--out", "direct"]);
    assert!(o.ok(), "{}", o.log());
    let direct: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("direct/results.json")).unwrap())
            .unwrap();
    assert_eq!(direct["permeability"]["k_m2"].as_f64().unwrap(), kv[0]);
    drop(cluster);
}
