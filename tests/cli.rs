//! The real `poretrap` binary on good and bad input, each in a fresh temp folder. Failures
//! print the command, the folder listing, the status and both streams.

use std::path::{Path, PathBuf};

mod common;
use common::{poretrap, Outcome};

fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    names
}

fn explain(dir: &Path, args: &[&str], o: &Outcome) -> String {
    format!(
        "command: poretrap {}\ncwd: {}\nfiles: {:?}\nstatus: {:?}\nstdout:\n{}\nstderr:\n{}",
        args.join(" "),
        dir.display(),
        listing(dir),
        o.status,
        o.stdout,
        o.stderr
    )
}

/// Run, expect failure with exactly `message` as the error line.
fn expect_error(dir: &Path, args: &[&str], message: &str) {
    let o = poretrap(dir, args);
    assert_eq!(o.status, Some(1), "{}", explain(dir, args, &o));
    assert_eq!(
        o.stderr.trim_end(),
        format!("error: {message}"),
        "{}",
        explain(dir, args, &o)
    );
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn truncated_raw_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "a.raw", &[0u8; 999]);
    expect_error(
        dir.path(),
        &["inspect", "a.raw", "--dims", "10,10,10"],
        "a.raw: file holds 999 bytes but dims [10, 10, 10] of u8 need 1000 (the file is truncated, or the dims are too large)",
    );
}

#[test]
fn dims_that_do_not_match_the_file_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "a.raw", &[0u8; 1000]);
    expect_error(
        dir.path(),
        &["inspect", "a.raw", "--dims", "10,10,9"],
        "a.raw: file holds 1000 bytes but dims [10, 10, 9] of u8 need 900 (the dims, sample type or header size do not match the file)",
    );
}

#[test]
fn tiff_pages_of_different_sizes_are_refused() {
    use tiff::encoder::{colortype::Gray8, TiffEncoder};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("stack.tif");
    {
        let file = std::fs::File::create(&path).unwrap();
        let mut enc = TiffEncoder::new(file).unwrap();
        enc.write_image::<Gray8>(8, 8, &[0u8; 64]).unwrap();
        enc.write_image::<Gray8>(8, 6, &[0u8; 48]).unwrap();
    }
    expect_error(
        dir.path(),
        &["inspect", "stack.tif"],
        "stack.tif: page 1 is 8 x 6 but page 0 is 8 x 8 (all pages of a TIFF stack must have the same size)",
    );
}

#[test]
fn an_image_without_pore_voxels_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "solid.raw", &[1u8; 1000]);
    expect_error(
        dir.path(),
        &["inspect", "solid.raw", "--dims", "10,10,10"],
        "solid.raw: the image has no pore voxels (pore_label 0 selects nothing); check image.pore_label or image.threshold",
    );
}

/// A 10³ pore block cut by a solid slab at x = 5: percolates along y and z, not x.
fn slab_image(dir: &Path) {
    let mut bytes = vec![0u8; 1000];
    for k in 0..10 {
        for j in 0..10 {
            bytes[5 + 10 * (j + 10 * k)] = 1;
        }
    }
    write(dir, "slab.raw", &bytes);
}

#[test]
fn a_pore_space_that_does_not_percolate_along_the_flow_axis_is_refused_by_check() {
    let dir = tempfile::tempdir().unwrap();
    slab_image(dir.path());
    write(
        dir.path(),
        "m.yaml",
        b"version: 1\nname: slab\nimage:\n  path: slab.raw\n  dims: [10, 10, 10]\n  voxel_size: 2 um\nflow:\n  axis: x\n",
    );
    expect_error(
        dir.path(),
        &["check", "m.yaml"],
        "m.yaml: flow.axis: the pore space does not percolate along x; no flow can cross the sample (percolating axes: y, z)",
    );
    // inspect reports the same without failing.
    let o = poretrap(
        dir.path(),
        &["inspect", "slab.raw", "--dims", "10,10,10", "--json"],
    );
    assert_eq!(o.status, Some(0), "{}", o.stderr);
    let v: serde_json::Value = serde_json::from_str(&o.stdout).unwrap();
    assert_eq!(v["percolating"]["x"], false);
    assert_eq!(v["percolating"]["y"], true);
    assert!(v["percolation_diameter_m"]["x"].is_null());
}

#[test]
fn manifest_errors_reach_the_user_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "m.yaml",
        b"version: 1\nname: x\nimage:\n  path: a.raw\n  dims: [10, 10, 10]\n  voxel_size: 5.345\n",
    );
    expect_error(
        dir.path(),
        &["check", "m.yaml"],
        "m.yaml: image.voxel_size: expected a length such as '5.345 um', got '5.345' (line 6, column 15)",
    );
    write(
        dir.path(),
        "u.yaml",
        b"version: 1\nname: x\nimage:\n  path: a.tif\n  colour: red\n",
    );
    let o = poretrap(dir.path(), &["check", "u.yaml"]);
    assert!(
        o.stderr
            .starts_with("error: u.yaml: image.colour: unknown field `colour`"),
        "{}",
        o.stderr
    );
}

