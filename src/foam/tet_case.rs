//! The gmsh (tetrahedral) mesh route of a flow case: the pore surface as a multi-solid STL, the
//! gmsh script, and the Allrun steps gmsh → gmshToFoam → patch types fixed with foamDictionary.
//! The voxel route's steps are here too, so `case` picks one of two texts.

use std::path::Path;

use crate::geom::Axis;
use crate::image::voxel::PoreMask;
use crate::mesh::clean::{clean, CleanOptions, CleanReport};
use crate::mesh::gmsh::{geo_script, geo_script_keep_triangles, GmshOptions};
use crate::mesh::stl::write_ascii_solids;
use crate::mesh::surface::{Surface, SurfaceCheck, SurfaceError, SurfaceOptions, SurfaceTag};
use crate::mesh::voxel_hex::SideCondition;

/// File names inside the case folder.
pub const STL_FILE: &str = "pore.stl";
pub const GEO_FILE: &str = "pore.geo";
pub const MSH_FILE: &str = "pore.msh";
/// The fallback script (the surface triangles kept as they are).
pub const GEO_KEEP_FILE: &str = "pore_keep_surface.geo";

/// How the pore space becomes an OpenFOAM mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum MeshRoute {
    /// One hex cell per pore voxel (blockMesh + subsetMesh): exact on the image, the reference.
    #[default]
    Voxel,
    /// Tetrahedra from gmsh inside the smoothed marching-cubes surface of the pore space.
    Gmsh(TetMesh),
}

/// Settings of the gmsh route.
#[derive(Clone, Debug, PartialEq)]
pub struct TetMesh {
    /// Gaussian smoothing of the pore indicator before marching cubes, voxels. Default 1 (the
    /// only smoothing gmsh 4.8 was seen to mesh; an unsmoothed surface failed).
    pub smoothing_sigma: f64,
    /// Shift the smoothed field so that the surface encloses the image's pore volume (see
    /// `mesh::surface::volume_preserving_shift`). Default true: without it the σ = 1 surface
    /// of an SC cell (c = 0.125) holds solid fraction 0.100 at 16³ and 0.118 at 24³ (image
    /// 0.117, 0.126), which alone raises Zick & Homsy's k by 29 % and 7 %.
    pub preserve_volume: bool,
    /// Turn the tetrahedra into their dual polyhedra (`polyDualMesh`) before solving. Default
    /// false until it is understood on rock: on a Berea 40³ crop at (80, 80, 80) (walls) the
    /// dual gave k 1.0277e-11 m², +18 % from the voxel route, where the tets of the same surface
    /// give 8.62e-12 (−0.9 %); that dual mesh had 3 faces of skewness up to 99. Why it is
    /// wanted: OpenFOAM's cell-centred schemes on gmsh's tetrahedra do not converge to the Stokes
    /// solution as the mesh refines. Plane channel (gap 8-24 voxels, symmetry sides, tets of at
    /// most 1 voxel): k −20.2, −17.0, −14.7, −13.4 % from the exact h³/(12 H) at gaps 8, 12, 16,
    /// 24 (Gauss linear or leastSquares gradients, non-orthogonal correctors, limited
    /// laplacians all within 1 % of that); on the dual mesh of the same tets −5.8 % (12) and
    /// −2.0 % (24), with 4.4 times fewer cells and fewer iterations; the whole route as now
    /// (with `preserve_volume`) −4.5 % (12), −2.8 % (16). SC cell (c = 0.125) against Zick &
    /// Homsy at the mesh's own solid fraction: tets −6.9 % (16³), −9.2 % (24³); dual +7.3 %,
    /// +4.3 %, +2.7 % (16³, 24³, 30³).
    pub dual: bool,
    pub gmsh: GmshOptions,
    /// Marching-cubes vertices kept at least this many voxel edges from the grid points (see
    /// `mesh::grid_clearance`): no vertex clusters, so no needles. Default 0.2: smallest
    /// triangle angle of a Berea 40³ crop's surface 0.009° without, 3.0° at 0.05, 6.0° at 0.1,
    /// 12.2° at 0.2.
    pub grid_clearance: f64,
    /// Collapse the marching-cubes slivers before gmsh (see `mesh::clean`); None hands gmsh the
    /// raw marching-cubes triangles. Default: the default cleaning.
    pub clean: Option<CleanOptions>,
    /// When gmsh cannot remesh the surface, mesh inside its triangles as they are
    /// (`pore_keep_surface.geo`). Default true: on the raw marching-cubes triangles of a Berea
    /// 40³ crop this gave max non-orthogonality 88° and simpleFoam diverged, but with the grid
    /// clearance and the sliver cleaning checkMesh passes (69.8°) and it converges. If this
    /// script fails too, the run stops with the gmsh error that points to the voxel route.
    pub keep_surface_fallback: bool,
}

