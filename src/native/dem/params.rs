//! Parameters of the particle solver: one plain struct, each field with its unit and default.

use super::error::DemError;
use serde::{Deserialize, Serialize};

/// Particle diameters, m.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum SizeDistribution {
    /// Every particle has this diameter, m.
    Constant(f64),
    /// A discrete table of (diameter m, number weight); weights need not sum to one.
    Table(Vec<(f64, f64)>),
    /// Lognormal by number: ln d ~ N(ln median, sigma_ln²), truncated to [min, max] (m).
    LogNormal {
        median: f64,
        sigma_ln: f64,
        min: f64,
        max: f64,
    },
}

impl SizeDistribution {
    /// Smallest and largest diameter that can be drawn, m.
    pub fn range(&self) -> (f64, f64) {
        match self {
            SizeDistribution::Constant(d) => (*d, *d),
            SizeDistribution::Table(t) => t
                .iter()
                .filter(|e| e.1 > 0.0)
                .fold((f64::INFINITY, 0.0_f64), |(lo, hi), &(d, _)| {
                    (lo.min(d), hi.max(d))
                }),
            SizeDistribution::LogNormal { min, max, .. } => (*min, *max),
        }
    }

    /// Mean particle volume by number, m³ (for the injection count c·Q·Δt / V̄).
    /// The truncated lognormal is integrated numerically (midpoint rule, 2000 points in ln d).
    pub fn mean_volume(&self) -> f64 {
        let v = |d: f64| std::f64::consts::PI * d * d * d / 6.0;
        match self {
            SizeDistribution::Constant(d) => v(*d),
            SizeDistribution::Table(t) => {
                let w: f64 = t.iter().map(|e| e.1.max(0.0)).sum();
                t.iter().map(|&(d, p)| v(d) * p.max(0.0)).sum::<f64>() / w
            }
            SizeDistribution::LogNormal {
                median,
                sigma_ln,
                min,
                max,
            } => {
                if *sigma_ln <= 0.0 {
                    return v(median.clamp(*min, *max));
                }
                let (a, b) = (min.ln(), max.ln());
                let n = 2000;
                let (mut num, mut den) = (0.0, 0.0);
                for k in 0..n {
                    let x = a + (b - a) * (k as f64 + 0.5) / n as f64;
                    let z = (x - median.ln()) / sigma_ln;
                    let p = (-0.5 * z * z).exp();
                    num += p * v(x.exp());
                    den += p;
                }
                num / den
            }
        }
    }

    /// Draws one diameter, m, from two uniform numbers in [0, 1) (u1 picks, u2 pairs for Box–Muller).
    pub fn sample(&self, u1: f64, u2: f64) -> f64 {
        match self {
            SizeDistribution::Constant(d) => *d,
            SizeDistribution::Table(t) => {
                let w: f64 = t.iter().map(|e| e.1.max(0.0)).sum();
                let mut acc = 0.0;
                for &(d, p) in t {
                    acc += p.max(0.0) / w;
                    if u1 < acc {
                        return d;
                    }
                }
                t.last().map(|e| e.0).unwrap_or(0.0)
            }
            SizeDistribution::LogNormal {
                median,
                sigma_ln,
                min,
                max,
            } => {
                // Box–Muller: z = sqrt(-2 ln u) cos(2π v); truncation by clamping.
                let r = (-2.0 * (1.0 - u1).max(1e-300).ln()).sqrt();
                let z = r * (2.0 * std::f64::consts::PI * u2).cos();
                (median * (sigma_ln * z).exp()).clamp(*min, *max)
            }
        }
    }
}

/// Normal/tangential contact law.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum ContactModel {
    /// Hertz normal force F = 4/3 E* √R* δ^{3/2}, Mindlin tangential stiffness 8 G* √(R* δ).
    HertzMindlin,
    /// Linear spring–dashpot: normal stiffness `kn` N/m, tangential `kt = kt_over_kn · kn`.
    Linear { kn: f64, kt_over_kn: f64 },
}

/// How particles are advanced.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Scheme {
    /// Activity scheme: drag-exact macro steps for particles nothing can touch, adaptive
    /// contact steps for particles near walls or resting obstacles, lock-step contact sub-cycling
    /// only for groups of moving particles that may touch each other. Retained particles frozen.
    Adaptive,
    /// Reference: every free particle takes every contact step δt (one global step, as LIGGGHTS).
    FixedStep,
}

