//! Voxel hex mesh of the pore space for OpenFOAM: a blockMesh box with one cell per voxel (or,
//! with flow.refine r, per voxel of the image upsampled by r: r³ cells per image voxel) and
//! patches inlet (flow-axis min), outlet (max), sides and an empty `grains` wall patch, plus the
//! cellSet of the fluid cells that `subsetMesh fluid -patch grains -overwrite` keeps.
//!
//! blockMesh numbers the cells of a single block i + Nx·j + Nx·Ny·k (checked against v1912's
//! cell centres), which is [`crate::geom::linear`]: the cellSet is the list of linear indices of
//! the kept voxels, and subsetMesh keeps them in increasing index order.

use std::collections::VecDeque;
use std::fmt::Write as _;

use crate::foam::dict::{self, Dict};
use crate::geom::{linear, unlinear, volume, Axis, Dims};
use crate::image::voxel::PoreMask;

/// What the four box faces parallel to the flow are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SideCondition {
    /// No-slip walls: a sample sealed in a sleeve.
    Wall,
    /// Mirror planes (zero normal velocity, zero shear): a periodic-like cut of a larger medium.
    Symmetry,
}

impl SideCondition {
    /// The OpenFOAM patch type of `sides`.
    pub fn patch_type(self) -> &'static str {
        match self {
            SideCondition::Wall => "wall",
            SideCondition::Symmetry => "symmetry",
        }
    }
}

/// Which voxels become cells.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum VoxelMeshError {
    #[error("the pore space has no voxel on the inlet face ({axis} = 0)")]
    NoInlet { axis: Axis },
    #[error("the pore space has no voxel on the outlet face ({axis} = max)")]
    NoOutlet { axis: Axis },
    #[error("no pore path connects the inlet and outlet faces along {axis}")]
    NotPercolating { axis: Axis },
}

/// The voxels that carry flow: pore voxels face-connected (6-neighbourhood, as hex cells share
/// faces) to both the inlet and the outlet face. Isolated pores would leave the pressure
/// equation without a reference in their cells, so they are not meshed.
pub fn flowing_voxels(mask: &PoreMask, axis: Axis) -> Result<Vec<bool>, VoxelMeshError> {
    let d = mask.dims;
    let a = axis.index();
    if !any_on_face(mask, a, 0) {
        return Err(VoxelMeshError::NoInlet { axis });
    }
    if !any_on_face(mask, a, d[a] - 1) {
        return Err(VoxelMeshError::NoOutlet { axis });
    }
    let from_inlet = reach(mask, |p| p[a] == 0);
    let from_outlet = reach(mask, |p| p[a] == d[a] - 1);
    let keep: Vec<bool> = from_inlet
        .iter()
        .zip(&from_outlet)
        .map(|(&i, &o)| i && o)
        .collect();
    if !keep.iter().any(|&k| k) {
        return Err(VoxelMeshError::NotPercolating { axis });
    }
    Ok(keep)
}

fn any_on_face(mask: &PoreMask, a: usize, at: usize) -> bool {
    (0..mask.pore.len()).any(|n| mask.pore[n] && unlinear(mask.dims, n)[a] == at)
}

/// Pore voxels reachable from the pore voxels where `seed` holds.
fn reach(mask: &PoreMask, seed: impl Fn([usize; 3]) -> bool) -> Vec<bool> {
    let d = mask.dims;
    let mut seen = vec![false; volume(d)];
    let mut queue = VecDeque::new();
    for (n, &pore) in mask.pore.iter().enumerate() {
        if pore && seed(unlinear(d, n)) {
            seen[n] = true;
            queue.push_back(n);
        }
    }
    while let Some(n) = queue.pop_front() {
        let p = unlinear(d, n);
        for ax in 0..3 {
            for up in [false, true] {
                let mut q = p;
                if up {
                    if p[ax] + 1 >= d[ax] {
                        continue;
                    }
                    q[ax] += 1;
                } else {
                    if p[ax] == 0 {
                        continue;
                    }
                    q[ax] -= 1;
                }
                let m = linear(d, q[0], q[1], q[2]);
                if mask.pore[m] && !seen[m] {
                    seen[m] = true;
                    queue.push_back(m);
                }
            }
        }
    }
    seen
}

