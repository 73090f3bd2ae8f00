//! The closure check: the 1D deep-bed filtration model (`dbf_solver`) at the sample's own scale,
//! fed the λ(σ) and β the run's records gave, against the run's own effluent history and k/k0
//! history (issue 17). If the fitted parameters are what the run did, the model gives back its
//! effluent and its permeability decline within their counting intervals.
//!
//! - **Effluent**: in each bin of the effluent history, the particles that left through the
//!   outlet against the model's: the injection rate (particles per pore volume, the run's own)
//!   times the integral of the model's c(L)/c0 over the bin. The interval is the exact 95 %
//!   Poisson interval of the counted exits (`poisson`), and the same for the total.
//! - **k/k0**: at each flow re-solve, the measured k/k0 against the model's 1/J (J = ΔP/ΔP0 at
//!   constant rate = the mean of 1 + βσ over the sample). The measured value rests on the N
//!   particles retained by then; its interval is k/k0 with their volume scaled by the Poisson
//!   interval of N (σ_eff = (k0/k − 1)/β from the point itself, times N_low/N and N_high/N).
//!
//! The model moves the particles at their own measured mean axial speed (the transport porosity
//! φ/α of `dbf_solver`): with the classical u/φ it breaks through at one pore volume, while the
//! particles that cross a rock sample do so in a fraction of one. With 95 % intervals about one
//! bin in twenty falls outside by chance; the verdict allows one in ten (at least one).

use super::dbf_solver::CoreFloodResult;
use super::history::{mean_over, EffluentBin, PermeabilityPoint};
use super::poisson::poisson_interval;
use serde::Serialize;

/// One effluent bin of the check.
#[derive(Clone, Debug, Serialize)]
pub struct EffluentClosure {
    pub pv_from: f64,
    pub pv_to: f64,
    /// Outlet exits counted in the bin.
    pub exited: usize,
    /// Exact 95 % Poisson interval of that count.
    pub interval: (f64, f64),
    /// The model's expected exits in the bin.
    pub predicted: f64,
    pub within: bool,
}

/// One flow re-solve of the check.
#[derive(Clone, Debug, Serialize)]
pub struct PermeabilityClosure {
    pub pore_volumes: f64,
    /// Particles retained when the flow was re-solved.
    pub retained: u64,
    /// The model's retained particles at that time.
    pub predicted_retained: f64,
    pub k_over_k0: f64,
    /// The counting interval of k/k0 (module doc).
    pub interval: (f64, f64),
    /// The model's 1/J.
    pub predicted: f64,
    pub within: bool,
    /// (k0/k − 1)/σ of this re-solve alone, σ the retained particles' volume over the bulk
    /// volume: constant when the damage is linear in σ, as k = k0/(1 + βσ) assumes.
    pub secant_beta: f64,
}

/// The closure check (results.json → filtration.lambda.closure).
#[derive(Clone, Debug, Serialize)]
pub struct Closure {
    /// α the model moved the particles at (mean axial speed over u/φ).
    pub particle_speed_ratio: f64,
    /// Pe of the model's dispersion (∞: none; JSON null).
    pub peclet: f64,
    pub effluent: Vec<EffluentClosure>,
    pub effluent_within: usize,
    pub exited_total: usize,
    pub exited_total_interval: (f64, f64),
    pub predicted_exited_total: f64,
    pub permeability: Vec<PermeabilityClosure>,
    pub permeability_within: usize,
    /// Whether the model gives the run back (module doc's rule).
    pub closes: bool,
    /// The check in a sentence or two, for report.md.
    pub verdict: String,
}

/// What the check compares: the run's histories and the model run at the sample's scale.
pub struct ClosureInputs<'a> {
    pub effluent: &'a [EffluentBin],
    pub permeability: &'a [PermeabilityPoint],
    pub model: &'a CoreFloodResult,
    /// α and Pe of the model.
    pub particle_speed_ratio: f64,
    pub peclet: f64,
    /// β of the model (`None`: no re-solve gave one, and k/k0 is not checked).
    pub beta: Option<f64>,
    /// Particles injected per pore volume in the run.
    pub injected_per_pore_volume: f64,
    /// Retained particles per retained volume per cross-section of the model (A / v̄, 1/m).
    pub particles_per_retained_m: f64,
}

