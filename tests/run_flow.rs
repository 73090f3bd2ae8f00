//! `poretrap run` end to end on small scenes: outputs, results.json keys, and k against an
//! exact reference (Zick & Homsy 1982 for a simple-cubic sphere array, PHYSICS.md §2).

use std::path::Path;

mod common;
use common::poretrap;

fn poretrap_parts(dir: &Path, args: &[&str]) -> (bool, String, String) {
    let o = poretrap(dir, args);
    (o.ok(), o.stdout, o.stderr)
}

#[test]
fn sc_cell_through_the_whole_pipeline_matches_zick_and_homsy() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (ok, _, err) = poretrap_parts(
        d,
        &[
            "generate",
            "sc-array",
            "--solid-fraction",
            "0.125",
            "--cell-voxels",
            "24",
            "--cells",
            "1",
            "--voxel-size",
            "10 um",
            "--out",
            "sc.mhd",
        ],
    );
    assert!(ok, "{err}");
    std::fs::write(
        d.join("m.yaml"),
        "version: 1\nname: sc\nimage: { path: sc.mhd }\nflow:\n  sides: symmetry\n  pressure_drop: 0.5 Pa\n",
    )
    .unwrap();
    let (ok, out, err) = poretrap_parts(d, &["run", "m.yaml", "--out", "run"]);
    assert!(ok, "{out}\n{err}");
    for f in [
        "plan.yaml",
        "results.json",
        "provenance.json",
        "vtk/flow_x.vti",
        "tables/flow_convergence_x.csv",
    ] {
        assert!(d.join("run").join(f).is_file(), "missing {f}");
    }
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("run/results.json")).unwrap())
            .unwrap();
    assert_eq!(r["permeability"]["axis"], "x");
    let k = r["permeability"]["k_m2"].as_f64().unwrap();
    let k_md = r["permeability"]["k_mD"].as_f64().unwrap();
    assert!((k_md * 9.869233e-16 / k - 1.0).abs() < 1e-12);
    // k = 2a²/(9cK), K(0.125) = 4.292, a = (3c/4π)^(1/3) L, L = 24 voxels of 10 µm.
    // The default smoothed surface puts the walls inside the voxels where the sphere's staircase
    // says they are: within 3 % at 24 voxels per cell (the staircase itself, flow.surface:
    // staircase, is about 9 % more resistive: −274/N %, BENCHMARKS.md).
    let c: f64 = 0.125;
    let a = (3.0 * c / (4.0 * std::f64::consts::PI)).cbrt() * 24.0 * 10e-6;
    let k_zh = 2.0 * a * a / (9.0 * c * 4.292);
    let err = k / k_zh - 1.0;
    eprintln!("SC 24, smoothed surface: {err:+.4} against Zick & Homsy");
    assert!(err.abs() < 0.03, "k {k:e} vs Zick & Homsy {k_zh:e}");
    let e = r["permeability"]["discretisation_error"].as_f64().unwrap();
    let res = &r["flow"][0]["resolution"];
    assert_eq!(res["relative_error"].as_f64(), Some(e));
    assert_eq!(res["probes"].as_array().unwrap().len(), 1, "{res}");
    assert_eq!(res["probes"][0]["size"], serde_json::json!([24, 24, 24]));
    eprintln!("SC 24: estimated discretisation error {e:+.4}");
    assert!(e.abs() < 0.06, "{res}");
    assert_eq!(r["flow"][0]["converged"], true);
    // The convergence table: one row per iteration, time increasing, and its last flow rate is
    // the one results.json reports.
    let table = std::fs::read_to_string(d.join("run/tables/flow_convergence_x.csv")).unwrap();
    let mut lines = table.lines();
    assert_eq!(
        lines.next(),
        Some("iteration,elapsed_s,flow_rate_m3_s,relative_residual")
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(
        rows.len() as u64,
        r["flow"][0]["iterations"].as_u64().unwrap()
    );
    assert!(rows
        .windows(2)
        .all(|w| w[1][0] == w[0][0] + 1.0 && w[1][1] >= w[0][1]));
    let q = r["flow"][0]["flow_rate_m3_s"].as_f64().unwrap();
    assert!((rows.last().unwrap()[2] / q - 1.0).abs() < 1e-9, "{table}");
    // plan.yaml reruns: every default is written out.
    let plan = std::fs::read_to_string(d.join("run/plan.yaml")).unwrap();
    for key in [
        "tolerance:",
        "max_iterations:",
        "viscosity: 1 mPa s",
        "sides: symmetry",
        "seed: 1",
    ] {
        assert!(plan.contains(key), "plan.yaml lacks {key}:\n{plan}");
    }
    let (ok, _, err) = poretrap_parts(d, &["run", "run/plan.yaml", "--out", "rerun"]);
    assert!(ok, "rerun of plan.yaml: {err}");
    let r2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("rerun/results.json")).unwrap())
            .unwrap();
    assert_eq!(r2["permeability"]["k_m2"], r["permeability"]["k_m2"]);
    // The linear closure (OpenFOAM's voxel discretisation) lands within 3 % of Zick & Homsy
    // here only because its near-wall error (+) and the staircase's (−) cancel.
    std::fs::write(
        d.join("lin.yaml"),
        "version: 1\nname: sc\nimage: { path: sc.mhd }\nflow:\n  sides: symmetry\n  pressure_drop: 0.5 Pa\n  wall_closure: linear\n  resolution_probes: 0\n",
    )
    .unwrap();
    let (ok, out, err) = poretrap_parts(d, &["run", "lin.yaml", "--out", "lin"]);
    assert!(ok, "{out}\n{err}");
    let rl: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("lin/results.json")).unwrap())
            .unwrap();
    let kl = rl["permeability"]["k_m2"].as_f64().unwrap();
    assert!((kl / k_zh - 1.0).abs() < 0.03, "linear {kl:e} vs {k_zh:e}");
    // no probes: the reason instead of a number
    assert!(rl["permeability"].get("discretisation_error").is_none());
    assert_eq!(
        rl["flow"][0]["resolution"],
        serde_json::json!({"value": null, "reason": "flow.resolution_probes is 0"})
    );
}

