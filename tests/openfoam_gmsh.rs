//! The OpenFOAM gmsh route (marching-cubes surface → gmsh tetrahedra → gmshToFoam → simpleFoam)
//! against the voxel route on the same SC cell, and a surface gmsh cannot mesh. Runs the real
//! gmsh 4.8 and OpenFOAM v1912; each test says why it skips when they are missing.

use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

use poretrap::foam::case::{write_case, CaseSpec, FoamCase};
use poretrap::foam::run::{run_case, FlowResult, FoamError, Openfoam, RunOptions};
use poretrap::foam::tet_case::{MeshRoute, TetMesh};
use poretrap::geom::Axis;
use poretrap::image::synthetic::{sphere_array, Lattice};
use poretrap::mesh::voxel_hex::SideCondition;
use poretrap::proc::supervise::Cancel;

/// One OpenFOAM job at a time: the test threads share two cores with other users.
static OPENFOAM: Mutex<()> = Mutex::new(());

fn tools(test: &str) -> Option<Openfoam> {
    match Openfoam::locate(None, None, false) {
        Ok(f) if f.gmsh.is_some() => Some(f),
        Ok(_) => {
            eprintln!("skipping {test}: gmsh not on PATH (apt-get install gmsh)");
            None
        }
        Err(e) => {
            eprintln!("skipping {test}: {e}");
            None
        }
    }
}

fn case_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("openfoam_gmsh")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn spec(mesh: MeshRoute) -> CaseSpec {
    CaseSpec {
        axis: Axis::X,
        sides: SideCondition::Symmetry,
        mesh,
        ..CaseSpec::default()
    }
}

fn solve(
    foam: &Openfoam,
    name: &str,
    m: &poretrap::image::voxel::PoreMask,
    spec: &CaseSpec,
) -> (FoamCase, Result<FlowResult, FoamError>) {
    let _one_at_a_time = OPENFOAM.lock().unwrap_or_else(|e| e.into_inner());
    let case = write_case(&case_dir(name), m, spec).expect("case renders");
    let opts = RunOptions {
        solver_timeout: Some(poretrap::proc::limit::StepLimit::new(
            Some(std::time::Duration::from_secs(600)),
            std::time::Duration::ZERO,
        )),
        ..RunOptions::default()
    };
    let rt = tokio::runtime::Runtime::new().unwrap();
    let t = Instant::now();
    let r = rt.block_on(run_case(foam, &case, opts, &Cancel::new()));
    if let Ok(r) = &r {
        eprintln!(
            "{name}: {} cells, {} iterations (stagnated: {}), k = {:e} m2, {:.1} s; {}",
            r.mesh.cells,
            r.iterations,
            r.stagnated,
            r.permeability,
            t.elapsed().as_secs_f64(),
            r.mesh
        );
    }
    (case, r)
}

/// SC cell, c = 0.125, 16³ voxels of 10 µm: the tetrahedral k is within 15 % of the voxel k,
/// the velocity mapped back onto the voxels carries the flow rate, and checkMesh calls the mesh
/// OK. The surface encloses the image's pore volume (volume-preserving shift of the smoothed
/// field; without it the σ = 1 surface shrank the sphere to solid fraction 0.100 and k rose).
/// What is left is the tetrahedra's own deficit, which does not shrink with refinement (see
/// the channel test below). Measured: −6.4 % from the voxel k (+0.8 % from Zick & Homsy);
/// before the shift +11.3 %.
#[test]
fn gmsh_route_is_close_to_the_voxel_route_on_an_sc_cell() {
    let Some(foam) = tools("gmsh_sc_cell") else {
        return;
    };
    let n = 16;
    let sc = sphere_array(Lattice::SimpleCubic, 0.125, n, 1, 10e-6).unwrap();
    let (_, voxel) = solve(&foam, "sc16_voxel", &sc.mask, &spec(MeshRoute::Voxel));
    let voxel = voxel.unwrap_or_else(|e| panic!("{e}"));
    let (case, tet) = solve(
        &foam,
        "sc16_gmsh",
        &sc.mask,
        &spec(MeshRoute::Gmsh(TetMesh::default())),
    );
    let tet = tet.unwrap_or_else(|e| panic!("{e}"));
    let bias = tet.permeability / voxel.permeability - 1.0;
    eprintln!(
        "SC c = 0.125 at {n}^3: k voxel {:e}, gmsh {:e} m2, bias {:+.2} %",
        voxel.permeability,
        tet.permeability,
        100.0 * bias
    );
    assert!(tet.stagnated && voxel.stagnated);
    assert!(tet.mesh.ok, "{}", tet.mesh);
    assert!(tet.mesh.cells > 3 * case.fluid_voxels, "{}", tet.mesh);
    assert!(bias.abs() < 0.15, "bias {bias}");
    // Darcy velocity from the mapped field: the mean of u_x over the whole box is Q/A.
    let n3 = (n * n * n) as f64;
    let mean_u: f64 = tet.velocity.iter().map(|v| v[0]).sum::<f64>() / n3;
    let q_over_a = tet.flow_rate / case.bulk_area();
    assert!(
        (mean_u / q_over_a - 1.0).abs() < 0.1,
        "mean u_x {mean_u:e} vs Q/A {q_over_a:e}"
    );
    // The patches gmshToFoam wrote as `patch` were retyped.
    let boundary = std::fs::read_to_string(case.dir.join("constant/polyMesh/boundary")).unwrap();
    let type_of = |patch: &str| {
        let at = boundary.find(&format!("    {patch}\n")).unwrap();
        boundary[at..].lines().nth(2).unwrap().trim().to_string()
    };
    assert_eq!(type_of("grains"), "type            wall;");
    assert_eq!(type_of("sides"), "type            symmetry;");
    assert_eq!(type_of("inlet"), "type            patch;");
    let allrun = std::fs::read_to_string(case.dir.join("Allrun")).unwrap();
    assert!(allrun.contains("gmsh -3 -format msh22 -o pore.msh pore.geo > log.gmsh 2>&1"));
    assert!(allrun.contains("gmshToFoam pore.msh"));
    assert!(!allrun.contains("polyDualMesh"));
    assert_eq!(tet.gmsh_script.as_deref(), Some("pore.geo"));
}