/// Bins that may fall outside their 95 % intervals before the model is said not to close: one
/// in ten, at least one.
pub fn allowed_outside(bins: usize) -> usize {
    bins.div_ceil(10).max(1)
}

/// Run the check.
pub fn closure(inputs: &ClosureInputs<'_>) -> Closure {
    let m = inputs.model;
    let ratio: Vec<(f64, f64)> = m.effluent_history();
    let with_origin = |ys: &[f64], y0: f64| -> Vec<(f64, f64)> {
        std::iter::once((0.0, y0)).chain(m.history(ys)).collect()
    };
    let impedance = with_origin(&m.impedance, 1.0);
    let retained = with_origin(&m.retained_history, 0.0);
    let expected = |a: f64, b: f64| {
        inputs.injected_per_pore_volume * mean_over(&ratio, a, b) * (b - a).max(0.0)
    };

    let effluent: Vec<EffluentClosure> = inputs
        .effluent
        .iter()
        .map(|bin| {
            let interval = poisson_interval(bin.exited as u64);
            let predicted = expected(bin.pv_from, bin.pv_to);
            EffluentClosure {
                pv_from: bin.pv_from,
                pv_to: bin.pv_to,
                exited: bin.exited,
                interval,
                predicted,
                within: interval.0 <= predicted && predicted <= interval.1,
            }
        })
        .collect();
    let effluent_within = effluent.iter().filter(|b| b.within).count();
    let exited_total: usize = effluent.iter().map(|b| b.exited).sum();
    let exited_total_interval = poisson_interval(exited_total as u64);
    let predicted_exited_total: f64 = effluent.iter().map(|b| b.predicted).sum();
    let total_within = exited_total_interval.0 <= predicted_exited_total
        && predicted_exited_total <= exited_total_interval.1;

    let permeability: Vec<PermeabilityClosure> = match inputs.beta {
        Some(beta) if beta > 0.0 => inputs
            .permeability
            .iter()
            .filter(|p| p.retained > 0)
            .map(|p| {
                let t = p.pore_volumes;
                let predicted = 1.0 / mean_over(&impedance, t, t);
                let (lo, hi) = poisson_interval(p.retained);
                let n = p.retained as f64;
                let sigma_eff = (1.0 / p.k_over_k0 - 1.0).max(0.0) / beta;
                let k_at = |scale: f64| 1.0 / (1.0 + beta * sigma_eff * scale);
                let interval = (k_at(hi / n), k_at(lo / n));
                PermeabilityClosure {
                    pore_volumes: t,
                    retained: p.retained,
                    predicted_retained: mean_over(&retained, t, t)
                        * inputs.particles_per_retained_m,
                    k_over_k0: p.k_over_k0,
                    interval,
                    predicted,
                    within: interval.0 <= predicted && predicted <= interval.1,
                    secant_beta: if p.sigma > 0.0 {
                        (1.0 / p.k_over_k0 - 1.0) / p.sigma
                    } else {
                        f64::NAN
                    },
                }
            })
            .collect(),
        _ => Vec::new(),
    };
    let permeability_within = permeability.iter().filter(|p| p.within).count();

    let bins_outside = effluent.len() - effluent_within;
    let k_outside = permeability.len() - permeability_within;
    let effluent_closes = total_within && bins_outside <= allowed_outside(effluent.len());
    let k_closes = permeability.is_empty() || k_outside <= allowed_outside(permeability.len());
    let closes = effluent_closes && k_closes;
    let mut verdict = format!(
        "The DBF model at the sample's scale (the fitted λ(σ) and β, particles at {:.2} u/φ{}) \
         gives {:.1} outlet exits against the run's {exited_total} (95 % interval {:.1}–{:.1}: \
         {}), and is within the counting interval in {effluent_within} of {} effluent bins",
        inputs.particle_speed_ratio,
        if inputs.peclet.is_finite() {
            format!(", dispersed at Pe = {:.0}", inputs.peclet)
        } else {
            String::new()
        },
        predicted_exited_total,
        exited_total_interval.0,
        exited_total_interval.1,
        if total_within { "within" } else { "outside" },
        effluent.len()
    );
    if let Some(first) = effluent.iter().find(|b| !b.within) {
        verdict.push_str(&format!(
            " (the first outside: {:.2}–{:.2} PV, {} counted, {:.1} predicted)",
            first.pv_from, first.pv_to, first.exited, first.predicted
        ));
    }
    match inputs.beta {
        Some(_) if !permeability.is_empty() => verdict.push_str(&format!(
            "; k/k0 is within its counting interval at {permeability_within} of {} flow re-solves",
            permeability.len()
        )),
        Some(_) => verdict.push_str("; no re-solve with retained particles to check k/k0 at"),
        None => verdict.push_str("; no β, so k/k0 is not checked"),
    }
    if let (Some(first), Some(last)) = (permeability.first(), permeability.last()) {
        if k_outside > 0 && first.secant_beta > 1.5 * last.secant_beta {
            verdict.push_str(&format!(
                "; the damage is front-loaded: (k0/k − 1)/σ falls from {:.0} at the first re-solve to {:.0} at the last, which k = k0/(1 + βσ), linear in σ, cannot follow",
                first.secant_beta, last.secant_beta
            ));
        }
    }
    verdict.push_str(if closes {
        ". The closure holds: the fitted λ(σ) and β give the run back."
    } else {
        ". The closure fails: the fitted λ(σ) and β do not give the run back (more outside than one in ten)."
    });
    Closure {
        particle_speed_ratio: inputs.particle_speed_ratio,
        peclet: inputs.peclet,
        effluent,
        effluent_within,
        exited_total,
        exited_total_interval,
        predicted_exited_total,
        permeability,
        permeability_within,
        closes,
        verdict,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::post::dbf_solver::{CoreFlood, LambdaModel};

    fn model(lambda0: f64, beta: f64, alpha: f64) -> (CoreFlood, CoreFloodResult) {
        let f = CoreFlood {
            length: 1e-3,
            darcy_velocity: 1e-3,
            porosity: 0.2,
            c0: 0.01,
            injection_pore_volumes: 4.0,
            total_pore_volumes: 4.0,
            lambda: LambdaModel::Constant { lambda0 },
            beta,
            cells: 100,
            particle_speed_ratio: alpha,
            peclet: f64::INFINITY,
        };
        let r = f.solve(1);
        (f, r)
    }

    /// Bins of a run that did exactly what the model says: the expected counts, rounded.
    fn bins_of(r: &CoreFloodResult, per_pv: f64, n: usize, scale: f64) -> Vec<EffluentBin> {
        let ratio: Vec<(f64, f64)> = r.effluent_history();
        (0..n)
            .map(|k| {
                let (a, b) = (4.0 * k as f64 / n as f64, 4.0 * (k + 1) as f64 / n as f64);
                let mu = per_pv * mean_over(&ratio, a, b) * (b - a) * scale;
                EffluentBin {
                    pv_from: a,
                    pv_to: b,
                    injected: (per_pv * (b - a)) as usize,
                    exited: mu.round() as usize,
                    ratio: None,
                }
            })
            .collect()
    }

    fn effluent_only(bins: &[EffluentBin], r: &CoreFloodResult, per_pv: f64) -> Closure {
        closure(&ClosureInputs {
            effluent: bins,
            permeability: &[],
            model: r,
            particle_speed_ratio: 2.5,
            peclet: f64::INFINITY,
            beta: None,
            injected_per_pore_volume: per_pv,
            particles_per_retained_m: 1.0,
        })
    }

    #[test]
    fn a_run_that_is_its_model_closes_and_one_at_twice_the_exits_does_not() {
        let (_, r) = model(700.0, 0.0, 2.5);
        let per_pv = 400.0;
        let c = effluent_only(&bins_of(&r, per_pv, 16, 1.0), &r, per_pv);
        assert!(c.closes, "{}", c.verdict);
        assert_eq!(c.effluent_within, 16);
        // e^(−0.7) of the 1,440 injected after breakthrough at 1/α = 0.4 PV (of 1,600 in 4 PV)
        assert!((c.predicted_exited_total / (1440.0 * (-0.7f64).exp()) - 1.0).abs() < 0.01);
        assert!(c.verdict.contains("The closure holds"), "{}", c.verdict);
        assert!(
            c.verdict.contains("no β, so k/k0 is not checked"),
            "{}",
            c.verdict
        );
        let c = effluent_only(&bins_of(&r, per_pv, 16, 2.0), &r, per_pv);
        assert!(!c.closes);
        assert!(c.verdict.contains("outside"), "{}", c.verdict);
        assert!(c.verdict.contains("The closure fails"), "{}", c.verdict);
    }

    /// The check of a run with k/k0 points (α = 1, no dispersion, 400 particles a PV).
    fn with_k(
        bins: &[EffluentBin],
        points: &[PermeabilityPoint],
        r: &CoreFloodResult,
        beta: f64,
    ) -> Closure {
        closure(&ClosureInputs {
            effluent: bins,
            permeability: points,
            model: r,
            particle_speed_ratio: 1.0,
            peclet: f64::INFINITY,
            beta: Some(beta),
            injected_per_pore_volume: 400.0,
            particles_per_retained_m: 1.0,
        })
    }

    #[test]
    fn k_over_k0_is_checked_against_one_over_the_impedance() {
        let beta = 300.0;
        let (f, r) = model(700.0, beta, 1.0);
        // σ̄(T) of the model, and a run whose re-solves sit on k0/k = 1 + βσ̄ with N particles
        let at = |t: f64| {
            let k = r.pore_volumes.partition_point(|&p| p < t);
            r.retained_history[k] / f.length
        };
        let points: Vec<PermeabilityPoint> = [1.5, 2.5, 3.5]
            .iter()
            .map(|&t| PermeabilityPoint {
                time_s: 0.0,
                pore_volumes: t,
                retained: 200,
                sigma: at(t),
                sigma_painted: 0.0,
                k_over_k0: 1.0 / (1.0 + beta * at(t)),
            })
            .collect();
        let bins = bins_of(&r, 400.0, 8, 1.0);
        let c = with_k(&bins, &points, &r, beta);
        assert_eq!(c.permeability.len(), 3);
        for p in &c.permeability {
            assert!((p.predicted / p.k_over_k0 - 1.0).abs() < 0.02, "{p:?}");
            assert!(p.within, "{p:?}");
            assert!(p.interval.0 < p.k_over_k0 && p.k_over_k0 < p.interval.1);
        }
        assert!(c.closes, "{}", c.verdict);
        // a k/k0 decline twice as steep as the model's is outside at every re-solve
        let steep: Vec<PermeabilityPoint> = points
            .iter()
            .map(|p| PermeabilityPoint {
                k_over_k0: 1.0 / (1.0 + 2.0 * beta * p.sigma),
                ..p.clone()
            })
            .collect();
        let c = with_k(&bins, &steep, &r, beta);
        assert_eq!(c.permeability_within, 0);
        assert!(!c.closes, "{}", c.verdict);
        assert!(!c.verdict.contains("front-loaded"), "{}", c.verdict);
        // damage that comes with the first particles: k0/k − 1 ∝ √σ
        let s_end = points[2].sigma;
        let front: Vec<PermeabilityPoint> = points
            .iter()
            .map(|p| PermeabilityPoint {
                k_over_k0: 1.0 / (1.0 + beta * (p.sigma * s_end).sqrt()),
                ..p.clone()
            })
            .collect();
        let c = with_k(&bins, &front, &r, beta);
        assert!(!c.closes, "{}", c.verdict);
        assert!(
            c.verdict.contains("the damage is front-loaded"),
            "{}",
            c.verdict
        );
        let secant = |p: &PermeabilityClosure| p.secant_beta;
        assert!((secant(&c.permeability[2]) / beta - 1.0).abs() < 1e-9);
    }

    #[test]
    fn one_bin_in_ten_may_fall_outside() {
        assert_eq!(allowed_outside(0), 1);
        assert_eq!(allowed_outside(5), 1);
        assert_eq!(allowed_outside(20), 2);
        assert_eq!(allowed_outside(21), 3);
    }
}
