//! `poretrap plan`: the physics a scene needs, each choice with the number behind it.

use super::plan::FlowSurface;
use super::plan::Plan;
use crate::geom::Axis;
use crate::image::pore_size::{pore_size_distribution, PoreSizeOptions};
use crate::image::pore_space::{PoreAnalysis, PoreSpace, PoreSpaceSummary};
use crate::image::smooth::SURFACE_SMOOTHING_VOXELS;
use crate::native::dem::{scene_numbers, Choice, SceneInputs, SceneNumbers};
use crate::native::stokes::WallClosure;
use anyhow::{Context, Result};
use serde::Serialize;

/// What `plan` prints (and `--json` serialises).
#[derive(Debug, Serialize)]
pub struct ScenePlan {
    pub name: String,
    pub porosity: f64,
    pub connected_porosity: f64,
    /// Mean local thickness of the pore space (pore length scale ℓ), m.
    pub mean_pore_diameter_m: f64,
    /// Percolation diameter along the flow axis of the flow's pore surface (`flow.surface`),
    /// taken on its staircase `percolation_refine` times finer than the image: the straining
    /// threshold the particles' walls (the same surface) give, m. `inspect` reports the same.
    pub percolation_diameter_m: f64,
    pub percolation_refine: usize,
    /// Particle scenes: the walls the DEM gives the particles and their straining threshold.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub particle_walls: Option<ParticleWalls>,
    /// Interstitial velocity u/φ of the injection, m/s.
    /// Interstitial velocity u/φ of the injection, m/s (particle scenes).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pore_velocity_m_s: Option<f64>,
    /// How many flow cells the narrowest percolating throat gets, per flow axis.
    pub throat_resolution: Vec<ThroatResolution>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub numbers: Option<SceneNumbers>,
    pub choices: Vec<Choice>,
}

/// The particles' walls (`native::dem::walls`) as `plan` sees them.
#[derive(Debug, Serialize)]
pub struct ParticleWalls {
    /// Wall grid refinement (particles.wall_refine, or the rule for the smallest particle).
    pub refine: usize,
    /// Percolation diameter of the pore space the walls bound, m: the straining threshold
    /// d/d_perc is taken against.
    pub percolation_diameter_m: f64,
}

/// The flow grid's resolution of the narrowest throat along one axis.
#[derive(Debug, Serialize)]
pub struct ThroatResolution {
    pub axis: Axis,
    /// Percolation diameter of the flow's surface along the axis, m (None: the axis does not
    /// percolate).
    pub percolation_diameter_m: Option<f64>,
    /// Particle scenes: the largest particle diameter over it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub d_over_d_perc: Option<f64>,
    /// Flow cells across it: the percolation diameter over the voxel size / flow.refine.
    pub throat_cells: Option<f64>,
    /// What that resolution means for k with the run's wall closure.
    pub note: String,
}

/// The flow resolution of the throats, before any solve.
fn throat_resolution(plan: &Plan, summary: &PoreSpaceSummary) -> Vec<ThroatResolution> {
    let d_max = plan.particles.as_ref().map(|p| p.dem.diameter.range().1);
    let cell = summary.voxel_size_m / plan.flow.refine as f64;
    plan.flow
        .axes
        .iter()
        .map(|&axis| {
            let d = *summary.percolation_diameter_m.get(axis);
            let n = d.map(|d| d / cell);
            let note = match (n, plan.flow.wall_closure) {
                (None, _) => "does not percolate".to_string(),
                (Some(n), WallClosure::LocalDuct)
                    if plan.flow.surface == FlowSurface::Smoothed =>
                {
                    format!(
                        "smoothed surface (sigma {SURFACE_SMOOTHING_VOXELS} voxel), walls inside the voxels, plane-gap coefficients: {n:.1}-cell throats within a few per cent of the same surface refined (Berea 40^3, throat 5.7 cells: +2.7 % against refine 4); run reports its own estimate"
                    )
                }
                (Some(n), WallClosure::LocalDuct) => format!(
                    "local-duct wall closure: a straight throat is exact at any width; steps and turns of {n:.1}-cell throats leave a few per cent (Berea 40^3, throat 5.7 cells: +3 %); run reports its own estimate"
                ),
                (Some(n), WallClosure::Linear) => format!(
                    "linear wall closure: a square duct {n:.1} cells across is about {:+.0} % too conductive (+78 % at 2, +22 % at 4, +10 % at 6); consider flow.wall_closure: local_duct",
                    100.0 * 3.1 / (n * n).max(1.0)
                ),
            };
            ThroatResolution {
                axis,
                percolation_diameter_m: d,
                d_over_d_perc: d.zip(d_max).map(|(d, dp)| dp / d),
                throat_cells: n,
                note,
            }
        })
        .collect()
}