#[test]
fn generate_then_inspect_an_sc_array() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "generate",
        "sc-array",
        "--solid-fraction",
        "0.125",
        "--cell-voxels",
        "20",
        "--cells",
        "2",
        "--voxel-size",
        "2 um",
        "--out",
        "sc.mhd",
    ];
    let o = poretrap(dir.path(), &args);
    assert_eq!(o.status, Some(0), "{}", explain(dir.path(), &args, &o));
    assert_eq!(listing(dir.path()), vec!["sc.mhd", "sc.raw"]);
    let o = poretrap(dir.path(), &["inspect", "sc.mhd", "--json"]);
    assert_eq!(o.status, Some(0), "{}", o.stderr);
    let v: serde_json::Value = serde_json::from_str(&o.stdout).unwrap();
    assert_eq!(v["dims"], serde_json::json!([40, 40, 40]));
    assert!((v["voxel_size_m"].as_f64().unwrap() - 2e-6).abs() < 1e-15);
    let phi = v["porosity"].as_f64().unwrap();
    assert!((phi - 0.875).abs() < 0.01, "porosity {phi}");
    for axis in ["x", "y", "z"] {
        assert_eq!(v["percolating"][axis], true);
        // Analytic window √2 L − 2a = 28.28 − 12.41 = 15.9 voxels; sphere-centre positions on
        // voxel centres put the discrete value up to 2.5 voxels below it.
        let d = v["percolation_diameter_voxels"][axis].as_f64().unwrap();
        assert!(d > 15.9 - 2.5 && d < 15.9 + 1.0, "{axis}: {d}");
    }
}

#[test]
fn a_failed_generate_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "generate",
        "sc-array",
        "--solid-fraction",
        "0.9",
        "--out",
        "sc.mhd",
    ];
    let o = poretrap(dir.path(), &args);
    assert_eq!(o.status, Some(1), "{}", explain(dir.path(), &args, &o));
    assert!(
        listing(dir.path()).is_empty(),
        "{}",
        explain(dir.path(), &args, &o)
    );
}

#[test]
fn schema_lists_the_manifest_sections() {
    let dir = tempfile::tempdir().unwrap();
    let o = poretrap(dir.path(), &["schema"]);
    assert_eq!(o.status, Some(0));
    let v: serde_json::Value = serde_json::from_str(&o.stdout).unwrap();
    let props = &v["properties"];
    for key in ["version", "name", "seed", "image", "flow"] {
        assert!(props.get(key).is_some(), "schema lacks {key}");
    }
}

#[test]
fn plan_prints_the_scene_numbers_of_the_quickstart() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/quickstart/manifest.yaml");
    let manifest = manifest.to_str().unwrap();
    let o = poretrap(dir.path(), &["plan", manifest, "--json"]);
    assert_eq!(o.status, Some(0), "{}", o.stderr);
    let v: serde_json::Value = serde_json::from_str(&o.stdout).unwrap();
    let n = &v["numbers"];
    // τ_p = ρ_p d² / (18 μ) = 2650 · (10 µm)² / (18 · 1 mPa s).
    let tau = n["tau_p"].as_f64().unwrap();
    assert!((tau / (2650.0 * 1e-10 / 18e-3) - 1.0).abs() < 1e-9, "{tau}");
    assert!(n["re_pore"].as_f64().unwrap() < 0.1);
    assert!(v["choices"].as_array().unwrap().len() >= 8);
}

/// A flow-only manifest: `plan` reports how many flow cells the narrowest percolating throat
/// gets (the percolation diameter over the flow cell), and no particle choices.
#[test]
fn plan_without_particles_reports_the_throat_resolution() {
    let dir = tempfile::tempdir().unwrap();
    // a straight 4 x 4 duct along x through a 10³ block of 1 µm voxels
    let mut img = vec![1u8; 1000];
    for k in 3..7 {
        for j in 3..7 {
            for i in 0..10 {
                img[i + 10 * (j + 10 * k)] = 0;
            }
        }
    }
    write(dir.path(), "a.raw", &img);
    write(
        dir.path(),
        "m.yaml",
        b"version: 1\nname: x\nimage: { path: a.raw, dims: [10, 10, 10], voxel_size: 1 um, pore_label: 0 }\nflow: { refine: 2 }\n",
    );
    let o = poretrap(dir.path(), &["plan", "m.yaml", "--json"]);
    assert!(o.ok(), "{}", o.log());
    let v: serde_json::Value = serde_json::from_str(&o.stdout).unwrap();
    let t = &v["throat_resolution"][0];
    assert_eq!(t["axis"], "x");
    let d = t["percolation_diameter_m"].as_f64().unwrap();
    let n = t["throat_cells"].as_f64().unwrap();
    assert!(
        (n - d / 0.5e-6).abs() < 1e-9,
        "{n} cells for {d} m at refine 2"
    );
    assert!(
        t["note"].as_str().unwrap().contains("smoothed surface"),
        "{t}"
    );
    assert!(v["choices"].as_array().unwrap().is_empty());
    assert!(v.get("numbers").is_none());
}