impl Default for TetMesh {
    fn default() -> Self {
        TetMesh {
            smoothing_sigma: 1.0,
            preserve_volume: true,
            dual: false,
            gmsh: GmshOptions::default(),
            grid_clearance: 0.2,
            clean: Some(CleanOptions::default()),
            keep_surface_fallback: true,
        }
    }
}

/// Why the gmsh inputs cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum TetCaseError {
    #[error("extracting the pore surface for gmsh: {0}")]
    Surface(#[from] SurfaceError),
    #[error(
        "the pore surface is not closed ({0:?}); gmsh needs a watertight surface; use flow.mesh: voxel"
    )]
    NotClosed(SurfaceCheck),
}

/// The inputs of the gmsh route.
#[derive(Clone, Debug)]
pub struct TetInputs {
    /// Multi-solid ASCII STL, voxel units.
    pub stl: Vec<u8>,
    pub geo: String,
    /// The fallback script, if enabled.
    pub geo_keep: Option<String>,
    pub check: SurfaceCheck,
    /// What the sliver cleaning did, if it ran.
    pub cleaned: Option<CleanReport>,
    /// The pore space meets a side face (there is a `sides` patch).
    pub has_sides: bool,
    /// Allrun turns the tetrahedra into their dual polyhedra ([`TetMesh::dual`]).
    pub dual: bool,
}

/// The surface and script of the gmsh route.
pub fn tet_inputs(mask: &PoreMask, axis: Axis, tet: &TetMesh) -> Result<TetInputs, TetCaseError> {
    let (surface, field) = Surface::extract_with_field(
        mask,
        axis,
        &SurfaceOptions {
            smoothing_sigma: tet.smoothing_sigma,
            flowing_only: true,
            grid_clearance: tet.grid_clearance,
            preserve_volume: tet.preserve_volume,
        },
    )?;
    let (surface, cleaned) = match &tet.clean {
        Some(opts) => {
            let (s, report) = clean(&surface, &field, opts);
            (s, Some((opts.clone(), report)))
        }
        None => (surface, None),
    };
    let check = surface.check();
    if !check.is_closed_manifold() {
        return Err(TetCaseError::NotClosed(check));
    }
    let mut stl = Vec::new();
    // Writing into a Vec cannot fail.
    let _ = write_ascii_solids(&mut stl, &surface, 1.0);
    let note = surface_note(
        tet.smoothing_sigma,
        tet.preserve_volume,
        tet.grid_clearance,
        cleaned.as_ref(),
    );
    let geo = geo_script(STL_FILE, mask.dims, axis, &note, mask.voxel_size, &tet.gmsh);
    let solids: Vec<&str> = SurfaceTag::ALL
        .iter()
        .filter(|t| surface.tags.contains(t))
        .map(|t| t.name())
        .collect();
    let geo_keep = tet.keep_surface_fallback.then(|| {
        geo_script_keep_triangles(
            STL_FILE,
            mask.dims,
            axis,
            &note,
            mask.voxel_size,
            &solids,
            &tet.gmsh,
        )
    });
    Ok(TetInputs {
        stl,
        geo,
        geo_keep,
        check,
        cleaned: cleaned.map(|(_, r)| r),
        has_sides: surface.tags.contains(&SurfaceTag::Side),
        dual: tet.dual,
    })
}