/// Thresholds of capture detection (see `capture.rs` for the definitions).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaptureParams {
    /// Off switch: with `false` no particle is ever retained. Default `true`.
    pub enabled: bool,
    /// A particle in contact is "slow" when |v| < `speed_fraction` · U_s, with
    /// U_s = max(|u_f(x)|, v_t, `speed_floor`). Dimensionless, default 0.05.
    pub speed_fraction: f64,
    /// Floor of the speed scale U_s, m/s. Default 1e-9.
    pub speed_floor: f64,
    /// Retained after being slow and in contact for `hold_diameters` · d / U_s, i.e. the time the
    /// fluid would take to carry it that many diameters. Dimensionless, default 0.2 (≫ a contact
    /// duration, so a bounce is never mistaken for a capture).
    pub hold_diameters: f64,
    /// Two contact normals are "opposed" when n1·n2 < `opposed_cos`. Default -0.5 (angle > 120°).
    pub opposed_cos: f64,
    /// A probe point x + a·d̂ on the sphere surface touches the wall when φ < `probe_tol` · a.
    /// Dimensionless, default 0.1.
    pub probe_tol: f64,
    /// A retained particle that is not strained is released by `Dem::release_check` when its
    /// approach flow (mean fluid velocity on a shell of radius 2a) grows above
    /// (1 + `release_fraction`) times the one at capture; any retained particle is released when
    /// it reverses (capture.rs). Dimensionless, default 0.5.
    pub release_fraction: f64,
}

impl Default for CaptureParams {
    fn default() -> Self {
        CaptureParams {
            enabled: true,
            speed_fraction: 0.05,
            speed_floor: 1e-9,
            hold_diameters: 0.2,
            opposed_cos: -0.5,
            probe_tol: 0.1,
            release_fraction: 0.5,
        }
    }
}

/// Everything the particle solver needs besides the state, the flow and the walls.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemParams {
    /// Particle density ρ_p, kg/m³. Default 2650 (quartz).
    pub density: f64,
    /// Diameter distribution, m. Default constant 10 µm.
    pub diameter: SizeDistribution,
    /// Young's modulus E of particles and grains, Pa. Default 5 MPa: a *reduced* value (quartz is
    /// ~70 GPa) that keeps the contact step near 1e-7 s for 10 µm; reported by `scene_numbers`.
    pub youngs_modulus: f64,
    /// Poisson ratio ν, dimensionless. Default 0.3.
    pub poisson: f64,
    /// Normal coefficient of restitution e in (0, 1], dimensionless. Default 0.5.
    pub restitution: f64,
    /// Coulomb friction coefficient μ_f (particle–particle and particle–wall). Default 0.5.
    pub friction: f64,
    /// Contact law. Default Hertz–Mindlin.
    pub contact: ContactModel,
    /// Fluid dynamic viscosity μ, Pa·s. Default 1e-3 (water).
    pub fluid_viscosity: f64,
    /// Fluid density ρ_f, kg/m³. Default 1000.
    pub fluid_density: f64,
    /// Gravity vector, m/s². Default [0, 0, -9.81].
    pub gravity: [f64; 3],
    /// Faxén wall correction of the drag (isotropic, with the centre–wall distance φ). Default false.
    pub faxen: bool,
    /// Contact step δt as a fraction of min(Rayleigh time, Hertz time). Default 0.15.
    pub contact_step_fraction: f64,
    /// Macro step H: the fastest particle moves at most `macro_cfl` · min(voxel, smallest radius).
    /// Default 0.5.
    pub macro_cfl: f64,
    /// Upper bound of H, s. Default 1e-2.
    pub max_macro_step: f64,
    /// Upper bound of H in contact steps: H ≤ `max_substeps` · δt. A short H keeps the reach of
    /// moving pairs small, so fewer particles are sub-cycled; free particles pay one cheap step
    /// per H. Default 1000.
    pub max_substeps: f64,
    /// Skin added to every reach, as a fraction of the particle radius. Default 0.02.
    pub skin_fraction: f64,
    /// Reference impact speed for the Hertz time when the scene gives none, m/s. Default 1e-3.
    pub impact_speed: f64,
    /// Capture thresholds.
    pub capture: CaptureParams,
    /// Adaptive (default) or the fixed-global-step reference.
    pub scheme: Scheme,
    /// Advance enduring wall contacts (a particle pressed onto a grain, rolling or sliding) at
    /// their quasi-static steady state with steps set by the flow and the wall's shape, instead
    /// of resolving the contact oscillation (`rolling.rs`). Adaptive scheme only. Default true.
    #[serde(default = "quasi_static_default")]
    pub quasi_static_contacts: bool,
    /// Seed of the injector's random numbers. Default 1.
    pub seed: u64,
}

