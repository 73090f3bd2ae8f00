//! The LIGGGHTS case folder: `in.liggghts` (rendered from `templates/liggghts/`), the wall STL,
//! `in.byhand` and `Allrun` for a rerun by hand. Values are written with comments saying where
//! they came from.

use super::stl::{surface_walls, voxel_walls, WallReport};
use crate::foam::template::{render, TemplateError, Vars};
use crate::image::voxel::PoreMask;
use crate::native::dem::{contact_step, DemParams};
use std::path::{Path, PathBuf};

pub const DECK: &str = include_str!("../../templates/liggghts/in.liggghts");
pub const BYHAND: &str = include_str!("../../templates/liggghts/in.byhand");
pub const ALLRUN: &str = include_str!("../../templates/liggghts/Allrun");

/// LIGGGHTS 3.8.0 refuses a mesh whose nodes span less than 1e-4 (in the unit system, here m)
/// as a likely units mistake ("Mesh error - root causes: (a) mesh empty or (b) dimensions too
/// small"); smaller samples get one extra triangle far upstream (see [`write_deck`]).
pub const MIN_MESH_SPAN: f64 = 1.2e-4;

/// Name of the wall mesh inside the case folder.
pub const WALLS_STL: &str = "walls.stl";

/// The wall mesh LIGGGHTS is given (manifest `particles.liggghts_walls`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum WallMesh {
    /// The native DEM's wall (φ = 0 by marching cubes), decimated to within
    /// [`WALL_TOLERANCE`] voxels of it.
    Surface,
    /// The voxel staircase.
    Voxel,
}

/// Largest |φ| on the decimated surface wall, voxels. Measured on the 3 × 16³ sphere array
/// (BENCHMARKS.md): the zero set of φ carries the voxel staircase as bumps of 0.3–0.5 voxel, and
/// below 0.5 the decimation keeps them (0.3: 16,432 triangles; 0.4: 10,757; 0.5: 5,398, against
/// 31,436 for the merged voxel staircase). A particle of radius 2 voxels touching the native wall
/// is then 0.13 voxel from this mesh on average, rms 0.18 (voxel staircase: −0.25, rms 0.29); LIGGGHTS'
/// cost per step is proportional to the triangles (FixWallGran::post_force_mesh visits every
/// triangle's contact list every step).
pub const WALL_TOLERANCE: f64 = 0.5;

/// What the deck is built from.
#[derive(Clone, Debug)]
pub struct DeckSpec {
    pub name: String,
    pub params: DemParams,
    /// Faces of the box that are walls, per axis (inlet/outlet axis open).
    pub closed: [bool; 3],
    /// Whether the solid voxels of the mask are walls (false: a box of fluid only).
    pub grain_walls: bool,
    /// Which wall mesh.
    pub wall_mesh: WallMesh,
    /// Fastest fluid speed the particles meet, m/s (for the impact speed of the time step).
    pub max_fluid_speed: f64,
    /// Steps between thermo lines.
    pub thermo_every: u64,
    /// Steps between snapshots of the by-hand run.
    pub dump_every: u64,
}

/// What was written.
#[derive(Clone, Debug)]
pub struct Deck {
    pub dir: PathBuf,
    /// DEM time step, s.
    pub dt: f64,
    /// Box margin beyond the image on every face, m.
    pub margin: f64,
    /// The wall mesh and its deviation from the native wall (None: no grain walls).
    pub walls: Option<WallReport>,
}

#[derive(Debug, thiserror::Error)]
pub enum DeckError {
    #[error(transparent)]
    Template(#[from] TemplateError),
    #[error("writing {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("the pore space has no wall faces to mesh (all pore and no closed box faces); set grain walls off for a box of fluid")]
    NoWalls,
}

fn e(x: f64) -> String {
    format!("{x:e}")
}

/// Speed of the contact-time rule: twice the fastest fluid speed plus settling, at least the
/// DEM's reference impact speed (as `Dem::macro_step` does with its fastest particle).
pub fn impact_speed(p: &DemParams, max_fluid_speed: f64) -> f64 {
    let (_, dmax) = p.diameter.range();
    let vt = crate::native::dem::settling_velocity(
        p.density,
        p.fluid_density,
        p.gravity,
        dmax,
        p.fluid_viscosity,
    );
    let vt = (vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2]).sqrt();
    (2.0 * (max_fluid_speed + vt)).max(p.impact_speed)
}

