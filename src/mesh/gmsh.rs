//! The gmsh script that turns the multi-solid pore-surface STL into a tetrahedral mesh of the
//! pore space with physical groups inlet / outlet / sides / grains / fluid, for `gmshToFoam`.
//!
//! The recipe is gmsh's own STL-remeshing one (its tutorial t13): `ClassifySurfaces` splits the
//! triangulation into patches at sharp edges, `CreateGeometry` gives each patch a
//! parametrisation so it can be remeshed, then a surface loop and volume over all of them. What
//! worked with gmsh 4.8.4 on marching-cubes surfaces (../shared/SOLVERS.md): a 1-voxel Gaussian
//! on the image and a 30° angle; 60° and 80° failed with segment–facet intersections. The
//! physical groups are picked by position: the box faces are planes, so every patch of a face
//! lies in a thin box around it, and the grains are everything else.

use std::fmt::Write as _;

use crate::geom::{Axis, Dims};

/// Settings of the gmsh run.
#[derive(Clone, Debug, PartialEq)]
pub struct GmshOptions {
    /// Patches are split where neighbouring triangles meet at more than this, degrees.
    /// Default 30 (SOLVERS.md).
    pub feature_angle_deg: f64,
    /// Largest tetrahedron edge, voxels. Default 1 (about the resolution of the image).
    pub max_element_size: f64,
    /// Smallest element edge, voxels. Default 0.25.
    pub min_element_size: f64,
}

impl Default for GmshOptions {
    fn default() -> Self {
        GmshOptions {
            feature_angle_deg: 30.0,
            max_element_size: 1.0,
            min_element_size: 0.25,
        }
    }
}

/// Distance (voxels) within which a patch counts as lying on a box face.
const FACE_SLAB: f64 = 1e-3;

/// The `.geo` script meshing `stl_file` (voxel units, box [0, dims]) for flow along `axis`;
/// the saved mesh is scaled by `voxel_size` (m), so it is in metres. `surface_note` says how
/// the STL was made (comment lines without the leading `//`, quoted as they are).
pub fn geo_script(
    stl_file: &str,
    dims: Dims,
    axis: Axis,
    surface_note: &str,
    voxel_size: f64,
    opts: &GmshOptions,
) -> String {
    let a = axis.index();
    let mut s = String::new();
    let [nx, ny, nz] = dims;
    let _ = writeln!(
        s,
        "// Tetrahedral mesh of the pore space of a {nx} x {ny} x {nz} voxel image, flow along {axis}.\n\
         // Written by poretrap {}; run: gmsh -3 -format msh22 -o pore.msh pore.geo\n\
         // Lengths are in voxels here (well-conditioned for gmsh's tolerances); the saved mesh\n\
         // is scaled to metres by the voxel size.\n\
         Mesh.ScalingFactor = {voxel_size:e}; // m per voxel (the image)\n",
        env!("CARGO_PKG_VERSION")
    );
    for line in surface_note.lines() {
        let _ = writeln!(s, "// {line}");
    }
    let _ = writeln!(s, "Merge \"{stl_file}\";\n");
    let _ = writeln!(
        s,
        "// Split into patches where triangles meet at more than {angle} degrees, keep the solids'\n\
         // boundaries as patch edges (1), make every patch parametrisable so it can be remeshed (1),\n\
         // and do not split the patch boundary curves further (Pi).\n\
         // 30 degrees is what gmsh 4.8 meshed on such surfaces; 60 and 80 failed.\n\
         ClassifySurfaces{{{angle} * Pi / 180, 1, 1, Pi}};\n\
         CreateGeometry;\n",
        angle = opts.feature_angle_deg
    );
    let _ = writeln!(
        s,
        "// Element size in voxels: about one image voxel at most.\n\
         Mesh.MeshSizeMax = {};\n\
         Mesh.MeshSizeMin = {};\n\
         // 3D Delaunay (gmsh default), then gmsh's own optimisation of poorly shaped tetrahedra.\n\
         Mesh.Algorithm3D = 1;\n\
         Mesh.Optimize = 1;\n",
        opts.max_element_size, opts.min_element_size
    );
    s.push_str(
        "// The pore space: bounded by every patch (the outer box and the grains inside it).\n\
         Surface Loop(1) = Surface{:};\n\
         Volume(1) = {1};\n\n",
    );
    let e = FACE_SLAB;
    let slab = |d: usize, at: usize| -> String {
        let mut lo = [-e; 3];
        let mut hi = [nx as f64 + e, ny as f64 + e, nz as f64 + e];
        lo[d] = at as f64 - e;
        hi[d] = at as f64 + e;
        format!(
            "Surface In BoundingBox{{{}, {}, {}, {}, {}, {}}}",
            lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]
        )
    };
    let _ = writeln!(
        s,
        "// Boundaries by position: each box face is a plane, so its patches lie within {e} voxels of it.\n\
         inlet() = {};  // {axis} = 0\n\
         outlet() = {}; // {axis} = {}",
        slab(a, 0),
        slab(a, dims[a]),
        dims[a]
    );
    s.push_str("sides() = {};\n");
    for d in (0..3).filter(|&d| d != a) {
        for at in [0, dims[d]] {
            let _ = writeln!(
                s,
                "sides() += {}; // {} = {at}",
                slab(d, at),
                Axis::from_index(d)
            );
        }
    }
    s.push_str(
        "grains() = Surface{:};\n\
         grains() -= inlet();\n\
         grains() -= outlet();\n\
         grains() -= sides();\n\n\
         // Only elements in physical groups are saved; gmshToFoam names the patches after them.\n\
         Physical Surface(\"inlet\") = inlet();\n\
         Physical Surface(\"outlet\") = outlet();\n\
         If (#sides() > 0)\n  Physical Surface(\"sides\") = sides();\n\
         EndIf\n\
         Physical Surface(\"grains\") = grains();\n\
         Physical Volume(\"fluid\") = {1};\n",
    );
    s
}

