//! From a parsed [`Manifest`] to a checked [`Plan`]: cross-field rules, paths, SI values.

use super::bounds;
use super::error::ManifestError;
use super::raw::*;
use super::raw_output::{FlowFieldName, OutputSection, VtkCompressionName};
use crate::geom::Axis;
use crate::image::raw::{ByteOrder, SampleType};
use crate::image::read::ReadOptions;
use crate::image::segment::Segmentation;
use crate::native::stokes::WallClosure;
use crate::pipeline::plan::{
    FlowDrive, FlowFieldKind, FlowMeshKind, FlowPlan, FlowSolverKind, FlowSurface, ImagePlan,
    OutputPlan, Plan, SideCondition, VtkCompression,
};
use std::path::{Path, PathBuf};

/// Check a manifest read from `file` and build the plan. Relative paths are taken from the
/// manifest's folder.
pub fn validate(manifest: &Manifest, file: &Path) -> Result<Plan, ManifestError> {
    let bad = |message: String| ManifestError::invalid(file, message);
    if manifest.name.trim().is_empty() {
        return Err(bad("name: expected a non-empty scene name".into()));
    }
    let base = file.parent().map(Path::to_path_buf).unwrap_or_default();
    let image = validate_image(&manifest.image, &base).map_err(bad)?;
    let mut flow = validate_flow(&manifest.flow, &base).map_err(bad)?;
    if let Some(t) = &manifest.step_time_limit {
        bounds::STEP_TIME_LIMIT.check(&t.text, t.si).map_err(bad)?;
        flow.step_time_limit = Some(std::time::Duration::from_secs_f64(t.si));
    }
    if manifest.particles.is_some() && flow.refine > 1 {
        return Err(bad(format!(
            "flow.refine: {} is for flow-only runs; with particles the flow the particles sample and the painting of retained particles use the image grid (particles.wall_refine refines the DEM walls only); remove flow.refine (a finer image, or a smaller image.downsample, refines a particle run's flow grid)",
            flow.refine
        )));
    }
    let particles = match &manifest.particles {
        Some(p) => Some(
            super::validate_particles::validate_particles(
                p,
                &manifest.coupling,
                &flow,
                manifest.seed,
            )
            .map_err(bad)?,
        ),
        None => None,
    };
    let post = super::validate_post::validate_post(&manifest.post).map_err(bad)?;
    let output = validate_output(&manifest.output).map_err(bad)?;
    let hpc =
        super::validate_hpc::validate_hpc(manifest.hpc.as_ref(), flow.processes).map_err(bad)?;
    Ok(Plan {
        hpc,
        name: manifest.name.clone(),
        seed: manifest.seed,
        source: file.to_path_buf(),
        image,
        flow,
        particles,
        post,
        output,
    })
}

fn validate_output(output: &OutputSection) -> Result<OutputPlan, String> {
    let mut flow_fields = Vec::new();
    for &f in &output.flow_fields {
        let kind = match f {
            FlowFieldName::Velocity => FlowFieldKind::Velocity,
            FlowFieldName::Pressure => FlowFieldKind::Pressure,
            FlowFieldName::Fluid => FlowFieldKind::Fluid,
        };
        if flow_fields.contains(&kind) {
            return Err(format!(
                "output.flow_fields: {} is listed twice",
                serde_yaml::to_string(&f).unwrap_or_default().trim()
            ));
        }
        flow_fields.push(kind);
    }
    Ok(OutputPlan {
        flow_fields,
        vtk_compression: match output.vtk_compression {
            VtkCompressionName::Zlib => VtkCompression::Zlib,
            VtkCompressionName::None => VtkCompression::None,
        },
    })
}

