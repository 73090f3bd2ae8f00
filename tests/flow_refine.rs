//! `flow.refine: r` splits every voxel into r³ flow cells, for the native solver and for
//! OpenFOAM's voxel mesh, through `poretrap run`: the geometry (porosity, the pore/grain faces)
//! is the image's, only the grid is finer.
//!
//! - Plane channel of gap n voxels: both solvers put the no-slip wall half a cell from the
//!   first cell centre, u_ghost = −u₁ (native's staggered ghost, OpenFOAM's noSlip gradient
//!   u₁/(Δ/2)). The 3-point Laplacian is exact on the parabola; the wall rule lifts the whole
//!   profile by GΔ²/(8μ) and the midpoint sum of the parabola adds GΔ²/(24μ) to the mean, so
//!   the discrete channel has k = (h² + 2Δ²)/12 exactly: refine 2 quarters the relative error
//!   2/n², to the solvers' tolerance.
//! - A stepped 2 x 2 throat (zigzag): the solvers discretise the steps differently, so their k
//!   differ at one cell per voxel and come together as the voxels are split.

use std::path::Path;

mod common;
use common::poretrap;
use serde_json::Value;

fn results(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap()
}

fn run(d: &Path, name: &str, yaml: &str) -> Value {
    std::fs::write(d.join(format!("{name}.yaml")), yaml).unwrap();
    let o = poretrap(d, &["run", &format!("{name}.yaml"), "--out", name]);
    assert!(o.ok(), "{name}: {}", o.log());
    results(&d.join(name))
}

fn k(r: &Value) -> f64 {
    r["permeability"]["k_m2"].as_f64().unwrap()
}

fn openfoam_missing(test: &str) -> bool {
    match poretrap::foam::run::Openfoam::locate(None, None, false) {
        Ok(_) => false,
        Err(e) => {
            eprintln!("skipping {test}: {e}");
            true
        }
    }
}

/// Gap 4 voxels of 1 µm between one-voxel solid layers (y = 0, 5), 8 long, 4 wide; bulk
/// cross-section 6 x 4 voxels, so k_bulk = (4/6) k_channel.
fn channel(d: &Path) {
    let o = poretrap(
        d,
        &[
            "generate",
            "channel",
            "--gap",
            "4",
            "--length",
            "8",
            "--width",
            "4",
            "--voxel-size",
            "1 um",
            "--out",
            "ch.mhd",
        ],
    );
    assert!(o.ok(), "{}", o.log());
}

/// The native solver with the linear wall closure, the discretisation OpenFOAM's voxel route
/// shares (the local-duct default is exact on this channel at any refinement: tested below).
fn channel_yaml(solver: &str, refine: usize) -> String {
    format!(
        "version: 1\nname: ch\nimage: {{ path: ch.mhd }}\nflow:\n  solver: {solver}\n  sides: symmetry\n  tolerance: 1e-9\n  refine: {refine}\n  wall_closure: linear\n  surface: staircase\n"
    )
}

/// (h² + 2Δ²)/12 over the channel, times its share 4/6 of the bulk cross-section, m².
fn discrete_channel_k(refine: usize) -> f64 {
    let (h, cell) = (4e-6, 1e-6 / refine as f64);
    (h * h + 2.0 * cell * cell) / 12.0 * 4.0 / 6.0
}

#[test]
fn native_refine_splits_the_grid_not_the_geometry_and_quarters_the_wall_error() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    channel(d);
    let r1 = run(d, "native_r1", &channel_yaml("native", 1));
    let r2 = run(d, "native_r2", &channel_yaml("native", 2));
    for (r, refine) in [(&r1, 1), (&r2, 2)] {
        let err = k(r) / discrete_channel_k(refine) - 1.0;
        eprintln!(
            "native channel refine {refine}: k = {:e}, discrete (h^2 + 2 d^2)/12 share: {:e}, {err:+e}",
            k(r),
            discrete_channel_k(refine)
        );
        assert!(err.abs() < 1e-6, "refine {refine}: {err}");
        assert_eq!(r["flow"][0]["refine"], refine);
    }
    // the continuum channel: +12.5 % at one cell per voxel, +3.125 % at two
    let exact = 16e-12 / 12.0 * 4.0 / 6.0;
    assert!((k(&r1) / exact - 1.125).abs() < 1e-6);
    assert!((k(&r2) / exact - 1.03125).abs() < 1e-6);
    // the same pore space on a grid of 8 cells per voxel
    assert_eq!(r1["porosity"], r2["porosity"]);
    assert_eq!(r1["connected_porosity"], r2["connected_porosity"]);
    let cells = |r: &Value| r["flow"][0]["fluid_voxels"].as_u64().unwrap();
    assert_eq!(cells(&r1), 8 * 4 * 4);
    assert_eq!(cells(&r2), 8 * cells(&r1));
    // outputs on the fine grid; plan.yaml reruns the refinement
    // the XML header (the appended data behind it is binary)
    let vti = std::fs::read(d.join("native_r2/vtk/flow_x.vti")).unwrap();
    let head = String::from_utf8_lossy(&vti[..vti.len().min(600)]);
    assert!(head.contains("WholeExtent=\"0 16 0 12 0 8\""), "{head}");
    let plan = std::fs::read_to_string(d.join("native_r2/plan.yaml")).unwrap();
    assert!(plan.contains("refine: 2"), "{plan}");
    let plan = std::fs::read_to_string(d.join("native_r1/plan.yaml")).unwrap();
    assert!(plan.contains("refine: 1"), "{plan}");
}

