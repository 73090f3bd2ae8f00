//! `poretrap run` with particles on a small scene: exact mass balance in results.json, in the
//! interval table and in events.csv; the same seed gives the same record.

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
}
