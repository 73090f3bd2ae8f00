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

fn k_of(dir: &Path, run: &str) -> f64 {
    let text = std::fs::read_to_string(dir.join(run).join("results.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["permeability"]["k_m2"].as_f64().unwrap()
}

#[test]
fn native_and_openfoam_agree_on_an_sc_cell() {
    if poretrap::proc::probe::find_on_path("simpleFoam", None).is_none() {
        println!("skipping: simpleFoam not on PATH (apt-get install openfoam)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (ok, log) = poretrap_parts(
        d,
        &[
            "generate",
            "sc-array",
            "--solid-fraction",
            "0.125",
            "--cell-voxels",
            "24",
            "--voxel-size",
            "10 um",
            "--out",
            "sc.mhd",
        ],
    );
    assert!(ok, "{log}");
    for solver in ["native", "openfoam"] {
        std::fs::write(
            d.join(format!("{solver}.yaml")),
            format!("version: 1\nname: sc\nimage: {{ path: sc.mhd }}\nflow:\n  solver: {solver}\n  sides: symmetry\n"),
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
