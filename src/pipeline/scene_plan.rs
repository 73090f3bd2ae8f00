//! `poretrap plan`: the physics a scene needs, each choice with the number behind it.

use super::plan::Plan;
use crate::image::pore_size::{pore_size_distribution, PoreSizeOptions};
use crate::image::pore_space::PoreSpace;
use crate::native::dem::{scene_numbers, Choice, SceneInputs, SceneNumbers};
use anyhow::{bail, Context, Result};
use serde::Serialize;

/// What `plan` prints (and `--json` serialises).
#[derive(Debug, Serialize)]
pub struct ScenePlan {
    pub name: String,
    pub porosity: f64,
    pub connected_porosity: f64,
    /// Mean local thickness of the pore space (pore length scale ℓ), m.
    pub mean_pore_diameter_m: f64,
    pub percolation_diameter_m: f64,
    /// Interstitial velocity u/φ of the injection, m/s.
    pub pore_velocity_m_s: f64,
    pub numbers: SceneNumbers,
    pub choices: Vec<Choice>,
}

/// Work out the scene numbers of a plan with particles.
pub fn scene_plan(plan: &Plan) -> Result<ScenePlan> {
    let Some(particles) = &plan.particles else {
        bail!(
            "{}: particles: the manifest has no particles section; `plan` describes particle scenes (a flow-only run needs no choices)",
            plan.source.display()
        );
    };
    let loaded = super::load::load_pore_mask(&plan.image)?;
    let axis = plan.flow.axes[0];
    let space = PoreSpace::analyse(&loaded.mask, axis)
        .with_context(|| format!("{}: flow.axis", plan.source.display()))?;
    let summary = space.summary();
    let percolation = summary
        .percolation_diameter_m
        .get(axis)
        .context("percolation diameter along the flow axis")?;
    let psd = pore_size_distribution(&space.fluid, PoreSizeOptions::default())?;
    let pore_velocity = particles.darcy_velocity / summary.connected_porosity;
    let inputs = SceneInputs {
        voxel_size: loaded.mask.voxel_size,
        pore_velocity,
        pore_length: psd.mean_diameter_m,
        percolation_diameter: percolation,
        concentration: particles.concentration,
    };
    let numbers = scene_numbers(&particles.dem, &inputs);
    Ok(ScenePlan {
        name: plan.name.clone(),
        porosity: summary.porosity,
        connected_porosity: summary.connected_porosity,
        mean_pore_diameter_m: psd.mean_diameter_m,
        percolation_diameter_m: percolation,
        pore_velocity_m_s: pore_velocity,
        choices: numbers.choices(),
        numbers,
    })
}

/// Terminal rendering.
pub fn render(p: &ScenePlan) -> String {
    let mut s = format!(
        "scene '{}': porosity {:.4} (connected {:.4}), mean pore diameter {:.2} um, percolation diameter {:.2} um, pore velocity {:.4e} m/s\n",
        p.name,
        p.porosity,
        p.connected_porosity,
        p.mean_pore_diameter_m * 1e6,
        p.percolation_diameter_m * 1e6,
        p.pore_velocity_m_s
    );
    for c in &p.choices {
        s.push_str(&format!(
            "  {:<28} {:>12.4e}  {}\n",
            c.name, c.value, c.decision
        ));
    }
    s
}
