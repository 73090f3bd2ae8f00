//! `poretrap sweep`, `compare` and `convergence` on tiny scenes: a sweep of two seeds gives two
//! run folders; compare.json holds exactly the numbers of the runs' results.json and their
//! differences, the same run twice differs by zero everywhere, and a folder without
//! results.json is refused naming the file; a flow-resolution study's error shrinks as the
//! image is refined.

use std::path::Path;

mod common;
use common::poretrap;

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

fn generate_sc(dir: &Path, fraction: &str, cell: &str, cells: &str) {
    let o = poretrap(
        dir,
        &[
            "generate",
            "sc-array",
            "--solid-fraction",
            fraction,
            "--cell-voxels",
            cell,
            "--cells",
            cells,
            "--voxel-size",
            "2 um",
            "--out",
            "sc.mhd",
        ],
    );
    assert!(o.ok(), "{}", o.log());
}

fn manifest(dir: &Path, name: &str) {
    let src = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/manifests/compare")
        .join(name);
    std::fs::copy(src, dir.join("m.yaml")).unwrap();
}

fn quantity<'a>(c: &'a serde_json::Value, key: &str) -> &'a serde_json::Value {
    c["quantities"]
        .as_array()
        .unwrap()
        .iter()
        .find(|q| q["key"] == key)
        .unwrap_or_else(|| panic!("no quantity {key}"))
}