/// Work out the scene numbers of a plan: the flow's throat resolution, and for a plan with
/// particles the physics choices.
pub fn scene_plan(plan: &Plan) -> Result<ScenePlan> {
    let loaded = super::load::load_pore_mask(&plan.image)?;
    super::scene_bounds::check_scene(plan, &loaded.mask)
        .map_err(|m| anyhow::anyhow!("{}: {m}", plan.source.display()))?;
    let axis = plan.flow.axes[0];
    let space = PoreSpace::analyse(&loaded.mask, axis)
        .with_context(|| format!("{}: flow.axis", plan.source.display()))?;
    // the straining threshold on the flow's surface (what `inspect` and the run report)
    let surface = PoreAnalysis::new(&loaded.mask, plan.flow.surface.pore_surface())
        .with_context(|| format!("{}: image", plan.source.display()))?;
    let percolation_refine = surface.surface().1;
    let summary = surface.summary(axis);
    drop(surface);
    let throats = throat_resolution(plan, &summary);
    let psd = pore_size_distribution(&space.fluid, PoreSizeOptions::default())?;
    let Some(particles) = &plan.particles else {
        return Ok(ScenePlan {
            name: plan.name.clone(),
            porosity: summary.porosity,
            connected_porosity: summary.connected_porosity,
            mean_pore_diameter_m: psd.mean_diameter_m,
            percolation_diameter_m: summary
                .percolation_diameter_m
                .get(axis)
                .context("percolation diameter along the flow axis")?,
            percolation_refine,
            particle_walls: None,
            pore_velocity_m_s: None,
            throat_resolution: throats,
            numbers: None,
            choices: Vec::new(),
        });
    };

    let surface_percolation = summary
        .percolation_diameter_m
        .get(axis)
        .context("percolation diameter along the flow axis")?;
    // The walls the particles will meet: the same surface, on their own grid (the same one
    // unless particles.wall_refine says otherwise); their threshold is reported beside it.
    let wall_refine = super::particle_stage::wall_refine_of(&space.fluid, particles);
    // the analysis's own number when the walls are on its grid (the default)
    let percolation = if wall_refine == percolation_refine {
        Some(surface_percolation)
    } else {
        super::particle_stage::wall_percolation_diameter(
            &space.fluid,
            wall_refine,
            plan.flow.surface.pore_surface(),
            axis,
        )?
    }
    .with_context(|| {
        format!(
            "{}: the particles' walls ({wall_refine}x finer than the image) do not percolate along {axis}",
            plan.source.display()
        )
    })?;
    let pore_velocity = particles.darcy_velocity / summary.connected_porosity;
    let inputs = SceneInputs {
        voxel_size: loaded.mask.voxel_size,
        pore_velocity,
        pore_length: psd.mean_diameter_m,
        percolation_diameter: surface_percolation,
        concentration: particles.concentration,
    };
    let numbers = scene_numbers(&particles.dem, &inputs);
    let near_wall = super::particle_stage::near_wall_choice(&space.fluid, axis, particles)?;
    let mut choices = numbers.choices();
    choices.push(Choice {
        name: "near-wall fraction",
        value: near_wall.near_wall_fraction.unwrap_or(0.0),
        decision: near_wall.decision,
    });
    Ok(ScenePlan {
        name: plan.name.clone(),
        porosity: summary.porosity,
        connected_porosity: summary.connected_porosity,
        mean_pore_diameter_m: psd.mean_diameter_m,
        percolation_diameter_m: surface_percolation,
        percolation_refine,
        particle_walls: Some(ParticleWalls {
            refine: wall_refine,
            percolation_diameter_m: percolation,
        }),
        pore_velocity_m_s: Some(pore_velocity),
        throat_resolution: throats,
        choices,
        numbers: Some(numbers),
    })
}

/// Terminal rendering.
pub fn render(p: &ScenePlan) -> String {
    let mut s = format!(
        "scene '{}': porosity {:.4} (connected {:.4}), mean pore diameter {:.2} um, percolation diameter {:.2} um (the flow's pore surface, {}x finer than the image: the straining threshold)",
        p.name,
        p.porosity,
        p.connected_porosity,
        p.mean_pore_diameter_m * 1e6,
        p.percolation_diameter_m * 1e6,
        p.percolation_refine,
    );
    if let Some(v) = p.pore_velocity_m_s {
        s.push_str(&format!(", pore velocity {v:.4e} m/s"));
    }
    s.push('\n');
    if let Some(w) = &p.particle_walls {
        s.push_str(&format!(
            "  particles' walls: the same surface {}x finer than the image; their percolation diameter {:.2} um\n",
            w.refine,
            w.percolation_diameter_m * 1e6
        ));
    }
    for t in &p.throat_resolution {
        match (t.percolation_diameter_m, t.throat_cells) {
            (Some(d), Some(n)) => s.push_str(&format!(
                "  throat along {}: percolation diameter {:.2} um = {:.1} flow cells{}; {}\n",
                t.axis,
                d * 1e6,
                n,
                t.d_over_d_perc
                    .map(|r| format!(", largest particle d/d_perc {r:.3}"))
                    .unwrap_or_default(),
                t.note
            )),
            _ => s.push_str(&format!("  throat along {}: {}\n", t.axis, t.note)),
        }
    }
    for c in &p.choices {
        s.push_str(&format!(
            "  {:<28} {:>12.4e}  {}\n",
            c.name, c.value, c.decision
        ));
    }
    s
}