/// The default local-duct closure is exact on the plane channel at one cell per voxel and stays
/// exact when the voxels are split (the flow rate is the sum of face averages).
#[test]
fn native_local_duct_closure_is_exact_on_the_channel_at_every_refinement() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    channel(d);
    let exact = 16e-12 / 12.0 * 4.0 / 6.0;
    for refine in [1, 2] {
        let yaml = channel_yaml("native", refine).replace("  wall_closure: linear\n", "");
        let r = run(d, &format!("duct_r{refine}"), &yaml);
        let err = k(&r) / exact - 1.0;
        eprintln!("local duct channel refine {refine}: {err:+e}");
        // measured -2.5e-8 and -4.1e-6 (the open side is a 48-cell rectangle in the model)
        assert!(err.abs() < 2e-5, "refine {refine}: {err}");
        let plan = std::fs::read_to_string(d.join(format!("duct_r{refine}/plan.yaml"))).unwrap();
        assert!(plan.contains("wall_closure: local_duct"), "{plan}");
    }
}

/// The zigzag of tests/openfoam_voxel.rs: a 2 x 2 duct stepping one voxel sideways every 3
/// voxels, 12 x 8 x 4 voxels of 1 µm, as a raw u8 file (0 pore, 1 solid).
fn zigzag(d: &Path) {
    let dims = [12usize, 8, 4];
    let mut bytes = vec![1u8; dims.iter().product()];
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                if (1..=2).contains(&k) && (1 + i / 3..=2 + i / 3).contains(&j) {
                    bytes[i + dims[0] * (j + dims[1] * k)] = 0;
                }
            }
        }
    }
    std::fs::write(d.join("zigzag.raw"), bytes).unwrap();
}

fn zigzag_yaml(solver: &str, refine: usize) -> String {
    format!(
        "version: 1\nname: zigzag\nimage: {{ path: zigzag.raw, dims: [12, 8, 4], voxel_size: 1 um }}\nflow:\n  solver: {solver}\n  sides: wall\n  tolerance: 1e-9\n  refine: {refine}\n  wall_closure: linear\n  surface: staircase\n"
    )
}