#[test]
fn a_sweep_of_two_seeds_is_compared_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    generate_sc(d, "0.3", "16", "2");
    manifest(d, "tiny_filtration.yaml");
    let o = poretrap(d, &["sweep", "m.yaml", "--set", "seed=5,6", "--out", "sw"]);
    assert!(o.ok(), "{}", o.log());
    for v in ["v000", "v001"] {
        assert!(
            d.join("sw").join(v).join("run/results.json").is_file(),
            "{v}\n{}",
            o.log()
        );
    }
    assert!(
        o.stdout.contains("| v001    | 6    | done "),
        "{}",
        o.stdout
    );
    let collected = std::fs::read_to_string(d.join("sw/collected.csv")).unwrap();
    assert_eq!(collected.lines().count(), 3, "{collected}");

    let o = poretrap(
        d,
        &["compare", "sw/v000/run", "sw/v001/run", "--out", "cmp"],
    );
    assert!(o.ok(), "{}", o.log());
    assert!(o.stdout.contains("| permeability k "), "{}", o.stdout);
    let c = json(&d.join("cmp/compare.json"));
    let a = json(&d.join("sw/v000/run/results.json"));
    let b = json(&d.join("sw/v001/run/results.json"));
    let f64_at = |v: &serde_json::Value, path: &str| {
        path.split('.')
            .fold(v, |n, p| match p.parse::<usize>() {
                Ok(i) => &n[i],
                Err(_) => &n[p],
            })
            .as_f64()
            .unwrap_or_else(|| panic!("{path}"))
    };
    for key in [
        "permeability.k_m2",
        "filtration.injected",
        "filtration.retained",
        "filtration.final_k_over_k0",
        "timings_s.total",
    ] {
        let q = quantity(&c, key);
        let (va, vb) = (f64_at(&a, key), f64_at(&b, key));
        assert_eq!(q["values"][0]["value"].as_f64(), Some(va), "{key}");
        assert_eq!(q["values"][1]["value"].as_f64(), Some(vb), "{key}");
        // The difference is b − a of those numbers; written and read back through JSON it
        // may differ from b − a computed here in the last bit.
        let diff = q["difference"][1].as_f64().unwrap();
        assert!(
            (diff - (vb - va)).abs() <= 4.0 * f64::EPSILON * va.abs().max(vb.abs()),
            "{key}: {diff} against {}",
            vb - va
        );
    }
    let l = quantity(&c, "filtration.lambda.effluent_per_m");
    for (i, r) in [&a, &b].iter().enumerate() {
        let e = &r["filtration"]["lambda"]["effluent_per_m"];
        for k in ["value", "low", "high"] {
            assert_eq!(l["values"][i][k], e[k], "λ {k} of run {i}");
        }
    }
    let share = &a["filtration"]["retention_by_mechanism"][0];
    assert_eq!(share["mechanism"], "straining");
    assert_eq!(
        quantity(&c, "straining")["values"][0]["value"],
        share["fraction"]
    );
    // The common profile has the run's own 10 slices: σ as in its retention_profile.csv.
    let table =
        std::fs::read_to_string(d.join("sw/v000/run/tables/retention_profile.csv")).unwrap();
    let sigma: Vec<f64> = table
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(6).unwrap().parse().unwrap())
        .collect();
    let p = &c["retention_profile"];
    let got: Vec<f64> = p["runs"][0]["sigma"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(got, sigma);
    let retained: u64 = p["runs"][0]["retained"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(retained, a["filtration"]["retained"].as_u64().unwrap());
    assert!(
        p["difference"][1]["l2_noise"].as_f64().unwrap() > 0.0,
        "{p}"
    );
    for plot in ["effluent", "retention_profile", "permeability"] {
        for ext in ["svg", "png"] {
            let f = d.join("cmp/plots").join(format!("{plot}.{ext}"));
            assert!(f.is_file(), "{} missing", f.display());
        }
    }

    // The same run twice: every difference is zero.
    let o = poretrap(
        d,
        &["compare", "sw/v000/run", "sw/v000/run", "--out", "same"],
    );
    assert!(o.ok(), "{}", o.log());
    let c = json(&d.join("same/compare.json"));
    let mut numbers = 0;
    for q in c["quantities"].as_array().unwrap() {
        if q["values"][0]["value"].is_number() {
            assert_eq!(q["difference"][1], 0.0, "{}", q["key"]);
            assert_eq!(q["relative_difference"][1], 0.0, "{}", q["key"]);
            numbers += 1;
        }
    }
    assert!(numbers > 20, "{numbers} numeric quantities");
    let diff = &c["retention_profile"]["difference"][1];
    assert_eq!(
        (diff["l2"].as_f64(), diff["chi2"].as_f64()),
        (Some(0.0), Some(0.0))
    );

    // Bad input: the file that is missing is named.
    let o = poretrap(d, &["compare", "sw/v000/run", "nowhere", "--out", "bad"]);
    assert!(!o.ok());
    assert_eq!(
        o.stderr.trim_end(),
        "error: nowhere/results.json: cannot read the results of the run (is nowhere a folder written by `poretrap run`?): No such file or directory (os error 2)"
    );
    assert!(!d.join("bad/compare.json").exists());
}

#[test]
fn the_flow_resolution_error_shrinks_as_the_image_is_refined() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = poretrap(
        d,
        &[
            "generate",
            "tube",
            "--radius",
            "12",
            "--length",
            "24",
            "--voxel-size",
            "2 um",
            "--out",
            "tube.mhd",
        ],
    );
    assert!(o.ok(), "{}", o.log());
    manifest(d, "tiny_flow.yaml");
    // Factors 6 and 3 (the tube 2 and 4 voxels in radius) against the image itself. Even
    // factors are left out: a block with as many pore as solid voxels becomes pore, which
    // widens the tube, so that k at factor 2 is as far off as at factor 3.
    let o = poretrap(
        d,
        &[
            "convergence",
            "m.yaml",
            "--study",
            "flow-resolution",
            "--levels",
            "6,3,1",
            "--out",
            "cv",
        ],
    );
    assert!(o.ok(), "{}", o.log());
    let r = json(&d.join("cv/convergence.json"));
    assert_eq!(r["key"], "image.downsample");
    assert_eq!(r["reference"]["Finest"], 2, "{r}");
    let levels = r["levels"].as_array().unwrap();
    let error = |i: usize| levels[i]["errors"][0][1]["error"].as_f64().unwrap();
    assert_eq!(levels[0]["errors"][0][0], "permeability");
    assert_eq!(error(2), 0.0);
    assert!(error(1) > 0.0 && error(1) < error(0), "{r}");
    // Each error is |k − k_finest| / k_finest of the levels' own results.json.
    let k = |v: &str| {
        json(&d.join("cv").join(v).join("run/results.json"))["permeability"]["k_m2"]
            .as_f64()
            .unwrap()
    };
    let expected = ((k("v001") - k("v002")) / k("v002")).abs();
    // (through JSON and back: equal to the last bits)
    assert!(
        (error(1) - expected).abs() <= 1e-14 * expected,
        "{} against {expected}",
        error(1)
    );
    let csv = std::fs::read_to_string(d.join("cv/convergence.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4, "{csv}");
    assert!(d.join("cv/plots/speed_error.svg").is_file(), "{}", o.log());
    // Flow-only runs compare too: no particle quantities, each with the reason.
    let o = poretrap(
        d,
        &["compare", "cv/v002/run", "cv/v001/run", "--out", "cmp"],
    );
    assert!(o.ok(), "{}", o.log());
    let c = json(&d.join("cmp/compare.json"));
    assert_eq!(
        quantity(&c, "filtration.lambda.effluent_per_m")["values"][1]["reason"],
        "flow-only run: results.json has no filtration section (no particles)"
    );
    assert_eq!(
        c["retention_profile"]["missing"][0],
        "flow-only run: no particle records"
    );
    assert!(o.stdout.contains("— [1]"), "{}", o.stdout);
}
