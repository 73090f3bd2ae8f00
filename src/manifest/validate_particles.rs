//! Checks of the `particles` and `coupling` sections, and the DEM parameters built from them.

use super::bounds;
use super::quantity::Length;
use super::raw_particles::{CouplingSection, ParticlesSection, SizeClass};
use super::raw_particles::{LiggghtsWallsName, NearWallName, ParticleSolverName};
use crate::native::dem::{DemParams, NearWall, SizeDistribution};
use crate::pipeline::plan::{FlowPlan, ParticlePlan, ParticleSolverKind, WallMesh};

pub fn validate_particles(
    p: &ParticlesSection,
    c: &CouplingSection,
    flow: &FlowPlan,
    seed: u64,
) -> Result<ParticlePlan, String> {
    let diameter = match (&p.diameter, &p.size_classes) {
        (Some(d), None) => one_size(d, p.diameter_sigma_ln)?,
        (None, Some(classes)) => {
            if p.diameter_sigma_ln.is_some() {
                return Err(
                    "particles.diameter_sigma_ln: applies to `diameter`, not to `size_classes`"
                        .into(),
                );
            }
            size_table(classes)?
        }
        (Some(_), Some(_)) => {
            return Err("particles: give either `diameter` or `size_classes`, not both".into())
        }
        (None, None) => {
            return Err("particles: missing `diameter` (e.g. '10 um') or `size_classes`".into())
        }
    };
    let conc = p.concentration.si;
    if !(conc > 0.0 && conc <= 0.3) {
        return Err(format!(
            "particles.concentration: expected a volume fraction above 0 and at most 30 %, got '{}'",
            p.concentration.text
        ));
    }
    if p.density.si <= 0.0 {
        return Err(format!(
            "particles.density: expected a positive density, got '{}'",
            p.density.text
        ));
    }
    bounds::PARTICLE_DENSITY.check(&p.density.text, p.density.si)?;
    if p.youngs_modulus.si <= 0.0 {
        return Err(format!(
            "particles.youngs_modulus: expected a positive modulus, got '{}'",
            p.youngs_modulus.text
        ));
    }
    bounds::YOUNGS_MODULUS.check(&p.youngs_modulus.text, p.youngs_modulus.si)?;
    if !(p.poisson > 0.0 && p.poisson < 0.5) {
        return Err(format!(
            "particles.poisson: expected a Poisson ratio between 0 and 0.5, got {}",
            p.poisson
        ));
    }
    if !(p.restitution > 0.0 && p.restitution <= 1.0) {
        return Err(format!(
            "particles.restitution: expected a coefficient of restitution in (0, 1], got {}",
            p.restitution
        ));
    }
    if p.friction < 0.0 {
        return Err(format!(
            "particles.friction: expected a friction coefficient >= 0, got {}",
            p.friction
        ));
    }
    if !(p.contact_step_fraction > 0.0 && p.contact_step_fraction <= 1.0) {
        return Err(format!(
            "particles.contact_step_fraction: expected a fraction of the contact time above 0 and at most 1, got {}",
            p.contact_step_fraction
        ));
    }
    if let Some(r) = p.wall_refine {
        if !(1..=8).contains(&r) {
            return Err(format!(
                "particles.wall_refine: expected a refinement of the image grid from 1 to 8 for the particles' walls, got {r}"
            ));
        }
    }
    if p.near_wall == NearWallName::Faxen && p.solver == ParticleSolverName::Liggghts {
        return Err("particles.near_wall: faxen is the native DEM's wall correction of the drag; LIGGGHTS is given Stokes drag; use particles.solver: native, or near_wall: none".into());
    }
    if c.darcy_velocity.si <= 0.0 {
        return Err(format!(
            "coupling.darcy_velocity: expected a positive velocity, got '{}'",
            c.darcy_velocity.text
        ));
    }
    bounds::DARCY_VELOCITY.check(&c.darcy_velocity.text, c.darcy_velocity.si)?;
    if c.pore_volumes.is_nan() || c.pore_volumes <= 0.0 {
        return Err(format!(
            "coupling.pore_volumes: expected a positive number, got {}",
            c.pore_volumes
        ));
    }
    bounds::PORE_VOLUMES.check("", c.pore_volumes)?;
    if !(c.flow_update > 0.0 && c.flow_update < 1.0) {
        return Err(format!(
            "coupling.flow_update: expected a fraction of the pore volume between 0 and 1, got {}",
            c.flow_update
        ));
    }
    if let Some(t) = &c.interval {
        if t.si <= 0.0 {
            return Err(format!(
                "coupling.interval: expected a positive time, got '{}'",
                t.text
            ));
        }
        bounds::INTERVAL.check(&t.text, t.si)?;
    }
    if flow.axes.len() != 1 {
        return Err(
            "flow.axis: a run with particles needs one flow axis (x, y or z), not all".into(),
        );
    }
    let dem = DemParams {
        density: p.density.si,
        diameter,
        youngs_modulus: p.youngs_modulus.si,
        poisson: p.poisson,
        restitution: p.restitution,
        friction: p.friction,
        fluid_viscosity: flow.viscosity,
        fluid_density: flow.density,
        gravity: if p.gravity {
            [0.0, 0.0, -9.81]
        } else {
            [0.0; 3]
        },
        seed,
        contact_step_fraction: p.contact_step_fraction,
        ..DemParams::default()
    };
    dem.validate().map_err(|e| format!("particles: {e}"))?;
    Ok(ParticlePlan {
        solver: match p.solver {
            ParticleSolverName::Native => ParticleSolverKind::Native,
            ParticleSolverName::Liggghts => ParticleSolverKind::Liggghts,
        },
        liggghts_walls: match p.liggghts_walls {
            LiggghtsWallsName::Surface => WallMesh::Surface,
            LiggghtsWallsName::Voxel => WallMesh::Voxel,
        },
        dem,
        concentration: conc,
        darcy_velocity: c.darcy_velocity.si,
        pore_volumes: c.pore_volumes,
        interval: c.interval.as_ref().map(|t| t.si),
        flow_update: c.flow_update,
        wall_refine: p.wall_refine,
        near_wall: match (p.near_wall, p.solver) {
            (_, ParticleSolverName::Liggghts) | (NearWallName::None, _) => NearWall::None,
            (NearWallName::Faxen, _) => NearWall::Faxen,
            (NearWallName::Auto, _) => NearWall::Auto,
        },
        step_time_limit: flow.step_time_limit,
    })
}

