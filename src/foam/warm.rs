//! Warm start of a voxel case from an earlier solution on the same image grid: the previous
//! U and p (at voxel centres) are written as the nonuniform internalField of `0.orig/U` and
//! `0.orig/p` on the new case's cells. Both meshes are voxel meshes, so this is an exact copy
//! per voxel (what mapFields would do by cell centre); cells that were not fluid before start
//! from rest at zero pressure.

use std::fmt::Write as _;
use std::path::Path;

use crate::foam::case::{CaseError, FoamCase};
use crate::foam::tet_case::MeshRoute;
use crate::geom::{volume, Vec3};

fn replace_internal_field(path: &Path, field: &str) -> Result<(), CaseError> {
    let io = |source| CaseError::Io {
        path: path.to_path_buf(),
        source,
    };
    let text = std::fs::read_to_string(path).map_err(io)?;
    let mut out = String::with_capacity(text.len() + field.len());
    let mut done = false;
    for line in text.lines() {
        if !done && line.starts_with("internalField") {
            out.push_str(field);
            done = true;
        } else {
            out.push_str(line);
        }
        out.push('\n');
    }
    if !done {
        return Err(CaseError::Invalid(format!(
            "{} has no internalField line to replace",
            path.display()
        )));
    }
    std::fs::write(path, out).map_err(io)
}

/// Start `case` (voxel route) from `velocity` (m/s) and kinematic `pressure` (m²/s²) given at
/// every voxel of the same image grid.
pub fn write_warm_start(
    case: &FoamCase,
    velocity: &[Vec3],
    pressure: &[f64],
) -> Result<(), CaseError> {
    if !matches!(case.spec.mesh, MeshRoute::Voxel) {
        return Err(CaseError::Invalid(
            "a warm start needs the voxel mesh route (flow.mesh: voxel)".into(),
        ));
    }
    let n = volume(case.dims);
    if velocity.len() != n || pressure.len() != n {
        return Err(CaseError::Invalid(format!(
            "the previous solution has {} velocities and {} pressures, the image {n} voxels",
            velocity.len(),
            pressure.len()
        )));
    }
    let cells = &case.cells;
    let mut u = format!(
        "// Start: the previous solution (poretrap re-solve after deposition), per voxel.\n\
         internalField   nonuniform List<vector>\n{}\n(\n",
        cells.len()
    );
    let mut p = format!(
        "// Start: the previous solution (poretrap re-solve after deposition), per voxel.\n\
         internalField   nonuniform List<scalar>\n{}\n(\n",
        cells.len()
    );
    for &c in cells {
        let v = velocity[c];
        let _ = writeln!(u, "({:e} {:e} {:e})", v[0], v[1], v[2]);
        let _ = writeln!(p, "{:e}", pressure[c]);
    }
    u.push_str(");");
    p.push_str(");");
    replace_internal_field(&case.dir.join("0.orig/U"), &u)?;
    replace_internal_field(&case.dir.join("0.orig/p"), &p)
}