#[test]
fn openfoam_refine_splits_each_voxel_and_the_solvers_meet() {
    if openfoam_missing("openfoam_refine") {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    // Straight walls: OpenFOAM's noSlip is native's ghost rule, so the discrete channel value
    // holds for OpenFOAM too, on the split grid (SIMPLE stops at a 1e-5 flow-rate stagnation).
    channel(d);
    let of = run(d, "of_channel_r2", &channel_yaml("openfoam", 2));
    let err = k(&of) / discrete_channel_k(2) - 1.0;
    eprintln!("OpenFOAM channel refine 2: {:e}, {err:+e}", k(&of));
    assert!(err.abs() < 1e-4, "{err}");
    assert_eq!(of["flow"][0]["refine"], 2);
    assert_eq!(of["flow"][0]["fluid_voxels"], 8 * 128);
    assert_eq!(of["flow"][0]["mesh"]["check_mesh"]["cells"], 8 * 128);
    let case = d.join("of_channel_r2/cases/openfoam_x");
    let block = std::fs::read_to_string(case.join("system/blockMeshDict")).unwrap();
    for line in [
        "// Box of the 8 x 6 x 4 voxel image with every voxel split into 2 x 2 x 2 cells",
        "// (flow.refine: 2): 16 x 12 x 8 cells, in cell units; flow along x.",
        "convertToMeters 5e-07; // cell edge length, m: the image's voxel size / 2",
        "hex (0 1 2 3 4 5 6 7) (16 12 8) simpleGrading (1 1 1)",
    ] {
        assert!(block.contains(line), "{line}\n{block}");
    }
    let allrun = std::fs::read_to_string(case.join("Allrun")).unwrap();
    assert!(
        allrun.contains("# 1. Hex mesh of the whole image box, 2 x 2 x 2 cells per voxel"),
        "{allrun}"
    );

    // Steps: native/OpenFOAM - 1 shrinks when the voxels are split.
    zigzag(d);
    let mut diff = Vec::new();
    for refine in [1, 2] {
        let n = run(d, &format!("nat_r{refine}"), &zigzag_yaml("native", refine));
        let f = run(
            d,
            &format!("of_r{refine}"),
            &zigzag_yaml("openfoam", refine),
        );
        assert_eq!(n["porosity"], f["porosity"]);
        assert_eq!(n["flow"][0]["fluid_voxels"], f["flow"][0]["fluid_voxels"]);
        let dk = k(&n) / k(&f) - 1.0;
        eprintln!(
            "zigzag refine {refine}: native {:e}, OpenFOAM {:e}, native/OpenFOAM - 1 = {:+.2} %",
            k(&n),
            k(&f),
            100.0 * dk
        );
        diff.push(dk);
    }
    assert!(diff[0] > 0.05, "{diff:?}");
    assert!(diff[1] > 0.0 && diff[1] < 0.6 * diff[0], "{diff:?}");
}

#[test]
fn export_writes_the_split_mesh_into_the_case_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    channel(d);
    std::fs::write(d.join("m.yaml"), channel_yaml("openfoam", 3)).unwrap();
    let o = poretrap(d, &["export", "m.yaml", "--to", "exp"]);
    assert!(o.ok(), "{}", o.log());
    let plan = std::fs::read_to_string(d.join("exp/plan.yaml")).unwrap();
    assert!(plan.contains("refine: 3"), "{plan}");
    let case = d.join("exp/cases/openfoam_x");
    let block = std::fs::read_to_string(case.join("system/blockMeshDict")).unwrap();
    assert!(
        block.contains("hex (0 1 2 3 4 5 6 7) (24 18 12)"),
        "{block}"
    );
    let cells = std::fs::read_to_string(case.join("constant/fluidCells")).unwrap();
    assert!(
        cells.contains("// Fluid cells of the 24 x 18 x 12 mesh (the image with each voxel split into 3 x 3 x 3 cells) that carry flow"),
        "{}",
        &cells[..600]
    );
    assert!(cells.contains(&format!("\n{}\n(", 27 * 128)), "cell count");
}

#[test]
fn the_flow_refine_study_takes_the_most_refined_level_as_its_reference() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    channel(d);
    std::fs::write(d.join("m.yaml"), channel_yaml("native", 1)).unwrap();
    let o = poretrap(
        d,
        &[
            "convergence",
            "m.yaml",
            "--study",
            "flow-refine",
            "--levels",
            "1,2,4",
            "--out",
            "conv",
        ],
    );
    assert!(o.ok(), "{}", o.log());
    let r: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("conv/convergence.json")).unwrap())
            .unwrap();
    assert_eq!(r["key"], "flow.refine");
    assert_eq!(r["reference"]["Finest"], 2, "{}", r["reference"]);
    // k(r) ∝ 1 + 2/(4r)²: the errors against refine 4 are exact ratios
    let level4 = 1.0 + 2.0 / 256.0;
    for (i, refine) in [1.0, 2.0, 4.0].into_iter().enumerate() {
        let l = &r["levels"][i];
        assert_eq!(l["fineness"], 1.0 / refine);
        let (q, e) = (
            &l["errors"][0][0],
            l["errors"][0][1]["error"].as_f64().unwrap(),
        );
        assert_eq!(q, "permeability");
        let expected = (1.0 + 2.0 / (16.0 * refine * refine)) / level4 - 1.0;
        assert!(
            (e - expected).abs() < 1e-8,
            "refine {refine}: {e} vs {expected}"
        );
    }
}

