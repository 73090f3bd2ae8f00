//! `flow.solver: openfoam` end to end: the same SC cell through the native solver and through
//! OpenFOAM's voxel route (blockMesh + subsetMesh + simpleFoam), against each other and Zick &
//! Homsy. Skips with a message when OpenFOAM is not installed.

use std::path::Path;

mod common;
use common::poretrap;

fn poretrap_parts(dir: &Path, args: &[&str]) -> (bool, String) {
    let o = poretrap(dir, args);
    (o.ok(), o.log())
}

/// False (with a note) when OpenFOAM is not installed: the tests below then skip.
fn have_openfoam() -> bool {
    let found = poretrap::proc::probe::find_on_path("simpleFoam", None).is_some();
    if !found {
        println!("skipping: simpleFoam not on PATH (apt-get install openfoam)");
    }
    found
}

/// `sc.mhd` in `dir`: one simple-cubic cell, c = 0.125, `n`³ voxels of 10 µm.
fn sc_cell(dir: &Path, n: usize) {
    let n = n.to_string();
    let (ok, log) = poretrap_parts(
        dir,
        &[
            "generate",
            "sc-array",
            "--solid-fraction",
            "0.125",
            "--cell-voxels",
            &n,
            "--voxel-size",
            "10 um",
            "--out",
            "sc.mhd",
        ],
    );
    assert!(ok, "{log}");
}