/// One diameter, or a lognormal around it truncated at ±3σ in ln d.
fn one_size(d: &Length, sigma_ln: Option<f64>) -> Result<SizeDistribution, String> {
    if d.si <= 0.0 {
        return Err(format!(
            "particles.diameter: expected a positive length, got '{}'",
            d.text
        ));
    }
    bounds::PARTICLE_DIAMETER.check(&d.text, d.si)?;
    match sigma_ln {
        None => Ok(SizeDistribution::Constant(d.si)),
        Some(s) if s > 0.0 && s < 2.0 => Ok(SizeDistribution::LogNormal {
            median: d.si,
            sigma_ln: s,
            min: d.si * (-3.0 * s).exp(),
            max: d.si * (3.0 * s).exp(),
        }),
        Some(s) => Err(format!(
            "particles.diameter_sigma_ln: expected a standard deviation of ln d between 0 and 2, got {s}"
        )),
    }
}

/// The discrete table of `size_classes`: positive diameters, number fractions in (0, 1]
/// summing to 1 within 1e-6.
fn size_table(classes: &[SizeClass]) -> Result<SizeDistribution, String> {
    if classes.is_empty() {
        return Err("particles.size_classes: expected at least one class".into());
    }
    for (i, c) in classes.iter().enumerate() {
        if c.diameter.si <= 0.0 {
            return Err(format!(
                "particles.size_classes[{i}].diameter: expected a positive length, got '{}'",
                c.diameter.text
            ));
        }
        bounds::PARTICLE_DIAMETER.check_as(
            &format!("particles.size_classes[{i}].diameter"),
            &c.diameter.text,
            c.diameter.si,
        )?;
        if !(c.number_fraction > 0.0 && c.number_fraction <= 1.0) {
            return Err(format!(
                "particles.size_classes[{i}].number_fraction: expected a fraction in (0, 1], got {}",
                c.number_fraction
            ));
        }
    }
    let sum: f64 = classes.iter().map(|c| c.number_fraction).sum();
    if (sum - 1.0).abs() > 1e-6 {
        return Err(format!(
            "particles.size_classes: the number fractions sum to {sum}, expected 1"
        ));
    }
    Ok(SizeDistribution::Table(
        classes
            .iter()
            .map(|c| (c.diameter.si, c.number_fraction))
            .collect(),
    ))
}