/// Plane Poiseuille flow, gap h = 16 voxels of 10 µm between flat walls 3 voxels thick
/// (box 16 x 22 x 16, symmetry sides): k = h³ / (12 H) over the whole section H = 22 voxels.
/// The marching-cubes walls are the voxel faces, so this isolates the flow discretisation.
/// On gmsh's tetrahedra as they are OpenFOAM gave −20.2, −17.0, −14.7 and −13.4 % at gaps 8, 12,
/// 16 and 24 (not converging as the mesh refines); on their dual polyhedra −4.5 % at 12 and
/// −2.8 % at 16 (`TetMesh::dual`, not yet the default).
#[test]
fn gmsh_route_gives_plane_poiseuille_flow() {
    let Some(foam) = tools("gmsh_channel") else {
        return;
    };
    let (h, w) = (16, 3);
    let dims = [h, h + 2 * w, h];
    let pore = (0..dims[2])
        .flat_map(|_k| {
            (0..dims[1]).flat_map(move |j| (0..dims[0]).map(move |_i| (w..w + h).contains(&j)))
        })
        .collect();
    let mask = poretrap::image::voxel::PoreMask::new(dims, 10e-6, pore);
    let dual = TetMesh {
        dual: true,
        ..TetMesh::default()
    };
    let (case, r) = solve(&foam, "channel16_gmsh", &mask, &spec(MeshRoute::Gmsh(dual)));
    let r = r.unwrap_or_else(|e| panic!("{e}"));
    let allrun = std::fs::read_to_string(case.dir.join("Allrun")).unwrap();
    assert!(allrun.contains("polyDualMesh 80 -concaveMultiCells -overwrite"));
    let voxel = 10e-6;
    let exact = (h as f64 * voxel).powi(3) / (12.0 * dims[1] as f64 * voxel);
    let err = r.permeability / exact - 1.0;
    eprintln!(
        "channel h = {h}: k {:e}, exact {exact:e} m2, {:+.2} %",
        r.permeability,
        100.0 * err
    );
    assert!(r.stagnated);
    assert!(
        err.abs() < 0.04,
        "k {:e} vs exact {exact:e}",
        r.permeability
    );
}

/// The unsmoothed (binary) marching-cubes surface of an SC cell as marching cubes makes it (no
/// grid clearance, no sliver cleaning, no keep-the-triangles fallback): gmsh 4.8 fails on it
/// ("Wrong topology of boundary mesh for parametrization"). The error names the step, shows
/// gmsh's log and suggests the voxel route; the case stays. (With the default clearance and
/// cleaning gmsh meshes this surface.)
#[test]
fn a_surface_gmsh_cannot_mesh_names_the_step_and_suggests_voxels() {
    let Some(foam) = tools("gmsh_failure") else {
        return;
    };
    let sc = sphere_array(Lattice::SimpleCubic, 0.125, 16, 1, 10e-6).unwrap();
    let binary = TetMesh {
        smoothing_sigma: 0.0,
        grid_clearance: 0.0,
        clean: None,
        keep_surface_fallback: false,
        ..TetMesh::default()
    };
    let (case, r) = solve(
        &foam,
        "sc16_binary",
        &sc.mask,
        &spec(MeshRoute::Gmsh(binary)),
    );
    let err = r.expect_err("gmsh meshes the binary surface");
    let msg = err.to_string();
    eprintln!("{msg}");
    assert!(matches!(err, FoamError::Gmsh { .. }), "{msg}");
    let head = format!(
        "step gmsh failed: gmsh could not mesh the pore surface; the case is kept in {}; the \
         voxel route meshes any image (flow.mesh: voxel)\ngmsh's errors: Wrong topology of \
         boundary mesh for parametrization; No elements in volume 1\nprocess didn't exit \
         successfully: `",
        case.dir.display()
    );
    assert!(msg.starts_with(&head), "{msg}");
    assert!(
        msg.contains("-3 -format msh22 -o pore.msh pore.geo"),
        "{msg}"
    );
    assert!(msg.contains("log.gmsh ---"), "{msg}");
    assert!(msg.contains("Error"), "{msg}");
    assert!(case.dir.join("pore.stl").is_file() && case.dir.join("log.gmsh").is_file());
}
