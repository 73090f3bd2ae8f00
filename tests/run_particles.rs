//! `poretrap run` with particles on a small scene: exact mass balance in results.json, in the
//! interval table and in events.csv; the same seed gives the same record. The run's post
//! outputs (plots, report.md, VTK) are there and read back, `poretrap post` recomputes the same
//! filtration section from the records, and broken records get exact errors.

use std::path::Path;

mod common;
use common::poretrap;

fn poretrap_parts(dir: &Path, args: &[&str]) -> (bool, String) {
    let o = poretrap(dir, args);
    (o.ok(), o.log())
}

const MANIFEST: &str = "version: 1
name: small
seed: 5
image: { path: sc.mhd }
flow: { sides: wall }
particles:
  diameter: 8 um
  concentration: 5 %
  gravity: false
coupling:
  darcy_velocity: 1 mm/s
  pore_volumes: 0.5
";

#[test]
fn a_small_filtration_run_balances_exactly_and_is_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (ok, log) = poretrap_parts(
        d,
        &[
            "generate",
            "sc-array",
            "--solid-fraction",
            "0.3",
            "--cell-voxels",
            "16",
            "--cells",
            "3",
            "--voxel-size",
            "2 um",
            "--out",
            "sc.mhd",
        ],
    );
    assert!(ok, "{log}");
    std::fs::write(d.join("m.yaml"), MANIFEST).unwrap();
    for out in ["a", "b"] {
        let (ok, log) = poretrap_parts(d, &["run", "m.yaml", "--out", out]);
        assert!(ok, "{log}");
    }
    let text = std::fs::read_to_string(d.join("a/results.json")).unwrap();
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    let f = &r["filtration"];
    let n = |k: &str| f[k].as_u64().unwrap();
    assert!(n("injected") > 20, "{f}");
    assert_eq!(
        n("injected"),
        n("exited") + n("retained") + n("in_flight"),
        "{f}"
    );
    let m = &f["mechanisms"];
    let mech: u64 = ["straining", "bridging", "deposition"]
        .iter()
        .map(|k| m[k].as_u64().unwrap())
        .sum();
    assert_eq!(mech, n("retained"));
    // The work report: every contact step is a particle step, every touching step a contact one.
    let w = &f["work"];
    let steps = |k: &str| w[k].as_u64().unwrap();
    assert!(
        steps("particle_steps") >= steps("contact_particle_steps"),
        "{w}"
    );
    assert!(
        steps("contact_particle_steps") >= steps("touching_particle_steps"),
        "{w}"
    );
    assert!(steps("touching_particle_steps") > 0, "{w}");
    assert!(
        w["particle_steps_per_s_per_thread"].as_f64().unwrap() > 0.0,
        "{w}"
    );
    // Every interval balances too.
    let table = std::fs::read_to_string(d.join("a/tables/intervals.csv")).unwrap();
    for line in table.lines().skip(1) {
        let c: Vec<u64> = line
            .split(',')
            .skip(2)
            .take(4)
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(c[0], c[1] + c[2] + c[3], "{line}");
    }
    // events.csv: one row per injected particle, fates adding up.
    let events = std::fs::read_to_string(d.join("a/events.csv")).unwrap();
    let rows: Vec<&str> = events.lines().skip(1).collect();
    assert_eq!(rows.len() as u64, n("injected"));
    let count = |fate: &str| {
        rows.iter()
            .filter(|r| r.split(',').nth(3) == Some(fate))
            .count() as u64
    };
    assert_eq!(count("exited"), n("exited"));
    assert_eq!(count("retained"), n("retained"));
    assert_eq!(count("in_flight"), n("in_flight"));
    // Same seed, same threads: the same record.
    assert_eq!(
        events,
        std::fs::read_to_string(d.join("b/events.csv")).unwrap()
    );
    check_post_outputs(&d.join("a"), n("injected"));
    check_post_command(d, &r["filtration"]);
}