/// The kept cells in the order of the subset mesh: increasing linear voxel index.
pub fn cell_order(keep: &[bool]) -> Vec<usize> {
    keep.iter()
        .enumerate()
        .filter_map(|(n, &k)| k.then_some(n))
        .collect()
}

/// Box faces as blockMesh vertex quads (outward normals), for vertices numbered
/// 0 (0 0 0), 1 (X 0 0), 2 (X Y 0), 3 (0 Y 0), 4..7 the same at z = Z.
fn box_face(axis: usize, max: bool) -> &'static str {
    match (axis, max) {
        (0, false) => "(0 4 7 3)",
        (0, true) => "(1 2 6 5)",
        (1, false) => "(0 1 5 4)",
        (1, true) => "(3 7 6 2)",
        (2, false) => "(0 3 2 1)",
        _ => "(4 5 6 7)",
    }
}

/// `system/blockMeshDict` for the image box, in cell units scaled by the cell size. `mask` is
/// the grid of the mesh: the image itself (`refine` 1) or the image with every voxel split into
/// `refine`³ voxels ([`crate::image::resample::upsample_mask`]); `refine` only words the
/// comments.
pub fn block_mesh_dict(mask: &PoreMask, axis: Axis, sides: SideCondition, refine: usize) -> String {
    let [nx, ny, nz] = mask.dims;
    let r = refine.max(1);
    let a = axis.index();
    let vertices = format!(
        "vertices\n(\n    (0 0 0)\n    ({nx} 0 0)\n    ({nx} {ny} 0)\n    (0 {ny} 0)\n    (0 0 {nz})\n    ({nx} 0 {nz})\n    ({nx} {ny} {nz})\n    (0 {ny} {nz})\n);"
    );
    let per_voxel = if r > 1 {
        format!("{r} x {r} x {r} cells per image voxel")
    } else {
        "one cell per voxel".to_string()
    };
    let blocks = format!(
        "blocks\n(\n    // {per_voxel}\n    hex (0 1 2 3 4 5 6 7) ({nx} {ny} {nz}) simpleGrading (1 1 1)\n);"
    );
    let side_faces: Vec<&str> = (0..3)
        .filter(|&ax| ax != a)
        .flat_map(|ax| [box_face(ax, false), box_face(ax, true)])
        .collect();
    let mut boundary = String::from("boundary\n(\n");
    let patch = |name: &str, ty: &str, faces: &str, comment: &str| {
        format!(
            "    {name} // {comment}\n    {{\n        type {ty};\n        faces ({faces});\n    }}\n"
        )
    };
    boundary.push_str(&patch(
        "inlet",
        "patch",
        box_face(a, false),
        &format!("{axis} = 0 face of the image"),
    ));
    boundary.push_str(&patch(
        "outlet",
        "patch",
        box_face(a, true),
        &format!("{axis} = max face of the image"),
    ));
    boundary.push_str(&patch(
        "sides",
        sides.patch_type(),
        &side_faces.join(" "),
        "the four faces parallel to the flow",
    ));
    boundary.push_str(&patch(
        "grains",
        "wall",
        "",
        "empty here; subsetMesh puts the pore/grain faces in it",
    ));
    boundary.push_str(");");

    let body = if r > 1 {
        Dict::new()
            .comment(&format!(
                "Box of the {} x {} x {} voxel image with every voxel split into {r} x {r} x {r} cells\n\
                 (flow.refine: {r}): {nx} x {ny} x {nz} cells, in cell units; flow along {axis}.",
                nx / r,
                ny / r,
                nz / r
            ))
            .comment(
                "Why split: the grain walls are the voxels' faces, a staircase wherever a throat\n\
                 turns. With one cell per voxel a throat one or two voxels wide has one or two\n\
                 cells across, too few for the wall shear: k is then off from the voxel\n\
                 geometry's own value by several per cent (and native and OpenFOAM differ, as\n\
                 they discretise the steps differently). Splitting keeps the same walls and\n\
                 shrinks that error with the cell size.",
            )
            .set_c(
                "convertToMeters",
                dict::num(mask.voxel_size),
                &format!("cell edge length, m: the image's voxel size / {r}"),
            )
    } else {
        Dict::new()
            .comment(&format!(
                "Box of the {nx} x {ny} x {nz} voxel image, in voxel units; flow along {axis}."
            ))
            .set_c(
                "convertToMeters",
                dict::num(mask.voxel_size),
                "voxel edge length, m (from the image)",
            )
    };
    let body = body
        .blank()
        .raw(vertices)
        .blank()
        .raw(blocks)
        .blank()
        .raw("edges ();")
        .blank()
        .raw(boundary)
        .blank()
        .raw("mergePatchPairs ();");
    dict::file("dictionary", Some("system"), "blockMeshDict", &body)
}