/// A k whose estimated discretisation error exceeds flow.resolution_tolerance is reported with
/// a warning that gives the number, its band and the throat's resolution.
#[test]
fn a_resolution_error_above_the_tolerance_is_a_warning_with_the_number() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // the zigzag 2 × 2 duct (a one-voxel step every 3 voxels): the linear closure is far off
    let (nx, ny, nz) = (12usize, 8usize, 4usize);
    let mut img = vec![1u8; nx * ny * nz];
    for k in 1..=2 {
        for i in 0..nx {
            for j in (1 + i / 3)..=(2 + i / 3) {
                img[i + nx * (j + ny * k)] = 0;
            }
        }
    }
    std::fs::write(d.join("z.raw"), &img).unwrap();
    std::fs::write(
        d.join("m.yaml"),
        "version: 1\nname: z\nimage: { path: z.raw, dims: [12, 8, 4], voxel_size: 1 um, pore_label: 0 }\nflow:\n  wall_closure: linear\n",
    )
    .unwrap();
    let (ok, out, err) = poretrap_parts(d, &["run", "m.yaml", "--out", "run"]);
    assert!(ok, "{out}\n{err}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("run/results.json")).unwrap())
            .unwrap();
    let e = r["permeability"]["discretisation_error"].as_f64().unwrap();
    let band = &r["flow"][0]["resolution"]["relative_error_band"];
    eprintln!("zigzag, linear closure: estimated error {e:+.3}, band {band}");
    // the linear closure on this duct is +123 % of the refined staircase (narrow_tests.rs)
    assert!(e > 0.5 && e < 2.0, "{e}");
    let line = err
        .lines()
        .find(|l| l.starts_with("warning: flow along x: k's estimated discretisation error is +"))
        .unwrap_or_else(|| panic!("no warning in:\n{err}"));
    assert!(
        line.contains("above flow.resolution_tolerance = 3 %; the narrowest percolating throat is"),
        "{line}"
    );
    assert!(
        line.contains("flow cells across; raise flow.refine or use a finer image"),
        "{line}"
    );
}

