//! The straining threshold `inspect` and `plan` report is the one the particles meet: the
//! percolation diameter of the flow's pore surface on the grid the DEM builds its walls on (4×
//! finer than the image, not the image's voxels). On a sieve plate pierced by nine equal square
//! holes, particles 10 % above it never reach the outlet over two pore volumes, and particles
//! 10 % below it do.

use std::path::Path;

mod common;
use common::poretrap;

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn manifest(diameter_um: f64) -> String {
    format!(
        "version: 1
name: sieve
seed: 2
image: {{ path: sieve.mhd }}
flow: {{ axis: x, resolution_probes: 0 }}
particles:
  diameter: {diameter_um:.4} um
  concentration: 5 %
coupling:
  darcy_velocity: 1 mm/s
  pore_volumes: 2
"
    )
}

#[test]
fn particles_above_the_reported_threshold_never_exit_and_below_it_do() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = poretrap(
        d,
        &[
            "generate",
            "sieve",
            "--dims",
            "24,40,40",
            "--plate-at",
            "10",
            "--thickness",
            "4",
            "--hole",
            "6",
            "--holes-per-side",
            "3",
            "--voxel-size",
            "5 um",
            "--out",
            "sieve.mhd",
        ],
    );
    assert!(o.ok(), "{}", o.log());
    std::fs::write(d.join("plan.yaml"), manifest(10.0)).unwrap();
    let o = poretrap(d, &["plan", "plan.yaml", "--json"]);
    assert!(o.ok(), "{}", o.log());
    let plan: serde_json::Value = serde_json::from_str(&o.stdout).unwrap();
    // Six-voxel holes with flat walls: on the 4× grid, 24 fine voxels across, the centres
    // nearest the hole's middle are half a fine voxel off it: 23 fine voxels, 5.75 voxels
    // (the image's own voxel centres would give 5). Plan, inspect and the walls agree.
    let reported = plan["percolation_diameter_m"].as_f64().unwrap();
    let walls = plan["particle_walls"]["percolation_diameter_m"]
        .as_f64()
        .unwrap();
    assert!((reported - 28.75e-6).abs() < 1e-9, "{reported}");
    assert_eq!(walls, reported);
    assert_eq!(plan["percolation_refine"], 4);
    assert_eq!(plan["particle_walls"]["refine"], 4);
    let o = poretrap(d, &["inspect", "sieve.mhd", "--json"]);
    assert!(o.ok(), "{}", o.log());
    let inspect: serde_json::Value = serde_json::from_str(&o.stdout).unwrap();
    assert_eq!(
        inspect["percolation_diameter_m"]["x"].as_f64(),
        Some(reported)
    );
    assert_eq!(inspect["percolation_refine"], 4);

    let mut exited = Vec::new();
    for factor in [1.1, 0.9] {
        let name = format!("run_{factor}");
        std::fs::write(
            d.join(format!("{name}.yaml")),
            manifest(factor * walls * 1e6),
        )
        .unwrap();
        let o = poretrap(d, &["run", &format!("{name}.yaml"), "--out", &name]);
        assert!(o.ok(), "{}", o.log());
        let f = json(&d.join(&name).join("results.json"))["filtration"].clone();
        assert_eq!(
            f["work"]["wall_percolation_diameter_m"].as_f64(),
            Some(walls),
            "the run's walls are the plan's"
        );
        let n = |k: &str| f[k].as_u64().unwrap();
        assert_eq!(
            n("injected"),
            n("retained") + n("exited") + n("in_flight"),
            "{f}"
        );
        assert!(n("injected") >= 20, "{f}");
        exited.push(n("exited"));
    }
    assert_eq!(exited[0], 0, "10 % above the threshold: {exited:?}");
    assert!(exited[1] >= 5, "10 % below the threshold: {exited:?}");
}
