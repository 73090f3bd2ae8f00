//! The numbers behind every modelling choice of a particle scene, for the plan printer (pure).

use super::contact;
use super::drag;
use super::params::{ContactModel, DemParams};
use serde::Serialize;
use std::f64::consts::PI;

/// What the scene is, in SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneInputs {
    /// Voxel edge, m.
    pub voxel_size: f64,
    /// Mean interstitial (pore) fluid speed, m/s.
    pub pore_velocity: f64,
    /// Pore length scale ℓ (e.g. mean pore or grain diameter), m.
    pub pore_length: f64,
    /// Percolation (limiting throat) diameter of the pore space, m.
    pub percolation_diameter: f64,
    /// Injected particle volume concentration c.
    pub concentration: f64,
}

/// The numbers, each documented with its formula.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SceneNumbers {
    /// Smallest / largest particle diameter, m.
    pub d_min: f64,
    pub d_max: f64,
    /// Re_pore = ρ_f U ℓ / μ (Stokes flow when ≪ 1).
    pub re_pore: f64,
    /// Particle Reynolds number at the settling speed, ρ_f v_t d / μ.
    pub re_particle: f64,
    /// τ_p = ρ_p d² / (18 μ) of the largest particle, s.
    pub tau_p: f64,
    /// St = τ_p U / ℓ.
    pub stokes_number: f64,
    /// v_t = (ρ_p − ρ_f) g d² / (18 μ) of the largest particle, m/s.
    pub settling_velocity: f64,
    /// v_t / U: whether gravity matters against the flow.
    pub settling_over_flow: f64,
    /// d_max / voxel.
    pub d_over_voxel: f64,
    /// d_max / percolation diameter (≥ 1: straining certain).
    pub d_over_percolation_diameter: f64,
    /// c.
    pub volume_fraction: f64,
    /// Mean spacing of particles in the suspension / d, (π/(6c))^{1/3}.
    pub spacing_over_d: f64,
    /// E used (reduced), Pa, and E*, Pa.
    pub youngs_modulus: f64,
    pub effective_modulus: f64,
    /// Rayleigh time of the smallest particle, s.
    pub rayleigh_time: f64,
    /// Hertz contact time (particle pair, smallest d, impact at 2U) — or the linear one, s.
    pub hertz_time: f64,
    /// Contact step δt, s.
    pub contact_step: f64,
    /// Macro step H = macro_cfl · min(voxel, a_min) / max(U, v_t), capped at `max_macro_step`
    /// and `max_substeps` · δt, s.
    pub macro_step: f64,
    /// H / δt: speed-up of one free particle against a global contact step.
    pub steps_saved_per_free_particle: f64,
    /// τ_p / δt (≪ 1: exact drag integration is what keeps the contact step stable).
    pub tau_p_over_contact_step: f64,
}

/// A modelling choice as shown by `poretrap plan`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Choice {
    pub name: &'static str,
    pub value: f64,
    pub decision: String,
}