fn k_of(dir: &Path, run: &str) -> f64 {
    let text = std::fs::read_to_string(dir.join(run).join("results.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["permeability"]["k_m2"].as_f64().unwrap()
}

#[test]
fn native_and_openfoam_agree_on_an_sc_cell() {
    if !have_openfoam() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    sc_cell(d, 24);
    // OpenFOAM's voxel route discretises the voxel staircase with the standard (linear)
    // no-slip term, so the native side of the comparison uses the same closure; the default
    // local-duct closure is checked against the exact references in the solver's own tests.
    for solver in ["native", "openfoam"] {
        std::fs::write(
            d.join(format!("{solver}.yaml")),
            format!("version: 1\nname: sc\nimage: {{ path: sc.mhd }}\nflow:\n  solver: {solver}\n  sides: symmetry\n  wall_closure: linear\n  resolution_probes: 0\n"),
        )
        .unwrap();
        let (ok, log) = poretrap_parts(d, &["run", &format!("{solver}.yaml"), "--out", solver]);
        assert!(ok, "{solver}: {log}");
    }
    let (k_native, k_foam) = (k_of(d, "native"), k_of(d, "openfoam"));
    let c: f64 = 0.125;
    let a = (3.0 * c / (4.0 * std::f64::consts::PI)).cbrt() * 24.0 * 10e-6;
    let k_zh = 2.0 * a * a / (9.0 * c * 4.292);
    println!("k native {k_native:e}, OpenFOAM {k_foam:e}, Zick & Homsy {k_zh:e}");
    assert!(
        (k_native / k_foam - 1.0).abs() < 0.02,
        "native {k_native:e} vs OpenFOAM {k_foam:e}"
    );
    assert!(
        (k_foam / k_zh - 1.0).abs() < 0.02,
        "OpenFOAM {k_foam:e} vs Zick & Homsy {k_zh:e}"
    );
    // The case stays in the run folder and reruns by hand.
    let case = d.join("openfoam/cases/openfoam_x");
    for f in [
        "Allrun",
        "system/controlDict",
        "system/fvSolution",
        "0.orig/U",
        "log.simpleFoam",
    ] {
        assert!(case.join(f).exists(), "case lacks {f}");
    }
}

/// A coupled run with OpenFOAM as the flow solver: the clean bed starts from rest, every
/// re-solve after deposition from the previous solution (tables/flow_solves_x.csv says which,
/// with the iterations; the log too, unless --quiet), and the interval table carries each re-solve's k.
#[test]
fn a_coupled_openfoam_run_warm_starts_its_re_solves() {
    if !have_openfoam() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (ok, log) = poretrap_parts(
        d,
        &[
            "generate",
            "grains",
            "--dims",
            "24,24,24",
            "--porosity",
            "0.35",
            "--radius",
            "4",
            "--seed",
            "3",
            "--voxel-size",
            "5 um",
            "--out",
            "g.mhd",
        ],
    );
    assert!(ok, "{log}");
    std::fs::write(
        d.join("m.yaml"),
        "version: 1\nname: coupled\nseed: 5\nimage: { path: g.mhd }\n\
         flow: { solver: openfoam, sides: wall }\n\
         particles: { diameter: 15 um, concentration: 5 %, gravity: false }\n\
         coupling: { darcy_velocity: 1 mm/s, pore_volumes: 0.5, flow_update: 0.002 }\n",
    )
    .unwrap();
    let o = poretrap(d, &["run", "m.yaml", "--out", "run"]);
    assert!(o.ok(), "{}", o.log());
    let table = std::fs::read_to_string(d.join("run/tables/flow_solves_x.csv")).unwrap();
    println!("{table}");
    let rows: Vec<Vec<&str>> = table
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert!(rows.len() >= 2, "no re-solve: {table}");
    let iterations = |r: &Vec<&str>| r[2].parse::<u64>().unwrap();
    assert_eq!(rows[0][1], "cold");
    assert_eq!(rows[0][6], "cases/openfoam_x");
    for (n, r) in rows.iter().enumerate().skip(1) {
        assert_eq!(r[1], "warm", "{table}");
        assert_eq!(r[6], format!("cases/openfoam_x_resolve{n}"));
        assert!(
            iterations(r) < iterations(&rows[0]),
            "a warm re-solve took as long as the cold clean bed: {table}"
        );
        let u0 = std::fs::read_to_string(d.join("run").join(r[6]).join("0.orig/U")).unwrap();
        assert!(u0.contains("internalField   nonuniform List<vector>"));
        assert!(d.join("run").join(r[6]).join("Allrun").is_file());
    }
    // the interval table holds the same k values, in the same order
    let intervals = std::fs::read_to_string(d.join("run/tables/intervals.csv")).unwrap();
    let mut ks: Vec<&str> = intervals
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(6).unwrap())
        .collect();
    ks.dedup();
    let solved: Vec<f64> = rows.iter().map(|r| r[4].parse().unwrap()).collect();
    let listed: Vec<f64> = ks.iter().map(|k| k.parse().unwrap()).collect();
    assert_eq!(listed, solved);
}

/// `flow.max_iterations` caps simpleFoam too (the controlDict's endTime): a run that reaches it
/// before the flow rate stagnates fails with the native solver's wording, writes no results and
/// keeps the case.
#[test]
fn an_openfoam_run_stopped_by_max_iterations_is_an_error_not_a_result() {
    if !have_openfoam() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    sc_cell(d, 12);
    std::fs::write(
        d.join("capped.yaml"),
        "version: 1\nname: sc\nimage: { path: sc.mhd }\nflow:\n  solver: openfoam\n  sides: symmetry\n  max_iterations: 7\n",
    )
    .unwrap();
    let (ok, log) = poretrap_parts(d, &["run", "capped.yaml", "--out", "capped"]);
    assert!(!ok, "a run capped at 7 iterations succeeded: {log}");
    let case = d.join("capped/cases/openfoam_x");
    let expected = String::from(
        "flow (OpenFOAM, axis x): not converged after 7 iterations (flow.max_iterations); the outlet flow rate still changes by more than 1e-5 over 50 iterations; the case is kept in capped/cases/openfoam_x"
    );
    assert!(log.contains(&expected), "expected\n{expected}\nin\n{log}");
    let control = std::fs::read_to_string(case.join("system/controlDict")).unwrap();
    assert!(control.contains("endTime         7;"), "{control}");
    assert!(case.join("log.simpleFoam").exists());
    assert!(!d.join("capped/results.json").exists());
}