/// The cellSet `fluid` listing the kept cells (blockMesh cell labels = linear voxel indices of
/// the `dims` grid: the image, or the image split `refine`³).
pub fn fluid_cell_set(cells: &[usize], dims: Dims, refine: usize) -> String {
    let mut s = dict::header("cellSet", Some("constant/polyMesh/sets"), "fluid");
    let grid = if refine > 1 {
        format!("mesh (the image with each voxel split into {refine} x {refine} x {refine} cells)")
    } else {
        "image".to_string()
    };
    let _ = writeln!(
        s,
        "\n// Fluid cells of the {} x {} x {} {grid} that carry flow: cell label i + Nx*j + Nx*Ny*k.",
        dims[0], dims[1], dims[2]
    );
    let _ = writeln!(s, "{}\n(", cells.len());
    for c in cells {
        let _ = writeln!(s, "{c}");
    }
    s.push_str(")\n\n");
    s.push_str(dict::FOOTER);
    s.push('\n');
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mask(dims: Dims, pore: impl Fn(usize, usize, usize) -> bool) -> PoreMask {
        let mut v = vec![false; volume(dims)];
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    v[linear(dims, i, j, k)] = pore(i, j, k);
                }
            }
        }
        PoreMask::new(dims, 1e-6, v)
    }

    #[test]
    fn isolated_pores_are_dropped() {
        // A channel at j = 1 plus an isolated pore at (2, 3, 0).
        let m = mask([5, 5, 1], |i, j, _| j == 1 || (i == 2 && j == 3));
        let keep = flowing_voxels(&m, Axis::X).unwrap();
        assert_eq!(keep.iter().filter(|&&k| k).count(), 5);
        assert!(!keep[linear(m.dims, 2, 3, 0)]);
        assert_eq!(cell_order(&keep), vec![5, 6, 7, 8, 9]);
        let dead_end = mask([5, 5, 1], |i, j, _| j == 1 && i < 4);
        assert_eq!(
            flowing_voxels(&dead_end, Axis::X),
            Err(VoxelMeshError::NoOutlet { axis: Axis::X })
        );
    }

    #[test]
    fn block_mesh_dict_names_the_patches() {
        let m = mask([4, 3, 2], |_, _, _| true);
        let d = block_mesh_dict(&m, Axis::Y, SideCondition::Symmetry, 1);
        assert!(d.contains("hex (0 1 2 3 4 5 6 7) (4 3 2)"));
        assert!(d.contains("convertToMeters 1e-06;"));
        assert!(d.contains("inlet // y = 0"));
        assert!(d.contains("faces ((0 1 5 4));"));
        assert!(d.contains("type symmetry;"));
        let set = fluid_cell_set(&[0, 3, 7], m.dims, 1);
        assert!(set.contains("class       cellSet;"));
        assert!(set.contains("\n3\n(\n0\n3\n7\n)\n"));
    }
}