/// The fallback script: tetrahedra inside the surface triangles as they are, without
/// `ClassifySurfaces`/`CreateGeometry`. Each STL solid is one discrete surface, numbered in file
/// order, so `solids` (the solid names in the order they were written) names the physical
/// groups. Used when gmsh cannot parametrise the patches ("Wrong topology of boundary mesh for
/// parametrization": a patch whose boundary touches itself at a vertex, seen on every Berea
/// crop tried). The tetrahedra next to the walls inherit the shape of the surface triangles: on
/// the raw marching-cubes triangles of a 40³ Berea crop (angles down to 0.03°) checkMesh gave a
/// max non-orthogonality of 88° and simpleFoam diverged; on the same surface with its vertices
/// kept off the grid points and its slivers collapsed (smallest angle 12°) 69.8°, and it
/// converged (BENCHMARKS.md).
pub fn geo_script_keep_triangles(
    stl_file: &str,
    dims: Dims,
    axis: Axis,
    surface_note: &str,
    voxel_size: f64,
    solids: &[&str],
    opts: &GmshOptions,
) -> String {
    let [nx, ny, nz] = dims;
    let mut s = format!(
        "// Tetrahedral mesh of the pore space of a {nx} x {ny} x {nz} voxel image, flow along {axis},\n\
         // inside the pore surface's triangles as they are (the fallback when the patches of\n\
         // pore.geo cannot be reparametrised). Written by poretrap {};\n\
         // run: gmsh -3 -format msh22 -o pore.msh pore_keep_surface.geo\n\
         Mesh.ScalingFactor = {voxel_size:e}; // m per voxel (the image)\n\n",
        env!("CARGO_PKG_VERSION"),
    );
    for line in surface_note.lines() {
        let _ = writeln!(s, "// {line}");
    }
    let _ = write!(
        s,
        "Merge \"{stl_file}\";\n\n\
         // Interior element size in voxels (about one image voxel at most); the surface keeps its\n\
         // triangles, so the wall cells are as fine as the surface.\n\
         Mesh.MeshSizeMax = {};\n\
         Mesh.MeshSizeMin = {};\n\
         // 3D Delaunay (gmsh default), then gmsh's own optimisation of poorly shaped tetrahedra.\n\
         Mesh.Algorithm3D = 1;\n\
         Mesh.Optimize = 1;\n\n\
         Surface Loop(1) = Surface{{:}};\n\
         Volume(1) = {{1}};\n\n\
         // One discrete surface per STL solid, numbered in the order of the file.\n",
        opts.max_element_size, opts.min_element_size
    );
    for (n, name) in solids.iter().enumerate() {
        let _ = writeln!(s, "Physical Surface(\"{name}\") = {{{}}};", n + 1);
    }
    s.push_str("Physical Volume(\"fluid\") = {1};\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn script_picks_the_faces_by_position() {
        let g = geo_script(
            "pore.stl",
            [10, 20, 30],
            Axis::Y,
            "Pore surface by marching cubes.\nOne STL solid per boundary.",
            5.345e-6,
            &GmshOptions::default(),
        );
        assert!(g.contains("Mesh.ScalingFactor = 5.345e-6;"));
        assert!(g.contains("// Pore surface by marching cubes.\n// One STL solid per boundary.\nMerge \"pore.stl\";"));
        assert!(g.contains("ClassifySurfaces{30 * Pi / 180, 1, 1, Pi};"));
        assert!(g.contains(
            "inlet() = Surface In BoundingBox{-0.001, -0.001, -0.001, 10.001, 0.001, 30.001};"
        ));
        assert!(g.contains(
            "outlet() = Surface In BoundingBox{-0.001, 19.999, -0.001, 10.001, 20.001, 30.001};"
        ));
        assert_eq!(g.matches("sides() += ").count(), 4);
        assert!(g.contains("// z = 30"));
        assert!(g.contains("Physical Volume(\"fluid\") = {1};"));
        let k = geo_script_keep_triangles(
            "pore.stl",
            [10, 20, 30],
            Axis::Y,
            "Surface.",
            5.345e-6,
            &["inlet", "outlet", "grains"],
            &GmshOptions::default(),
        );
        assert!(!k.contains("ClassifySurfaces") && !k.contains("CreateGeometry"));
        assert!(k.contains("// Surface.\nMerge \"pore.stl\";"));
        assert!(k.contains("Physical Surface(\"outlet\") = {2};"));
        assert!(k.contains("Physical Surface(\"grains\") = {3};"));
    }
}