/// How the STL was made, for the comments of the gmsh script.
fn surface_note(
    sigma: f64,
    preserve_volume: bool,
    clearance: f64,
    cleaned: Option<&(CleanOptions, CleanReport)>,
) -> String {
    let mut s = format!(
        "Pore/grain surface by marching cubes on the pore indicator smoothed with a Gaussian of\n\
         sigma = {sigma} voxels (poretrap mesh::surface), one STL solid per boundary: inlet, outlet,\n\
         sides, grains.\n"
    );
    if preserve_volume && sigma > 0.0 {
        s.push_str(
            "The smoothed field shifted by the constant that makes the surface enclose the image's\n\
             pore volume (mesh::surface::volume_preserving_shift): smoothing alone shrinks convex grains.\n",
        );
    }
    if clearance > 0.0 {
        s.push_str(&format!(
            "Vertices kept {clearance} voxel edges or more from the grid points (mesh::grid_clearance):\n\
             no vertex clusters at grid points, so no needle triangles.\n"
        ));
    }
    match cleaned {
        Some((o, r)) => s.push_str(&format!(
            "Slivers collapsed before meshing (poretrap mesh::clean: half-edge collapses, grain walls\n\
             within {} voxels of the marching-cubes level, box faces planar, edges <= {} voxels):\n\
             {} -> {} triangles, smallest angle {:.3} -> {:.1} degrees.\n",
            o.tolerance,
            o.max_edge,
            r.triangles_before,
            r.triangles_after,
            r.min_angle_before_deg,
            r.min_angle_after_deg
        )),
        None => s.push_str("The marching-cubes triangles as they are (no sliver cleaning).\n"),
    }
    s
}

/// Allrun steps 1–2 of the voxel route.
pub fn voxel_mesh_steps(refine: usize) -> String {
    let cells = if refine > 1 {
        format!(
            "{refine} x {refine} x {refine} cells per voxel (flow.refine;\n\
             #    why: see system/blockMeshDict)"
        )
    } else {
        "one cell per voxel".to_string()
    };
    format!(
        "# 1. Hex mesh of the whole image box, {cells}. blockMesh numbers the cells\n\
     #    i + Nx*j + Nx*Ny*k, the x-fastest order of its grid.\n\
     blockMesh > log.blockMesh 2>&1\n\
     \n\
     # 2. Keep the fluid cells only. constant/fluidCells lists them (written by poretrap from the\n\
     #    image); the faces between kept and removed cells join the wall patch \"grains\".\n\
     mkdir -p constant/polyMesh/sets\n\
     cp constant/fluidCells constant/polyMesh/sets/fluid\n\
     subsetMesh fluid -patch grains -overwrite > log.subsetMesh 2>&1"
    )
}

/// The `foamDictionary` retyping of the patches gmshToFoam writes as plain `patch`:
/// (patch, type).
pub fn patch_types(sides: SideCondition) -> [(&'static str, &'static str); 2] {
    [("grains", "wall"), ("sides", sides.patch_type())]
}

