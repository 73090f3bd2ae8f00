//! Re-solving with OpenFOAM after deposition, as the coupling loop of `run` does (the same
//! `OpenfoamFlow`): the second pore space has extra solid voxels (painted spheres where the flow
//! was fastest), its voxel case is rebuilt, and simpleFoam starts from the first solution. The warm start must reach the same
//! permeability as a cold start in fewer iterations. Skips when OpenFOAM is missing.

use poretrap::coupling::openfoam::OpenfoamFlow;
use poretrap::coupling::paint::paint_spheres;
use poretrap::coupling::FlowSolver;
use poretrap::foam::case::CaseSpec;
use poretrap::foam::run::Openfoam;
use poretrap::geom::{unlinear, Axis};
use poretrap::image::synthetic::{random_sphere_pack, RadiusDistribution};
use poretrap::mesh::voxel_hex::{flowing_voxels, SideCondition};

#[test]
fn warm_restart_after_deposition_saves_iterations() {
    let foam = match Openfoam::locate(None, None, false) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("skipping warm restart: {e}");
            return;
        }
    };
    let h = 5e-6;
    let pack = random_sphere_pack(
        [20, 20, 20],
        h,
        0.35,
        RadiusDistribution::Uniform { min: 2.5, max: 3.5 },
        11,
    )
    .unwrap();
    let keep = flowing_voxels(&pack.mask, Axis::X).unwrap();
    let mut clean = pack.mask.clone();
    clean.pore = keep;
    let root = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("openfoam_resolve");
    let _ = std::fs::remove_dir_all(&root);
    let spec = CaseSpec {
        axis: Axis::X,
        sides: SideCondition::Wall,
        ..CaseSpec::default()
    };
    let darcy = 1e-4;
    let mut warm = OpenfoamFlow::new(foam.clone(), spec.clone(), root.join("warm"), darcy);
    let first = warm.solve(&clean).unwrap_or_else(|e| panic!("{e:#}"));
    let k0 = first.permeability();

    // Deposits: spheres of 1.5 voxels on the four fastest voxels in the middle of the sample.
    let mut fast: Vec<(f64, [f64; 3])> = (0..clean.pore.len())
        .filter(|&n| clean.pore[n])
        .map(|n| {
            let p = unlinear(clean.dims, n);
            let x = p.map(|i| (i as f64 + 0.5) * h);
            let u = first.velocity(x);
            (u[0], x)
        })
        .filter(|(_, x)| (6.0 * h..14.0 * h).contains(&x[0]))
        .collect();
    fast.sort_by(|a, b| b.0.total_cmp(&a.0));
    let spheres: Vec<([f64; 3], f64)> = fast.iter().take(4).map(|&(_, x)| (x, 1.5 * h)).collect();
    let (clogged, painted) = paint_spheres(&clean, &spheres);
    assert!(painted > 4, "painted {painted}");

    let k_warm = warm
        .solve(&clogged)
        .unwrap_or_else(|e| panic!("{e:#}"))
        .permeability();
    let mut cold = OpenfoamFlow::new(foam, spec, root.join("cold"), darcy);
    let k_cold = cold
        .solve(&clogged)
        .unwrap_or_else(|e| panic!("{e:#}"))
        .permeability();
    let (it0, it_warm, it_cold) = (
        warm.solves[0].iterations,
        warm.solves[1].iterations,
        cold.solves[0].iterations,
    );
    eprintln!(
        "clean k {k0:e} ({it0} iterations, {} cells); {painted} voxels painted; clogged k warm \
         {k_warm:e} ({it_warm} iterations), cold {k_cold:e} ({it_cold} iterations, {} cells)",
        warm.solves[0].cells, cold.solves[0].cells
    );
    assert!(warm.solves[1].warm_start && !cold.solves[0].warm_start);
    assert!(k_warm < k0, "deposits lower k: {k_warm:e} vs {k0:e}");
    // Both stop when Q changes by < 1e-5 over 50 iterations; they agree to about that.
    assert!(
        (k_warm / k_cold - 1.0).abs() < 1e-3,
        "warm {k_warm:e} vs cold {k_cold:e}"
    );
    assert!(
        it_warm < it_cold,
        "warm start {it_warm} iterations, cold {it_cold}"
    );
    // The second case starts from the first solution: its 0.orig/U is a nonuniform list.
    let second = warm.solves[1].case_dir.clone().unwrap();
    assert_eq!(second, root.join("warm_resolve1"));
    let u0 = std::fs::read_to_string(second.join("0.orig/U")).unwrap();
    assert!(u0.contains("internalField   nonuniform List<vector>"));
}