/// Computes the scene numbers (pure).
pub fn scene_numbers(p: &DemParams, s: &SceneInputs) -> SceneNumbers {
    let (dmin, dmax) = p.diameter.range();
    let mu = p.fluid_viscosity;
    let u = s.pore_velocity.abs();
    let g = (p.gravity[0].powi(2) + p.gravity[1].powi(2) + p.gravity[2].powi(2)).sqrt();
    let tau = drag::response_time(p.density, dmax, mu);
    let vt = (p.density - p.fluid_density).abs() * g * dmax * dmax / (18.0 * mu);
    let amin = 0.5 * dmin;
    let m = p.density * 4.0 / 3.0 * PI * amin.powi(3);
    let impact = (2.0 * u).max(p.impact_speed);
    let tr = contact::rayleigh_time(amin, p.density, p.youngs_modulus, p.poisson);
    let th = match p.contact {
        ContactModel::HertzMindlin => {
            contact::hertz_time(0.5 * m, 0.5 * amin, p.effective_modulus(), impact)
        }
        ContactModel::Linear { kn, .. } => contact::linear_time(0.5 * m, kn),
    };
    let dt = contact::contact_step(p, amin, impact);
    let vref = u.max(vt);
    let hmac = if vref > 0.0 {
        (p.macro_cfl * s.voxel_size.min(amin) / vref).min(p.max_macro_step)
    } else {
        p.max_macro_step
    }
    .min(p.max_substeps * dt);
    SceneNumbers {
        d_min: dmin,
        d_max: dmax,
        re_pore: p.fluid_density * u * s.pore_length / mu,
        re_particle: p.fluid_density * vt * dmax / mu,
        tau_p: tau,
        stokes_number: tau * u / s.pore_length,
        settling_velocity: vt,
        settling_over_flow: if u > 0.0 { vt / u } else { f64::INFINITY },
        d_over_voxel: dmax / s.voxel_size,
        d_over_percolation_diameter: dmax / s.percolation_diameter,
        volume_fraction: s.concentration,
        spacing_over_d: if s.concentration > 0.0 {
            (PI / (6.0 * s.concentration)).cbrt()
        } else {
            f64::INFINITY
        },
        youngs_modulus: p.youngs_modulus,
        effective_modulus: p.effective_modulus(),
        rayleigh_time: tr,
        hertz_time: th,
        contact_step: dt,
        macro_step: hmac,
        steps_saved_per_free_particle: hmac / dt,
        tau_p_over_contact_step: tau / dt,
    }
}

impl SceneNumbers {
    /// Every choice with the number behind it.
    pub fn choices(&self) -> Vec<Choice> {
        let c = |name, value, decision: String| Choice {
            name,
            value,
            decision,
        };
        vec![
            c("Re_pore", self.re_pore, if self.re_pore < 0.1 {
                "Stokes flow (Re_pore < 0.1)".into()
            } else {
                "inertia not negligible: Stokes flow is an approximation".into()
            }),
            c("tau_p [s]", self.tau_p, format!(
                "drag integrated exactly over each step (τ_p/δt = {:.3e}); τ_p never limits the step",
                self.tau_p_over_contact_step
            )),
            c("St", self.stokes_number, if self.stokes_number < 0.1 {
                "particles follow streamlines closely (St < 0.1)".into()
            } else {
                "inertial deviation from streamlines (St ≥ 0.1)".into()
            }),
            c("v_t/U", self.settling_over_flow, if self.settling_over_flow > 0.01 {
                "gravity and buoyancy matter (v_t/U > 0.01)".into()
            } else {
                "gravity kept, minor (v_t/U ≤ 0.01)".into()
            }),
            c("d/voxel", self.d_over_voxel, if self.d_over_voxel < 2.0 {
                "particle under 2 voxels: walls from the interpolated distance field, resolution-limited throats".into()
            } else {
                "particle resolved by ≥ 2 voxels".into()
            }),
            c("d/d_perc", self.d_over_percolation_diameter, if self.d_over_percolation_diameter >= 1.0 {
                "larger than the percolation diameter: straining certain".into()
            } else if self.d_over_percolation_diameter > 0.3 {
                "comparable to throats: straining and bridging expected".into()
            } else {
                "well below throats: mostly passing, deposition and bridging only".into()
            }),
            c("c", self.volume_fraction, if self.volume_fraction > 1e-3 {
                format!("particle–particle contacts resolved (spacing {:.2} d)", self.spacing_over_d)
            } else {
                format!("dilute (spacing {:.1} d): contacts resolved but rare", self.spacing_over_d)
            }),
            c("E [Pa]", self.youngs_modulus, format!(
                "reduced Young's modulus (E* = {:.3e} Pa) sets the contact step",
                self.effective_modulus
            )),
            c("contact step [s]", self.contact_step, format!(
                "fraction of min(Rayleigh {:.3e} s, contact time {:.3e} s), used only while contacts are possible",
                self.rayleigh_time, self.hertz_time
            )),
            c("macro step [s]", self.macro_step, format!(
                "step of free particles (flow CFL, at most max_substeps contact steps): {:.3e} contact steps saved per free particle",
                self.steps_saved_per_free_particle
            )),
        ]
    }
}