/// Allrun steps 1–2 of the gmsh route; `has_sides`: the pore space meets a side face (else
/// gmsh writes no `sides` patch to retype); `fallback`: try the keep-the-triangles script when
/// the first one fails.
pub fn tet_mesh_steps(sides: SideCondition, has_sides: bool, fallback: bool, dual: bool) -> String {
    let first = format!("gmsh -3 -format msh22 -o {MSH_FILE} {GEO_FILE} > log.gmsh 2>&1");
    let gmsh = if fallback {
        format!(
            "#    If gmsh cannot reparametrise the patches, mesh inside the triangles as they are.\n\
             {first} ||\n    gmsh -3 -format msh22 -o {MSH_FILE} {GEO_KEEP_FILE} > log.gmsh_keep_surface 2>&1"
        )
    } else {
        first
    };
    let mut s = format!(
        "# 1. Tetrahedra inside the pore surface {STL_FILE} (marching cubes, one STL solid per\n\
         #    boundary), see {GEO_FILE}. The mesh is saved in metres, in gmsh's 2.2 format.\n\
         {gmsh}\n\
         \n\
         # 2. To OpenFOAM. gmshToFoam names the patches after gmsh's physical groups and makes\n\
         #    them all of type patch: the pore walls become walls, the sides as chosen.\n\
         gmshToFoam {MSH_FILE} > log.gmshToFoam 2>&1\n"
    );
    for (patch, ty) in patch_types(sides) {
        if patch == "sides" && !has_sides {
            continue;
        }
        s.push_str(&format!(
            "foamDictionary constant/polyMesh/boundary -entry entry0/{patch}/type -set {ty} > log.foamDictionary.{patch} 2>&1\n"
        ));
    }
    if dual {
        s.push_str(&format!("\n{}\n", dual_step()));
    }
    s.pop();
    s
}

/// The `polyDualMesh` arguments: feature angle, degrees (patch boundaries are features
/// whatever the angle; 80 keeps the smooth grain walls from being split at their facets),
/// then the options.
pub const DUAL_ARGS: [&str; 3] = ["80", "-concaveMultiCells", "-overwrite"];

/// Allrun text of the dual-mesh step (see [`TetMesh::dual`]).
fn dual_step() -> String {
    format!(
        "# 2b. Tetrahedra to their dual polyhedra (one cell per tetrahedron vertex), patch types kept.\n\
         #    Why: OpenFOAM's cell-centred schemes on gmsh's tetrahedra miss the Stokes flow by a\n\
         #    margin that does not shrink with refinement (plane channel, tets <= 1 voxel: k -20 %\n\
         #    at a gap of 8 voxels, -13 % at 24); on the dual cells -4.5 % at 12, -2.8 % at 16.\n\
         polyDualMesh {} > log.polyDualMesh 2>&1",
        DUAL_ARGS.join(" ")
    )
}

/// Write the gmsh inputs into the case folder.
pub fn write_tet_inputs(
    dir: &Path,
    stl: &[u8],
    geo: &str,
    geo_keep: Option<&str>,
) -> Result<(), (std::path::PathBuf, std::io::Error)> {
    let mut files = vec![(STL_FILE, stl), (GEO_FILE, geo.as_bytes())];
    if let Some(k) = geo_keep {
        files.push((GEO_KEEP_FILE, k.as_bytes()));
    }
    for (name, bytes) in files {
        let path = dir.join(name);
        std::fs::write(&path, bytes).map_err(|e| (path, e))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn allrun_steps_retype_the_patches() {
        let s = tet_mesh_steps(SideCondition::Symmetry, true, true, true);
        assert!(s.contains("gmsh -3 -format msh22 -o pore.msh pore.geo > log.gmsh 2>&1"));
        assert!(s.contains(
            "foamDictionary constant/polyMesh/boundary -entry entry0/grains/type -set wall"
        ));
        assert!(s.contains("entry0/sides/type -set symmetry"));
        assert!(!s.ends_with('\n'));
        assert!(s.contains("pore.geo > log.gmsh 2>&1 ||\n    gmsh -3 -format msh22 -o pore.msh pore_keep_surface.geo"));
        assert!(
            s.ends_with("polyDualMesh 80 -concaveMultiCells -overwrite > log.polyDualMesh 2>&1")
        );
        let plain = tet_mesh_steps(SideCondition::Wall, false, false, false);
        assert!(!plain.contains("entry0/sides"));
        assert!(!plain.contains("polyDualMesh"));
    }
}
