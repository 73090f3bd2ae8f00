//! `poretrap constitutive` on a tiny scene: a 2 × 2 grid of concentrations × Darcy velocities
//! through a 2×2×2 simple cubic array runs end to end, every run's particles balance exactly
//! (injected = exited + retained + in flight, and the event record holds each once), the study
//! writes its tables, plots and verdict, `--no-run` reproduces the analysis from the folders,
//! and bad options are refused with exact messages before anything runs.

use std::path::Path;

mod common;
use common::poretrap;

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// sc.mhd (32³ voxels of 2 µm, percolation diameter 15 µm) and m.yaml: 12 µm particles, two
/// pore volumes (the windows end one pore volume before the end of the record); 12 to 24
/// particles a run.
fn scene(dir: &Path) {
    let o = poretrap(
        dir,
        &[
            "generate",
            "sc-array",
            "--solid-fraction",
            "0.3",
            "--cell-voxels",
            "16",
            "--cells",
            "2",
            "--voxel-size",
            "2 um",
            "--out",
            "sc.mhd",
        ],
    );
    assert!(o.ok(), "{}", o.log());
    std::fs::write(
        dir.join("m.yaml"),
        "version: 1\nname: tiny\nseed: 5\nimage: { path: sc.mhd }\n\
         flow: { sides: wall, resolution_probes: 0 }\n\
         particles: { diameter: 12 um, concentration: 6 %, gravity: false }\n\
         coupling: { darcy_velocity: 1 mm/s, pore_volumes: 2 }\n\
         output: { flow_fields: [] }\n",
    )
    .unwrap();
}