fn resolve(base: &Path, path: &str) -> PathBuf {
    let p = Path::new(path);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

fn is_raw_name(path: &str) -> bool {
    let lower = path.to_ascii_lowercase();
    [".raw", ".raw.gz", ".bin", ".bin.gz"]
        .iter()
        .any(|ext| lower.ends_with(ext))
}

fn validate_image(image: &ImageSection, base: &Path) -> Result<ImagePlan, String> {
    if image.path.trim().is_empty() {
        return Err("image.path: expected the image file name".into());
    }
    if is_raw_name(&image.path) && image.dims.is_none() {
        return Err(format!(
            "image.dims: required for the raw image '{}' (voxels along x y z, x fastest, e.g. [200, 200, 200])",
            image.path
        ));
    }
    if let Some(dims) = image.dims {
        if dims.contains(&0) {
            return Err(format!(
                "image.dims: expected three positive voxel counts, got {dims:?}"
            ));
        }
    }
    if let Some(v) = &image.voxel_size {
        if v.si <= 0.0 {
            return Err(format!(
                "image.voxel_size: expected a positive length, got '{}'",
                v.text
            ));
        }
        bounds::VOXEL_SIZE.check(&v.text, v.si)?;
    }
    let segmentation = match (&image.pore_label, &image.threshold) {
        (Some(_), Some(_)) => return Err(
            "image: set either pore_label (segmented images) or threshold (grey images), not both"
                .into(),
        ),
        (Some(label), None) => Segmentation::Label(*label),
        (None, None) => Segmentation::Label(0.0),
        (None, Some(t)) => {
            let pore_below = image.pore_phase == PorePhase::Dark;
            match t {
                Threshold::Value(value) => Segmentation::Threshold {
                    value: *value,
                    pore_below,
                },
                Threshold::Method(ThresholdMethod::Otsu) => Segmentation::Otsu { pore_below },
            }
        }
    };
    let crop = match &image.crop {
        None => None,
        Some(c) => {
            if c.size.contains(&0) {
                return Err(format!(
                    "image.crop.size: expected three positive voxel counts, got {:?}",
                    c.size
                ));
            }
            if let Some(dims) = image.dims {
                for a in 0..3 {
                    if c.origin[a] + c.size[a] > dims[a] {
                        return Err(format!(
                            "image.crop: the box from {:?} of size {:?} leaves the image of dims {:?} along {}",
                            c.origin,
                            c.size,
                            dims,
                            Axis::from_index(a)
                        ));
                    }
                }
            }
            Some((c.origin, c.size))
        }
    };
    if image.downsample == 0 {
        return Err("image.downsample: expected a positive integer factor, got 0".into());
    }
    let read = ReadOptions {
        dims: image.dims,
        sample: Some(match image.sample_type {
            SampleTypeName::U8 => SampleType::U8,
            SampleTypeName::U16 => SampleType::U16,
            SampleTypeName::F32 => SampleType::F32,
        }),
        byte_order: match image.byte_order {
            ByteOrderName::Little => ByteOrder::Little,
            ByteOrderName::Big => ByteOrder::Big,
        },
        header_bytes: image.header_bytes,
        voxel_size: image.voxel_size.as_ref().map(|v| v.si),
    };
    Ok(ImagePlan {
        path: resolve(base, &image.path),
        read,
        segmentation,
        crop,
        downsample: image.downsample,
    })
}

fn validate_flow(flow: &FlowSection, base: &Path) -> Result<FlowPlan, String> {
    let axes = match flow.axis {
        AxisChoice::X => vec![Axis::X],
        AxisChoice::Y => vec![Axis::Y],
        AxisChoice::Z => vec![Axis::Z],
        AxisChoice::All => Axis::ALL.to_vec(),
    };
    let viscosity = flow.fluid.viscosity.si;
    if viscosity <= 0.0 {
        return Err(format!(
            "flow.fluid.viscosity: expected a positive viscosity, got '{}'",
            flow.fluid.viscosity.text
        ));
    }
    bounds::VISCOSITY.check(&flow.fluid.viscosity.text, viscosity)?;
    if flow.fluid.density.si <= 0.0 {
        return Err(format!(
            "flow.fluid.density: expected a positive density, got '{}'",
            flow.fluid.density.text
        ));
    }
    bounds::FLUID_DENSITY.check(&flow.fluid.density.text, flow.fluid.density.si)?;
    let drive = match &flow.body_force {
        Some(g) => {
            if g.si <= 0.0 {
                return Err(format!(
                    "flow.body_force: expected a positive pressure gradient, got '{}'",
                    g.text
                ));
            }
            bounds::BODY_FORCE.check(&g.text, g.si)?;
            FlowDrive::BodyForce(g.si)
        }
        None => {
            if flow.pressure_drop.si <= 0.0 {
                return Err(format!(
                    "flow.pressure_drop: expected a positive pressure, got '{}'",
                    flow.pressure_drop.text
                ));
            }
            bounds::PRESSURE_DROP.check(&flow.pressure_drop.text, flow.pressure_drop.si)?;
            FlowDrive::PressureDrop(flow.pressure_drop.si)
        }
    };
    if !(flow.tolerance > 0.0 && flow.tolerance < 1.0) {
        return Err(format!(
            "flow.tolerance: expected a relative tolerance between 0 and 1 such as 1e-6, got {}",
            flow.tolerance
        ));
    }
    if flow.max_iterations == 0 {
        return Err("flow.max_iterations: expected a positive integer, got 0".into());
    }
    if flow.processes == 0 {
        return Err("flow.processes: expected a positive number of MPI ranks, got 0".into());
    }
    if flow.mesh == FlowMeshName::Gmsh && flow.solver != FlowSolverName::Openfoam {
        return Err("flow.mesh: gmsh meshes the pore space for OpenFOAM; set flow.solver: openfoam, or remove flow.mesh (the native solver works on the voxels)".into());
    }
    if flow.refine == 0 {
        return Err("flow.refine: expected a whole number of flow cells per voxel edge (1, 2, 3, ...), got 0".into());
    }
    if flow.refine > bounds::MAX_REFINE {
        return Err(format!(
            "flow.refine: expected at most {} flow cells per voxel edge, got {} ({}³ = {:.3e} cells a voxel)",
            bounds::MAX_REFINE,
            flow.refine,
            flow.refine,
            (flow.refine as f64).powi(3)
        ));
    }
    if flow.refine > 1 && flow.mesh == FlowMeshName::Gmsh {
        return Err(format!("flow.refine: {} splits voxels into cells of the voxel grid; flow.mesh: gmsh meshes the smoothed pore surface with its own cells; use flow.mesh: voxel, or remove flow.refine", flow.refine));
    }
    if flow.resolution_probes > 16 {
        return Err(format!("flow.resolution_probes: expected at most 16 probe sub-volumes (each costs three small solves), got {}", flow.resolution_probes));
    }
    if !(flow.resolution_tolerance.is_finite() && flow.resolution_tolerance > 0.0) {
        return Err(format!(
            "flow.resolution_tolerance: expected a positive relative error such as 0.03, got {}",
            flow.resolution_tolerance
        ));
    }
    if flow.solver == FlowSolverName::Openfoam {
        if flow.sides == SidesName::Periodic {
            return Err("flow.sides: periodic sides are not available with solver openfoam (the voxel case has wall or symmetry sides); use wall or symmetry, or solver native".into());
        }
        if flow.body_force.is_some() {
            return Err("flow.body_force: the OpenFOAM route is driven by a pressure drop; remove body_force or use solver native".into());
        }
    }
    Ok(FlowPlan {
        solver: match flow.solver {
            FlowSolverName::Native => FlowSolverKind::Native,
            FlowSolverName::Openfoam => FlowSolverKind::OpenFoam,
        },
        axes,
        drive,
        sides: match flow.sides {
            SidesName::Wall => SideCondition::Wall,
            SidesName::Symmetry => SideCondition::Symmetry,
            SidesName::Periodic => SideCondition::Periodic,
        },
        viscosity,
        density: flow.fluid.density.si,
        tolerance: flow.tolerance,
        max_iterations: flow.max_iterations,
        processes: flow.processes,
        openfoam_dir: flow.openfoam_dir.as_deref().map(|d| resolve(base, d)),
        mesh: match flow.mesh {
            FlowMeshName::Voxel => FlowMeshKind::Voxel,
            FlowMeshName::Gmsh => FlowMeshKind::Gmsh,
        },
        refine: flow.refine,
        wall_closure: match flow.wall_closure {
            WallClosureName::LocalDuct => WallClosure::LocalDuct,
            WallClosureName::Linear => WallClosure::Linear,
        },
        surface: match flow.surface {
            SurfaceName::Smoothed => FlowSurface::Smoothed,
            SurfaceName::Staircase => FlowSurface::Staircase,
        },
        step_time_limit: None,
        resolution_probes: flow.resolution_probes,
        resolution_tolerance: flow.resolution_tolerance,
    })
}
