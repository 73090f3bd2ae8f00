//! The hard-case suite (cases/hard, issue 8 item 3), small versions: each manifest runs through
//! `poretrap run` with a shorter duration (`--set coupling.pore_volumes=...`), and must end
//! without NaN, with the mass balance exact at every interval (injected = exited + retained + in
//! flight), the particle energy bounded (results.json → filtration.checks), and the physics the
//! case is there for. `scripts/bench-hard.sh` runs the full sizes.

use poretrap::geom::{linear, Axis};
use poretrap::image::pore_space::PoreSpace;
use poretrap::image::read::{read_image, ReadOptions};
use poretrap::image::segment::{segment, Segmentation};
use poretrap::image::voxel::PoreMask;
use serde_json::Value;
use std::path::{Path, PathBuf};

mod common;

fn case(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("cases/hard")
        .join(name)
}

/// One run's outputs.
struct Run {
    results: Value,
    events: Vec<Event>,
    stdout: String,
    _dir: tempfile::TempDir,
}

struct Event {
    diameter: f64,
    fate: String,
    position: Option<[f64; 3]>,
    mechanism: String,
}

impl Run {
    fn filtration(&self) -> &Value {
        &self.results["filtration"]
    }
    fn count(&self, key: &str) -> u64 {
        self.filtration()[key]
            .as_u64()
            .unwrap_or_else(|| panic!("{key}"))
    }
    fn retained(&self) -> impl Iterator<Item = &Event> {
        self.events.iter().filter(|e| e.fate == "retained")
    }
}

/// `poretrap run cases/hard/NAME/manifest.yaml` with `sets`, then the checks every hard case
/// must pass.
fn run_case(name: &str, sets: &[&str]) -> Run {
    let dir = tempfile::tempdir().unwrap();
    let manifest = case(name).join("manifest.yaml");
    let out = dir.path().join("out");
    let mut args = vec![
        "run".to_string(),
        manifest.display().to_string(),
        "--out".into(),
        out.display().to_string(),
    ];
    for s in sets {
        args.push("--set".into());
        args.push(s.to_string());
    }
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let start = std::time::Instant::now();
    let o = common::poretrap(dir.path(), &argv);
    assert!(o.ok(), "{name}: {}", o.log());
    eprintln!(
        "{name}: {:.1} s\n{}",
        start.elapsed().as_secs_f64(),
        o.stdout
    );
    let text = std::fs::read_to_string(out.join("results.json")).unwrap();
    assert!(!text.contains("NaN") && !text.contains("nan"), "{name}");
    let results: Value = serde_json::from_str(&text).unwrap();
    let csv = std::fs::read_to_string(out.join("events.csv")).unwrap();
    let events: Vec<Event> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            let num = |s: &str| s.parse::<f64>().ok();
            let position = match (num(c[5]), num(c[6]), num(c[7])) {
                (Some(x), Some(y), Some(z)) => Some([x, y, z]),
                _ => None,
            };
            for v in position.iter().flatten().chain(&[num(c[1]).unwrap()]) {
                assert!(v.is_finite(), "{name}: {l}");
            }
            Event {
                diameter: num(c[1]).unwrap(),
                fate: c[3].to_string(),
                position,
                mechanism: c[8].to_string(),
            }
        })
        .collect();
    let intervals = std::fs::read_to_string(out.join("tables/intervals.csv")).unwrap();
    assert!(!intervals.to_lowercase().contains("nan"), "{name}");
    let run = Run {
        results,
        events,
        stdout: o.stdout,
        _dir: dir,
    };
    let f = run.filtration();
    let checks = &f["checks"];
    assert_eq!(checks["non_finite"], false, "{name}");
    assert_eq!(checks["mass_balance_max_residual"], 0, "{name}");
    assert_eq!(checks["energy_bounded"], true, "{name}: {checks}");
    assert!(checks["energy_ratio"].as_f64().unwrap() <= 4.0, "{name}");
    let injected = run.count("injected");
    assert!(injected > 0, "{name}");
    assert_eq!(
        injected,
        run.count("exited") + run.count("retained") + run.count("in_flight"),
        "{name}"
    );
    assert_eq!(run.events.len() as u64, injected, "{name}: events.csv rows");
    assert!(run.stdout.contains("mass balance exact"), "{name}");
    assert!(run.stdout.contains("no NaN"), "{name}");
    run
}

fn load(path: &Path, segmentation: &Segmentation) -> PoreMask {
    let img = read_image(path, &ReadOptions::default()).unwrap();
    let h = img.voxel_size.unwrap();
    segment(&img, segmentation, h)
}

/// The voxel holding position `p` (m).
fn voxel_of(mask: &PoreMask, p: [f64; 3]) -> usize {
    let v: [usize; 3] = std::array::from_fn(|a| {
        ((p[a] / mask.voxel_size).floor().max(0.0) as usize).min(mask.dims[a] - 1)
    });
    linear(mask.dims, v[0], v[1], v[2])
}