/// Both wall closures refined side by side on the zigzag duct (`--compare`): one line per
/// scheme on one speed-against-error chart, the reference the finest level of the scheme named
/// last, and the local-duct closure at one cell per voxel far closer to it than the linear one
/// (session measurements: linear +123 %, local duct -12.6 % against the refined staircase).
#[test]
fn a_flow_refine_study_compares_the_two_wall_closures_on_one_chart() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    zigzag(d);
    std::fs::write(d.join("m.yaml"), zigzag_yaml("native", 1)).unwrap();
    let o = poretrap(
        d,
        &[
            "convergence",
            "m.yaml",
            "--study",
            "flow-refine",
            "--levels",
            "1,2,3",
            "--compare",
            "flow.wall_closure=linear,local_duct",
            "--set",
            "flow.resolution_probes=0",
            "--out",
            "conv",
        ],
    );
    assert!(o.ok(), "{}", o.log());
    let r: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("conv/convergence.json")).unwrap())
            .unwrap();
    assert_eq!(r["compare"], "flow.wall_closure");
    let levels = r["levels"].as_array().unwrap();
    let series: Vec<(&str, &str)> = levels
        .iter()
        .map(|l| (l["series"].as_str().unwrap(), l["value"].as_str().unwrap()))
        .collect();
    assert_eq!(
        series,
        [
            ("linear", "1"),
            ("linear", "2"),
            ("linear", "3"),
            ("local_duct", "1"),
            ("local_duct", "2"),
            ("local_duct", "3")
        ]
    );
    assert_eq!(r["reference"]["Finest"], 5, "{}", r["reference"]);
    let error = |i: usize| levels[i]["errors"][0][1]["error"].as_f64().unwrap();
    assert_eq!(error(5), 0.0);
    assert!(error(3) < 0.25 * error(0), "{} vs {}", error(3), error(0));
    assert!(error(2) < error(1) && error(1) < error(0));
    let svg = std::fs::read_to_string(d.join("conv/plots/speed_error.svg")).unwrap();
    assert!(svg.contains("linear: flow.refine = 1 "), "{svg}");
    assert!(svg.contains("local_duct: flow.refine = 1 "), "{svg}");
    let csv = std::fs::read_to_string(d.join("conv/convergence.csv")).unwrap();
    assert!(
        csv.starts_with(
            "folder,flow.wall_closure,flow.refine,fineness,status,wall_time_s,cpu_time_s,k_m2,"
        ),
        "{csv}"
    );
    let md = std::fs::read_to_string(d.join("conv/convergence.md")).unwrap();
    assert!(
        md.contains("Reference: the finest level that ran of the series named last (flow.wall_closure = local_duct), flow.refine = 3"),
        "{md}"
    );
    // The studied key cannot also be the compared one.
    let o = poretrap(
        d,
        &[
            "convergence",
            "m.yaml",
            "--study",
            "flow-refine",
            "--compare",
            "flow.refine=1,2",
        ],
    );
    assert!(!o.ok());
    assert!(
        o.stderr.contains(
            "--compare flow.refine: that is the studied key; give its values with --levels"
        ),
        "{}",
        o.log()
    );
}

/// Real rock on the smoothed surface (the default): the Berea 40³ sub-volume at (80,80,80) of
/// the 200³ crop, refine 1 against refine 3 of the same surface (odd levels: the fine links end
/// on the image's voxel centres, where the surface's interpolants have their kinks), within 3 %
/// (measured +2.65 %; refine 4 agrees with refine 3 to 0.08 %, BENCHMARKS.md).
#[test]
fn berea_40_at_one_cell_per_voxel_is_within_3_percent_of_its_surface_refined() {
    let Some(berea) = common::data_file("berea/berea_200_crop.raw.gz") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let yaml = format!(
        "version: 1\nname: b40\nimage: {{ path: {}, dims: [200, 200, 200], voxel_size: 5.345 um, \
         pore_label: 0, crop: {{ origin: [80, 80, 80], size: [40, 40, 40] }} }}\n\
         flow: {{ sides: wall, tolerance: 1e-7, resolution_probes: 0 }}\noutput: {{ flow_fields: [] }}\n",
        berea.display()
    );
    std::fs::write(d.join("m.yaml"), yaml).unwrap();
    let k = |refine: &str| -> f64 {
        let out = format!("r{refine}");
        let set = format!("flow.refine={refine}");
        let o = poretrap(d, &["run", "m.yaml", "--out", &out, "--set", &set]);
        assert!(o.ok(), "{}", o.log());
        let r: Value = serde_json::from_str(
            &std::fs::read_to_string(d.join(&out).join("results.json")).unwrap(),
        )
        .unwrap();
        r["permeability"]["k_m2"].as_f64().unwrap()
    };
    let err = k("1") / k("3") - 1.0;
    eprintln!("Berea 40³, smoothed surface: refine 1 {err:+.4} against refine 3");
    assert!(err.abs() < 0.03, "{err}");
}