fn write(path: &Path, text: &str) -> Result<(), DeckError> {
    let tmp = path.with_extension("tmp~");
    std::fs::write(&tmp, text)
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(|source| DeckError::Io {
            path: path.display().to_string(),
            source,
        })
}

/// Writes the case folder `dir` for the pore space `mask`.
pub fn write_deck(dir: &Path, mask: &PoreMask, spec: &DeckSpec) -> Result<Deck, DeckError> {
    std::fs::create_dir_all(dir).map_err(|source| DeckError::Io {
        path: dir.display().to_string(),
        source,
    })?;
    let p = &spec.params;
    let (dmin, dmax) = p.diameter.range();
    let h = mask.voxel_size;
    let ext: [f64; 3] = std::array::from_fn(|k| mask.dims[k] as f64 * h);
    let impact = impact_speed(p, spec.max_fluid_speed);
    let dt = contact_step(p, 0.5 * dmin, impact);
    let margin = 2.0 * dmax + 2.0 * h;
    let ext_max = ext.iter().copied().fold(0.0, f64::max);
    // A sample smaller than LIGGGHTS' minimum mesh span gets its box extended below the origin
    // and a one-voxel triangle in that corner, far from every particle.
    let pad = if spec.grain_walls && ext_max < MIN_MESH_SPAN {
        Some(-(MIN_MESH_SPAN - ext_max + 2.0 * h).max(margin))
    } else {
        None
    };
    let lo = pad.unwrap_or(-margin);
    let mut v = Vars::new();
    v.set("version", env!("CARGO_PKG_VERSION"))
        .set("name", spec.name.clone())
        .set(
            "extent",
            format!("{} x {} x {}", e(ext[0]), e(ext[1]), e(ext[2])),
        )
        .set(
            "dims",
            format!("{} x {} x {}", mask.dims[0], mask.dims[1], mask.dims[2]),
        )
        .set("voxel", e(h))
        .set("margin", e(margin))
        .set("xlo", e(lo))
        .set("xhi", e(ext[0] + margin))
        .set("ylo", e(lo))
        .set("yhi", e(ext[1] + margin))
        .set("zlo", e(lo))
        .set("zhi", e(ext[2] + margin))
        .set("dmax", e(dmax))
        .set("dmin", e(dmin))
        .set("skin", e(0.5 * dmax))
        .set("youngs", e(p.youngs_modulus))
        .set("poisson", p.poisson.to_string())
        .set("restitution", p.restitution.to_string())
        .set("friction", p.friction.to_string())
        .set("dt_fraction", p.contact_step_fraction.to_string())
        .set("impact", e(impact))
        .set("dt", e(dt))
        .set("rho_p", p.density.to_string())
        .set("rho_f", p.fluid_density.to_string())
        .set("mu", e(p.fluid_viscosity))
        .set("thermo_every", spec.thermo_every.to_string());
    let g = p.gravity;
    let gn = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    let g_eff = gn * (1.0 - p.fluid_density / p.density);
    v.set("g_eff", e(g_eff));
    if gn > 0.0 {
        let dir = format!("{} {} {}", g[0] / gn, g[1] / gn, g[2] / gn);
        v.set("g_dir", dir.clone());
        v.set(
            "gravity",
            format!(
                "fix             gravi all gravity {} vector {dir}",
                e(g_eff)
            ),
        );
    } else {
        v.set("g_dir", "none");
        v.set("gravity", "# (gravity off in the manifest: no gravity fix)");
    }
    let mut walls = None;
    if spec.grain_walls {
        let radius = 0.5 * dmin / h;
        let (mut stl, counts) = match spec.wall_mesh {
            WallMesh::Surface => {
                let range = (radius, 0.5 * dmax / h);
                surface_walls(mask, spec.closed, WALL_TOLERANCE, range, "pore_walls")
            }
            WallMesh::Voxel => voxel_walls(mask, spec.closed, radius, "pore_walls"),
        };
        if counts.triangles == 0 {
            return Err(DeckError::NoWalls);
        }
        let mut pad_note = String::new();
        if let Some(lo) = pad {
            let c = lo / h + 1.0;
            let end = stl.rfind("endsolid").expect("written above");
            stl.insert_str(
                end,
                &format!(
                    "facet normal 0 0 1\n outer loop\n  vertex {c} {c} {c}\n  vertex {} {c} {c}\n  vertex {c} {} {c}\n endloop\nendfacet\n",
                    c + 1.0,
                    c + 1.0
                ),
            );
            pad_note = format!(
                "\n# The sample is smaller than the 1e-4 m LIGGGHTS requires a mesh to span, so the box\n# reaches down to {} m on every axis and the STL's last triangle sits in that corner,\n# far from every particle (they are deleted once they leave the sample).",
                e(lo)
            );
        }
        write(&dir.join(WALLS_STL), &stl)?;
        let what = match spec.wall_mesh {
            WallMesh::Surface => format!(
                "the native DEM's wall (zero level set of its signed distance, marching\n# cubes, {} triangles) decimated to {} triangles within {} voxel of it; measured: |phi| on\n# the mesh {:.3} voxel at most ({:.3} rms), smallest angle {:.1} deg; a particle of radius\n# {:.2} voxels touching the native wall is {:+.3} voxel from this mesh on average ({:.3} at most)",
                counts.triangles_undecimated.unwrap_or(0),
                counts.triangles,
                WALL_TOLERANCE,
                counts.wall_deviation.max_abs,
                counts.wall_deviation.rms,
                counts.min_angle_deg,
                counts.contact_radius,
                counts.contact_deviation.mean,
                counts.contact_deviation.max_abs
            ),
            WallMesh::Voxel => format!(
                "the voxel boundary of the pore space ({} triangles)",
                counts.triangles
            ),
        };
        v.set(
            "walls_note",
            format!(
                "{WALLS_STL}, {what}; in voxel units,\n# scaled by the voxel size; box faces normal to {} are walls too, inlet/outlet open.{pad_note}",
                closed_names(spec.closed)
            ),
        );
        v.set(
            "walls",
            format!(
                "fix             walls all mesh/surface file {WALLS_STL} type 1 scale {}\nfix             wall all wall/gran model hertz tangential history mesh n_meshes 1 meshes walls",
                e(h)
            ),
        );
        walls = Some(counts);
    } else {
        v.set(
            "walls_note",
            "none (a box of fluid: particles leave through any face)",
        );
        v.set("walls", "# (no walls)");
    }
    write(&dir.join("in.liggghts"), &render("in.liggghts", DECK, &v)?)?;
    let mut b = Vars::new();
    b.set("name", spec.name.clone())
        .set("dump_every", spec.dump_every.to_string());
    write(&dir.join("in.byhand"), &render("in.byhand", BYHAND, &b)?)?;
    let allrun = dir.join("Allrun");
    write(&allrun, &render("Allrun", ALLRUN, &Vars::new())?)?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::set_permissions(&allrun, std::fs::Permissions::from_mode(0o755));
    }
    Ok(Deck {
        dir: dir.to_path_buf(),
        dt,
        margin,
        walls,
    })
}

fn closed_names(closed: [bool; 3]) -> String {
    let names: Vec<&str> = ["x", "y", "z"]
        .iter()
        .zip(closed)
        .filter(|(_, c)| *c)
        .map(|(n, _)| *n)
        .collect();
    if names.is_empty() {
        "no axis".into()
    } else {
        names.join(", ")
    }
}