#[test]
fn hard_particles_equal_to_the_throat_are_strained() {
    // d_p = 25.04 µm = the percolation diameter along x of grains40 (the flow's surface, 4×)
    let r = run_case("throat-size", &["coupling.pore_volumes=1"]);
    let d_perc = r.results["percolation_diameter_m"]["x"].as_f64().unwrap();
    assert!((d_perc - 25.04e-6).abs() < 0.01e-6, "{d_perc}");
    let m = &r.filtration()["mechanisms"];
    let straining = m["straining"].as_u64().unwrap();
    assert!(r.count("retained") >= 5, "{}", r.stdout);
    assert_eq!(
        r.count("exited"),
        0,
        "no particle of the throat size crosses 200 µm"
    );
    assert!(
        2 * straining > r.count("retained"),
        "straining is the main mechanism: {m}"
    );
}

#[test]
fn hard_tau_p_a_thousand_times_below_the_contact_step() {
    let dir = case("tau-p-tiny");
    let plan = common::poretrap(&dir, &["plan", "manifest.yaml"]);
    assert!(plan.ok(), "{}", plan.log());
    // "τ_p/δt = 7.789e-4": τ_p = 2650 (5e-6)² / (18 · 100) = 3.68e-11 s
    let ratio: f64 = plan
        .stdout
        .split("τ_p/δt = ")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{}", plan.stdout));
    assert!(ratio < 1e-3, "{ratio}");
    assert!(plan.stdout.contains("3.6806e-11"), "{}", plan.stdout);
    let r = run_case("tau-p-tiny", &["coupling.pore_volumes=0.05"]);
    // carried by the drag: the fastest particle no faster than the fluid
    let e = r.filtration()["checks"]["energy_ratio"].as_f64().unwrap();
    assert!(e <= 1.0, "{e}");
}

#[test]
fn hard_ten_percent_inlet_concentration() {
    // the whole pore volume of the case: with the local-duct closure the narrow throats carry
    // less of the flow than with the linear one, and 0.5 PV held no bridged particle (1 PV: 3)
    let r = run_case("bridging-10pct", &[]);
    assert!(r.count("injected") > 250, "{}", r.stdout);
    let bridging = r.filtration()["mechanisms"]["bridging"].as_u64().unwrap();
    assert!(bridging >= 1, "{}", r.stdout);
    // bridged particles are each smaller than the throat: 10 µm against 25 µm
    assert!(r
        .retained()
        .filter(|e| e.mechanism == "bridging")
        .all(|e| e.diameter < 25e-6));
}

#[test]
fn hard_a_clogging_sample_ends_cleanly_with_the_clogging_time() {
    let r = run_case("clog", &[]);
    let f = r.filtration();
    let checks = &f["checks"];
    assert_eq!(checks["outcome"], "clogged", "{checks}");
    let t = checks["clogged_at_s"].as_f64().unwrap();
    assert_eq!(f["clogged_at_s"].as_f64().unwrap(), t);
    assert!(t > 0.0);
    assert_eq!(f["final_k_over_k0"].as_f64().unwrap(), 0.0);
    let pv = checks["clogged_at_pore_volumes"].as_f64().unwrap();
    assert!(pv > 0.0 && pv < 20.0, "{pv}");
    assert!(
        r.stdout
            .contains(&format!("clogged at t = {t:.4e} s after {pv:.3} PV")),
        "{}",
        r.stdout
    );
    // the four 2 µm holes are sealed by the particles strained on them
    assert!(f["mechanisms"]["straining"].as_u64().unwrap() >= 4);
}