#[test]
fn a_run_that_cannot_start_writes_no_results() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A solid slab at x = 5 blocks flow along x.
    let mut bytes = vec![0u8; 1000];
    for k in 0..10 {
        for j in 0..10 {
            bytes[5 + 10 * (j + 10 * k)] = 1;
        }
    }
    std::fs::write(d.join("slab.raw"), bytes).unwrap();
    std::fs::write(
        d.join("m.yaml"),
        "version: 1\nname: slab\nimage: { path: slab.raw, dims: [10, 10, 10], voxel_size: 2 um }\n",
    )
    .unwrap();
    let (ok, _, err) = poretrap_parts(d, &["run", "m.yaml", "--out", "run"]);
    assert!(!ok);
    assert!(
        err.starts_with("error: m.yaml: flow.axis: pore space does not percolate along x:"),
        "{err}"
    );
    assert!(!d.join("run/results.json").exists());
}

#[test]
fn the_flow_vti_holds_the_arrays_the_output_section_asks_for() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // a 2 x 2 duct along x through 8 x 4 x 4 voxels of 2 µm (0 pore, 1 solid)
    let mut bytes = vec![1u8; 128];
    for k in 1..3 {
        for j in 1..3 {
            for i in 0..8 {
                bytes[i + 8 * (j + 4 * k)] = 0;
            }
        }
    }
    std::fs::write(d.join("duct.raw"), bytes).unwrap();
    std::fs::write(
        d.join("m.yaml"),
        "version: 1\nname: duct\nimage: { path: duct.raw, dims: [8, 4, 4], voxel_size: 2 um }\n",
    )
    .unwrap();
    let head = |run: &str| {
        let b = std::fs::read(d.join(run).join("vtk/flow_x.vti")).unwrap();
        // the XML up to the `_` that opens the binary appended data
        let open = b"<AppendedData encoding=\"raw\">\n   _";
        let at = b.windows(open.len()).position(|w| w == open).unwrap() + open.len();
        (String::from_utf8(b[..at].to_vec()).unwrap(), b.len())
    };
    // the default: U, p and fluid, zlib-compressed
    let (ok, _, err) = poretrap_parts(d, &["run", "m.yaml", "--out", "default"]);
    assert!(ok, "{err}");
    let (xml, _) = head("default");
    assert!(
        xml.contains("header_type=\"UInt64\" compressor=\"vtkZLibDataCompressor\""),
        "{xml}"
    );
    for name in ["U", "p", "fluid"] {
        assert!(xml.contains(&format!("Name=\"{name}\"")), "{xml}");
    }
    let plan = std::fs::read_to_string(d.join("default/plan.yaml")).unwrap();
    assert!(plan.contains("output:\n  flow_fields:\n  - velocity\n  - pressure\n  - fluid\n  vtk_compression: zlib"), "{plan}");
    // pressure alone, uncompressed: 128 values of 4 bytes behind an 8-byte count
    let (ok, _, err) = poretrap_parts(
        d,
        &[
            "run",
            "m.yaml",
            "--out",
            "p",
            "--set",
            "output.flow_fields=[pressure]",
            "--set",
            "output.vtk_compression=none",
        ],
    );
    assert!(ok, "{err}");
    let (xml, len) = head("p");
    assert!(
        !xml.contains("compressor") && !xml.contains("Name=\"U\""),
        "{xml}"
    );
    let footer = "\n  </AppendedData>\n</VTKFile>\n".len();
    assert_eq!(len, xml.len() + 8 + 4 * 128 + footer, "{xml}");
    // none: no .vti, the rest as usual
    let (ok, _, err) = poretrap_parts(
        d,
        &[
            "run",
            "m.yaml",
            "--out",
            "none",
            "--set",
            "output.flow_fields=[]",
        ],
    );
    assert!(ok, "{err}");
    assert!(!d.join("none/vtk/flow_x.vti").exists());
    assert!(d.join("none/results.json").is_file());
}