#[test]
fn a_two_by_two_grid_runs_balances_and_is_judged() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scene(d);
    let args = [
        "constitutive",
        "m.yaml",
        "--concentrations",
        "3 %,6 %",
        "--velocities",
        "0.5 mm/s,1 mm/s",
        "--windows",
        "2",
        "--out",
        "study",
    ];
    let o = poretrap(d, &args);
    assert!(o.ok(), "{}", o.log());
    let study = d.join("study");
    for f in [
        "constitutive.json",
        "constitutive.csv",
        "windows.csv",
        "constitutive.md",
        "plots/entrapment_rate.svg",
        "plots/lambda_by_cell.svg",
    ] {
        assert!(study.join(f).is_file(), "{f} missing\n{}", o.log());
    }
    let c = json(&study.join("constitutive.json"));
    let runs = c["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 4, "{c}");
    let cells: Vec<(String, String)> = runs
        .iter()
        .map(|r| {
            (
                r["concentration_text"].as_str().unwrap().to_string(),
                r["velocity_text"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    assert_eq!(
        cells,
        [
            ("3 %", "0.5 mm/s"),
            ("3 %", "1 mm/s"),
            ("6 %", "0.5 mm/s"),
            ("6 %", "1 mm/s")
        ]
        .map(|(a, b)| (a.to_string(), b.to_string()))
    );
    for (i, r) in runs.iter().enumerate() {
        let n = |k: &str| r[k].as_u64().unwrap_or_else(|| panic!("run {i}: {k}"));
        // Mass balance, exact: the study's counts, the run's results.json and its event record.
        assert_eq!(
            n("injected"),
            n("exited") + n("retained") + n("in_flight"),
            "run {i}"
        );
        let folder = study.join(format!("v{i:03}/run"));
        let f = &json(&folder.join("results.json"))["filtration"];
        for k in ["injected", "exited", "retained", "in_flight"] {
            assert_eq!(f[k].as_u64(), Some(n(k)), "run {i}: {k}");
        }
        let events = std::fs::read_to_string(folder.join("events.csv")).unwrap();
        assert_eq!(events.lines().count() as u64 - 1, n("injected"), "run {i}");
        assert!(n("injected") > 0, "run {i}");
        // The windows count captures of the retained particles only.
        let ws = r["windows"].as_array().unwrap();
        assert!(!ws.is_empty(), "run {i}: {r}");
        let captures: u64 = ws.iter().map(|w| w["captures"].as_u64().unwrap()).sum();
        assert!(captures <= n("retained"), "run {i}");
        // The grid values reached the runs: c0 and u as asked.
        let c0 = [0.03, 0.03, 0.06, 0.06][i];
        let u = [5e-4, 1e-3, 5e-4, 1e-3][i];
        assert!(
            (r["concentration"].as_f64().unwrap() - c0).abs() < 1e-15,
            "{r}"
        );
        assert!(
            (r["darcy_velocity_m_s"].as_f64().unwrap() - u).abs() < 1e-15,
            "{r}"
        );
        assert!((r["nominal_flux_m_s"].as_f64().unwrap() - c0 * u).abs() < 1e-15 * c0 * u);
    }
    let sentence = c["verdict"]["sentence"].as_str().unwrap();
    assert!(
        sentence.starts_with("On the clean bed (the first window of each run), mean σ up to ")
            && sentence.contains(" Over whole runs (every window), mean σ up to "),
        "{sentence}"
    );
    let holds = c["verdict"]["holds"].as_str().unwrap();
    assert!(["yes", "no", "undecided"].contains(&holds), "{holds}");
    assert_eq!(c["verdict"]["holds"], c["clean_bed"]["verdict"]["holds"]);
    let md = std::fs::read_to_string(study.join("constitutive.md")).unwrap();
    assert!(md.contains(sentence), "{md}");
    assert!(o.stdout.contains(sentence), "{}", o.stdout);
    let csv = std::fs::read_to_string(study.join("constitutive.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "{csv}");
    // No temp file is left behind.
    for e in std::fs::read_dir(&study).unwrap() {
        let name = e.unwrap().file_name().into_string().unwrap();
        assert!(!name.ends_with(".tmp"), "{name}");
    }

    // The same folders analysed again give the same study.
    let o = poretrap(
        d,
        &[
            "constitutive",
            "--no-run",
            "--windows",
            "2",
            "--out",
            "study",
        ],
    );
    assert!(o.ok(), "{}", o.log());
    let again = json(&study.join("constitutive.json"));
    let checked = |v: serde_json::Value| {
        for k in ["runs", "clean_bed", "whole_runs", "verdict"] {
            assert!(v.get(k).is_some(), "{k}");
        }
        v
    };
    assert_eq!(checked(again), checked(c));
}

#[test]
fn bad_options_are_refused_with_exact_messages() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scene(d);
    std::fs::write(
        d.join("flow_only.yaml"),
        "version: 1\nname: flow\nimage: { path: sc.mhd }\nflow: { sides: wall }\n",
    )
    .unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &["--concentrations", "abc,0.1"],
            "error: --concentrations: expected a number such as '0.01', got 'abc' (it does not start with a number)",
        ),
        (
            &["--concentrations", "0.01"],
            "error: --concentrations: expected at least two values separated by commas, such as 0.005,0.01,0.02,0.04, got '0.01'",
        ),
        (
            &["--concentrations", "0.01,,0.02"],
            "error: --concentrations '0.01,,0.02': empty value in the list",
        ),
        (
            &["--concentrations", "1 %,0.01"],
            "error: --concentrations: '1 %' and '0.01' are the same value; the grid needs distinct values",
        ),
        (
            &["--concentrations", "0.5,150 %"],
            "error: --concentrations: expected volume fractions above 0 and below 1 (such as 0.005 or '0.5 %'), got '150 %'",
        ),
        (
            &["--velocities", "0.25,0.5"],
            "error: --velocities: expected a velocity such as '0.1 mm/s', got '0.25'",
        ),
        (
            &["--velocities", "1 mm/s,0 mm/s"],
            "error: --velocities: expected positive Darcy velocities (such as '0.5 mm/s'), got '0 mm/s'",
        ),
        (
            &["--set", "particles.concentration=0.1"],
            "error: --set particles.concentration: that is the studied concentration; give its values with --concentrations",
        ),
        (
            &["--set", "coupling.darcy_velocity=1 mm/s"],
            "error: --set coupling.darcy_velocity: that is the studied Darcy velocity; give its values with --velocities",
        ),
        (
            &["--set", "seed=1,2"],
            "error: --set seed: the constitutive study fixes other keys to one value each, got 2 values (sweep them with `poretrap sweep`)",
        ),
        (
            &["--manifest-file", "flow_only.yaml"],
            "error: flow_only.yaml: no particles section: the constitutive study injects particles (give particles.diameter and particles.concentration)",
        ),
    ];
    for (extra, message) in cases {
        // Defaults, each replaced by the case's own option.
        let mut manifest = "m.yaml";
        let mut c = "0.05,0.1";
        let mut u = "0.5 mm/s,1 mm/s";
        let mut sets = Vec::new();
        match extra[0] {
            "--concentrations" => c = extra[1],
            "--velocities" => u = extra[1],
            "--set" => sets = vec!["--set", extra[1]],
            "--manifest-file" => manifest = extra[1],
            other => panic!("{other}"),
        }
        let mut args = vec![
            "constitutive",
            manifest,
            "--concentrations",
            c,
            "--velocities",
            u,
            "--out",
            "study",
        ];
        args.extend(sets);
        let o = poretrap(d, &args);
        assert!(!o.ok(), "{extra:?}: {}", o.log());
        assert_eq!(o.stderr.trim_end(), *message, "{extra:?}");
        assert!(
            !d.join("study").exists(),
            "{extra:?}: the study folder was written"
        );
    }
}