#[test]
fn hard_stagnant_dead_end_pockets() {
    let dir = case("dead-ends");
    let mask = load(&dir.join("pockets.mhd"), &Segmentation::Label(0.0));
    // the flow in the pockets is stagnant: Stokes solve of the same geometry
    let field = poretrap::native::stokes::solve(
        &mask,
        &poretrap::native::stokes::StokesParams::default(),
        None,
        &mut |_| {},
    )
    .unwrap();
    let s = field.sampler();
    let h = 5e-6;
    let channel = s.velocity([30.0 * h, 6.0 * h, 20.0 * h])[0];
    let pocket = |x: f64, z: f64| {
        let u = s.velocity([x * h, 6.0 * h, z * h]);
        (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt()
    };
    // pocket centres at x = 15, 30, 45 voxels, floor of the channel at z = 16
    let mid = pocket(30.0, 12.0);
    let bottom = pocket(30.0, 9.0);
    eprintln!("channel {channel:.3e}, pocket middle {mid:.3e}, bottom {bottom:.3e} m/s");
    assert!(mid < 0.05 * channel && bottom < 0.01 * channel);
    // The manifest's own 2 PV: settling into the pockets takes about one pore volume (1 PV held
    // one particle there on the voxel staircase, none on the smoothed surface; 2 PV: eight).
    let r = run_case("dead-ends", &[]);
    let in_pockets: Vec<_> = r
        .retained()
        .filter(|e| e.position.unwrap()[2] < 16.0 * h)
        .collect();
    eprintln!(
        "retained {}, in pockets {}",
        r.count("retained"),
        in_pockets.len()
    );
    // come to rest on the pocket floor (deposition), or on a particle resting there, which
    // the classifier counts as held by another particle (bridging)
    assert!(in_pockets.iter().any(|e| e.mechanism == "deposition"));
    assert!(in_pockets
        .iter()
        .all(|e| e.mechanism == "deposition" || e.mechanism == "bridging"));
}

#[test]
fn hard_polydisperse_one_to_ten() {
    let r = run_case("polydisperse", &["coupling.pore_volumes=0.6"]);
    let n = r.events.len() as f64;
    let small = r.events.iter().filter(|e| e.diameter < 5e-6).count() as f64;
    let large = r
        .events
        .iter()
        .filter(|e| (e.diameter - 20e-6).abs() < 1e-9)
        .count() as f64;
    assert_eq!(small + large, n, "only the two classes");
    // 80 % small by number, binomial standard error
    let se = (0.8 * 0.2 / n).sqrt();
    eprintln!("{n} injected, small fraction {:.3} ± {se:.3}", small / n);
    assert!((small / n - 0.8).abs() < 3.5 * se);
    let retained = |big: bool| r.retained().filter(|e| (e.diameter > 10e-6) == big).count() as f64;
    assert!(
        retained(true) / large > retained(false) / small,
        "the 20 µm class is retained more often"
    );
}

#[test]
fn hard_isolated_pores_take_no_flow_and_no_particles() {
    let dir = case("isolated-pores");
    let with = load(
        &dir.join("grains40-cavities.mhd"),
        &Segmentation::Label(0.0),
    );
    let without = load(
        &case("images").join("grains40.mhd"),
        &Segmentation::Label(0.0),
    );
    let a = PoreSpace::analyse(&with, Axis::X).unwrap();
    let b = PoreSpace::analyse(&without, Axis::X).unwrap();
    // the cavities are dropped: the flow sees exactly the same pore space
    assert_eq!(a.fluid.pore, b.fluid.pore);
    let carved =
        with.pore.iter().filter(|&&p| p).count() - without.pore.iter().filter(|&&p| p).count();
    assert_eq!(carved, 1340, "as `poretrap generate` reported");
    let r = run_case("isolated-pores", &["coupling.pore_volumes=0.3"]);
    let phi = r.results["porosity"].as_f64().unwrap();
    let connected = r.results["connected_porosity"].as_f64().unwrap();
    let isolated = with
        .pore
        .iter()
        .zip(&a.fluid.pore)
        .filter(|(&p, &f)| p && !f)
        .count();
    assert!((phi - connected - isolated as f64 / 64000.0).abs() < 1e-12);
    assert!(isolated >= carved);
    for e in r.events.iter().filter(|e| e.position.is_some()) {
        let v = voxel_of(&with, e.position.unwrap());
        let isolated_voxel = with.pore[v] && !a.fluid.pore[v];
        assert!(!isolated_voxel, "a particle in an isolated pore");
    }
}

/// Φ(x) from erfc (Abramowitz & Stegun 7.1.26, |error| < 1.5e-7).
fn normal_cdf(x: f64) -> f64 {
    let z = x.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.3275911 * z);
    let poly = t
        * (0.254829592
            + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))));
    let erfc = poly * (-z * z).exp();
    if x >= 0.0 {
        1.0 - 0.5 * erfc
    } else {
        0.5 * erfc
    }
}

#[test]
fn hard_grey_image_segmented_by_otsu() {
    let r = run_case("otsu-grey", &["coupling.pore_volumes=0.2"]);
    let t = r.results["segmentation_threshold"].as_f64().unwrap();
    // levels 60 and 180 with equal noise: Otsu's split near the middle
    assert!((t - 120.0).abs() <= 4.0, "{t}");
    assert!(r
        .stdout
        .contains(&format!("segmented at grey threshold {t}")));
    let labels = load(
        &case("images").join("grains40.mhd"),
        &Segmentation::Label(0.0),
    );
    let n = labels.pore.len() as f64;
    let phi = labels.pore.iter().filter(|&&p| p).count() as f64 / n;
    assert!((phi - 0.367109375).abs() < 1e-12);
    // grey = round(level + 25 z) is pore when ≤ t, i.e. z < (t + 0.5 − level) / 25
    let p_pore = normal_cdf((t + 0.5 - 60.0) / 25.0);
    let p_solid = normal_cdf((t + 0.5 - 180.0) / 25.0);
    let expected = phi * p_pore + (1.0 - phi) * p_solid;
    let var = phi * p_pore * (1.0 - p_pore) + (1.0 - phi) * p_solid * (1.0 - p_solid);
    let se = (var / n).sqrt();
    let measured = r.results["porosity"].as_f64().unwrap();
    eprintln!("threshold {t}, porosity {measured:.5}, expected {expected:.5} ± {se:.5}");
    assert!((measured - expected).abs() < 4.0 * se);
    // the noise's pore specks in the grains are isolated, not connected
    assert!(r.results["connected_porosity"].as_f64().unwrap() < measured);
}