/// Plots, report and VTK of a finished run.
fn check_post_outputs(run: &Path, injected: u64) {
    for name in ["effluent", "retention_profile", "rate_check"] {
        for ext in ["svg", "png"] {
            let p = run.join("plots").join(format!("{name}.{ext}"));
            assert!(p.is_file(), "{} missing", p.display());
        }
    }
    let report = std::fs::read_to_string(run.join("report.md")).unwrap();
    assert!(report.starts_with("# small: filtration report"), "{report}");
    assert!(
        report.contains("| effluent, −ln(c_out/c_in)/L |"),
        "{report}"
    );
    assert!(
        report.contains("![effluent](plots/effluent.png)"),
        "{report}"
    );
    // The particle series: every .vtp the .pvd lists reads back with vtkio, with its arrays.
    let pvd = std::fs::read_to_string(run.join("vtk/particles.pvd")).unwrap();
    let files: Vec<&str> = pvd
        .split("file=\"")
        .skip(1)
        .map(|s| s.split('"').next().unwrap())
        .collect();
    assert!(files.len() >= 10, "{pvd}");
    let mut max_points = 0;
    for f in &files {
        let vtk = vtkio::Vtk::import(run.join("vtk").join(f)).unwrap();
        let vtkio::model::DataSet::PolyData { pieces, .. } = vtk.data else {
            panic!("{f}: not poly data")
        };
        let vtkio::model::Piece::Inline(p) = &pieces[0] else {
            panic!("{f}: not inline")
        };
        let names: Vec<&str> = p
            .data
            .point
            .iter()
            .map(|a| match a {
                vtkio::model::Attribute::DataArray(d) => d.name.as_str(),
                vtkio::model::Attribute::Field { name, .. } => name.as_str(),
            })
            .collect();
        assert_eq!(
            names,
            ["diameter", "velocity", "state", "mechanism", "id"],
            "{f}"
        );
        max_points = max_points.max(p.num_points());
    }
    assert!(max_points > 0 && max_points as u64 <= injected);
    for f in ["vtk/captures.vtp", "vtk/pore_surface.vtp"] {
        let vtk = vtkio::Vtk::import(run.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(
            matches!(vtk.data, vtkio::model::DataSet::PolyData { .. }),
            "{f}"
        );
    }
}

/// `poretrap post` on a copy of the run: the same filtration section; broken records refused.
fn check_post_command(d: &Path, filtration: &serde_json::Value) {
    // What the solver reports about itself (work, timings, its name, the run's checks) is not
    // in the records, and the work differs between runs a and b.
    let without_work = |mut v: serde_json::Value| {
        for key in ["work", "particle_solver", "exchange", "checks"] {
            v.as_object_mut().unwrap().remove(key);
        }
        v
    };
    let filtration = &without_work(filtration.clone());
    let (ok, log) = poretrap_parts(d, &["post", "b"]);
    assert!(ok, "{log}");
    let text = std::fs::read_to_string(d.join("b/results.json")).unwrap();
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert!(
        r["filtration"]["work"].is_object(),
        "post keeps the run's work"
    );
    assert_eq!(r["filtration"]["particle_solver"], "native");
    assert_eq!(
        r["filtration"]["checks"]["outcome"], "completed",
        "post keeps the run's checks"
    );
    assert_eq!(&without_work(r["filtration"].clone()), filtration);
    // An interrupted run has no results.json: post writes one with the same section.
    std::fs::remove_file(d.join("b/results.json")).unwrap();
    let (ok, log) = poretrap_parts(d, &["post", "b"]);
    assert!(ok, "{log}");
    let text = std::fs::read_to_string(d.join("b/results.json")).unwrap();
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(&without_work(r["filtration"].clone()), filtration);
    assert!(
        r["note"].as_str().unwrap().contains("did not finish"),
        "{r}"
    );
    let events = std::fs::read_to_string(d.join("b/events.csv")).unwrap();
    let lines = events.lines().count();
    let cases = [
        (
            "events.csv",
            events[..events.len() - 3].to_string(),
            format!("error: b/events.csv:{lines}: the last line has no line end: the file is truncated"),
        ),
        (
            "events.csv",
            String::new(),
            "error: b/events.csv: the file is empty; expected the header line 'id,diameter_m,injected_s,fate,fate_s,x_m,y_m,z_m,mechanism,injected_x_m,injected_y_m,injected_z_m'".into(),
        ),
        (
            "events.csv",
            events.lines().take(3).map(|l| format!("{l}\n")).collect(),
            format!("error: b/events.csv: 2 particle rows, but the last row of b/tables/intervals.csv counts {} injected: one of the two files is incomplete", filtration["injected"]),
        ),
        (
            "tables/intervals.csv",
            "time_s,pore_volumes\n".into(),
            "error: b/tables/intervals.csv:1: expected the header 'time_s,pore_volumes,injected,exited,retained,in_flight,permeability_m2,pressure_drop_pa,painted_voxels', got 'time_s,pore_volumes'".into(),
        ),
    ];
    for (file, text, message) in cases {
        let path = d.join("b").join(file);
        let keep = std::fs::read(&path).unwrap();
        std::fs::write(&path, text).unwrap();
        let o = common::poretrap(d, &["post", "b"]);
        assert!(!o.ok(), "{file}: accepted\n{}", o.log());
        assert_eq!(o.stderr.trim_end(), message);
        std::fs::write(&path, keep).unwrap();
    }
}