fn quasi_static_default() -> bool {
    true
}

impl Default for DemParams {
    fn default() -> Self {
        DemParams {
            density: 2650.0,
            diameter: SizeDistribution::Constant(10e-6),
            youngs_modulus: 5e6,
            poisson: 0.3,
            restitution: 0.5,
            friction: 0.5,
            contact: ContactModel::HertzMindlin,
            fluid_viscosity: 1e-3,
            fluid_density: 1000.0,
            gravity: [0.0, 0.0, -9.81],
            faxen: false,
            contact_step_fraction: 0.15,
            macro_cfl: 0.5,
            max_macro_step: 1e-2,
            max_substeps: 1000.0,
            skin_fraction: 0.02,
            impact_speed: 1e-3,
            capture: CaptureParams::default(),
            scheme: Scheme::Adaptive,
            quasi_static_contacts: true,
            seed: 1,
        }
    }
}

impl DemParams {
    /// Checks ranges; the error names the field and says why.
    pub fn validate(&self) -> Result<(), DemError> {
        let pos = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(DemError::InvalidParam {
                    name,
                    value: v,
                    why: "must be finite and > 0",
                })
            }
        };
        pos("density", self.density)?;
        pos("youngs_modulus", self.youngs_modulus)?;
        pos("fluid_viscosity", self.fluid_viscosity)?;
        pos("contact_step_fraction", self.contact_step_fraction)?;
        pos("macro_cfl", self.macro_cfl)?;
        pos("max_macro_step", self.max_macro_step)?;
        pos("max_substeps", self.max_substeps)?;
        pos("impact_speed", self.impact_speed)?;
        let (lo, hi) = self.diameter.range();
        pos("diameter (smallest)", lo)?;
        pos("diameter (largest)", hi)?;
        if !(self.restitution > 0.0 && self.restitution <= 1.0) {
            return Err(DemError::InvalidParam {
                name: "restitution",
                value: self.restitution,
                why: "must be in (0, 1]",
            });
        }
        if !(self.poisson > -1.0 && self.poisson < 0.5) {
            return Err(DemError::InvalidParam {
                name: "poisson",
                value: self.poisson,
                why: "must be in (-1, 0.5)",
            });
        }
        if !(self.friction >= 0.0 && self.friction.is_finite()) {
            return Err(DemError::InvalidParam {
                name: "friction",
                value: self.friction,
                why: "must be >= 0",
            });
        }
        if !(self.fluid_density >= 0.0 && self.fluid_density.is_finite()) {
            return Err(DemError::InvalidParam {
                name: "fluid_density",
                value: self.fluid_density,
                why: "must be >= 0",
            });
        }
        if let ContactModel::Linear { kn, kt_over_kn } = self.contact {
            pos("contact.kn", kn)?;
            if kt_over_kn.is_nan() || kt_over_kn < 0.0 {
                return Err(DemError::InvalidParam {
                    name: "contact.kt_over_kn",
                    value: kt_over_kn,
                    why: "must be >= 0",
                });
            }
        }
        Ok(())
    }

    /// Effective modulus of two identical bodies, E* = E / (2 (1 − ν²)), Pa.
    pub fn effective_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 - self.poisson * self.poisson))
    }

    /// Effective shear modulus of two identical bodies, G* = G / (2 (2 − ν)), G = E / (2(1+ν)), Pa.
    pub fn effective_shear_modulus(&self) -> f64 {
        let g = self.youngs_modulus / (2.0 * (1.0 + self.poisson));
        g / (2.0 * (2.0 - self.poisson))
    }
}
