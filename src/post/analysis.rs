//! All of a run's post-processing from its records: counts and mechanisms, λ from the effluent,
//! the profile and the rates, λ(σ) and its fits, k(σ) and β, and the deep-bed filtration
//! prediction for the sample itself and for a core. Pure: records in, [`Analysis`] out.

use super::dbf_solver::{CoreFlood, CoreFloodResult, LambdaModel};
use super::fit::fit_beta;
use super::found::Found;
use super::history::*;
use super::lambda::{
    lambda_from_binned_profile, lambda_from_effluent, lambda_from_profile, Estimate,
};
use super::records::{EventRow, FateRecord, IntervalRow};
use super::sample::SampleInfo;
use super::windows::{fit_windows, lambda_windows, LambdaOfSigmaFits, Window};
use crate::native::dem::Mechanism;
use serde::Serialize;

/// 1.96: the two-sided 95 % normal quantile.
const Z95: f64 = 1.959963984540054;

/// How to post-process (manifest `post` section; defaults in brackets).
#[derive(Clone, Debug, PartialEq)]
pub struct PostSettings {
    /// Slices of the retention profile [10].
    pub slices: usize,
    /// Bins of the effluent history [20].
    pub effluent_bins: usize,
    /// Windows of injected volume for λ(σ) [5].
    pub windows: usize,
    /// Core of the core-scale prediction.
    pub core: CoreSettings,
}

#[derive(Clone, Debug, PartialEq)]
pub struct CoreSettings {
    /// Core length, m [0.05].
    pub length: f64,
    /// Darcy velocity, m/s [None: the run's].
    pub darcy_velocity: Option<f64>,
    /// Pore volumes of suspension injected [5].
    pub pore_volumes: f64,
    /// Grid cells along the core [200].
    pub cells: usize,
}

impl Default for PostSettings {
    fn default() -> Self {
        PostSettings {
            slices: 10,
            effluent_bins: 20,
            windows: 5,
            core: CoreSettings {
                length: 0.05,
                darcy_velocity: None,
                pore_volumes: 5.0,
                cells: 200,
            },
        }
    }
}

/// results.json → filtration.
#[derive(Clone, Debug, Serialize)]
pub struct Filtration {
    /// Counts at the last recorded interval (injected = exited + retained + in_flight).
    pub injected: u64,
    pub exited: u64,
    pub retained: u64,
    pub in_flight: u64,
    /// Of the exited particles in events.csv, those that left through another face than the
    /// outlet (not counted as effluent).
    pub exited_elsewhere: usize,
    pub mechanisms: Mechanisms,
    pub retention_by_mechanism: Vec<MechanismShare>,
    pub lambda: LambdaResults,
    pub pore_volumes_injected: f64,
    /// 1 + the re-solves seen in the interval table (a change of the painted voxels).
    pub flow_solves: usize,
    /// Time at which the pore space stopped percolating, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clogged_at_s: Option<f64>,
    pub final_k_over_k0: f64,
    /// What the particle solver spent: not in the records, added by the run (and kept by
    /// `poretrap post` from the results.json it updates).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub work: Option<serde_json::Value>,
    /// "native" or "liggghts" (added by the run, like `work`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub particle_solver: Option<String>,
    /// LIGGGHTS runs: what the drag exchanges cost (added by the run).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exchange: Option<serde_json::Value>,
    /// How the run ended, NaN, mass-balance and energy checks (added by the run,
    /// `pipeline::run_checks`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub checks: Option<serde_json::Value>,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct Mechanisms {
    pub straining: u64,
    pub bridging: u64,
    pub deposition: u64,
}

#[derive(Clone, Debug, Serialize)]
pub struct MechanismShare {
    pub mechanism: &'static str,
    pub count: usize,
    /// Retained particle volume, m³.
    pub volume_m3: f64,
    /// Share of the retained volume.
    pub fraction: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct LambdaResults {
    /// Which particles the effluent and profile estimates use, and why.
    pub cohort: String,
    /// Particles of that cohort still in flight (left out of the estimates).
    pub cohort_in_flight: usize,
    /// −ln(c_out/c_in)/L of the decided particles, 95 % Wilson interval.
    pub effluent_per_m: Found<Estimate>,
    /// Maximum-likelihood decay rate of the capture positions, 95 % interval.
    pub profile_per_m: Found<Estimate>,
    /// Weighted slope of ln σ over the slices (a cross-check of the above).
    pub profile_binned_per_m: Found<Estimate>,
    /// From the rates: net retained / ((u/φ) ∫ N_in_flight dt), Poisson interval.
    pub rate_per_m: Found<Estimate>,
    pub lambda_of_sigma: LambdaOfSigma,
    pub beta: BetaResult,
    pub core_prediction: Found<CorePrediction>,
}

#[derive(Clone, Debug, Serialize)]
pub struct LambdaOfSigma {
    pub table: Vec<Window>,
    pub fits: Found<LambdaOfSigmaFits>,
}

#[derive(Clone, Debug, Serialize)]
pub struct BetaResult {
    pub table: Vec<PermeabilityPoint>,
    /// β of k0/k = 1 + βσ through the origin.
    pub beta: Found<f64>,
    pub beta_se: Found<f64>,
}

/// The DBF solver run with the fitted λ(σ) and β on a core.
#[derive(Clone, Debug, Serialize)]
pub struct CorePrediction {
    pub length_m: f64,
    pub darcy_velocity_m_s: f64,
    pub porosity: f64,
    pub c0: f64,
    pub pore_volumes: f64,
    /// Time to inject one pore volume of the core, s.
    pub pore_volume_time_s: f64,
    pub lambda_model: LambdaModel,
    /// Why this λ(σ) was used.
    pub lambda_source: String,
    pub beta: Found<f64>,
    pub final_effluent_ratio: f64,
    /// J = ΔP/ΔP0 at the end (absent without β).
    pub final_impedance: Found<f64>,
    /// Retained particle volume per core cross-section at the end, m.
    pub retained_per_area_m: f64,
    /// (injected − exited − suspended − retained)/injected of the solver.
    pub mass_balance_relative: f64,
    /// Caveat of the upscaling.
    pub note: &'static str,
}

/// Everything computed: the results.json section and the series behind tables and plots.
pub struct Analysis {
    pub filtration: Filtration,
    pub effluent: Vec<EffluentBin>,
    pub profile: Vec<Slice>,
    pub sigma_history: Vec<(f64, f64)>,
    pub rates: Vec<RateRow>,
    /// The DBF model at the sample's own scale (for the effluent plot).
    pub sample_model: Option<CoreFloodResult>,
    pub core: Option<CoreFloodResult>,
}

/// Post-process a run's records.
pub fn analyse(
    events: &[EventRow],
    intervals: &[IntervalRow],
    sample: &SampleInfo,
    settings: &PostSettings,
) -> Analysis {
    let last = intervals.last().copied();
    let t_end = last.map(|r| r.time_s).unwrap_or(0.0);
    let length = sample.length_m;
    let axis = sample.axis.index();

    let mut mechanisms = Mechanisms::default();
    let mut volumes = [0.0f64; 3];
    let mut counts = [0usize; 3];
    let mut positions = Vec::new();
    let mut exited_elsewhere = 0;
    let (cohort_end, cohort) = cohort_of(events, sample, t_end);
    let mut cohort_in_flight = 0;
    let mut cohort_exited = 0;
    for e in events {
        let in_cohort = e.injected_s <= cohort_end;
        match e.fate {
            FateRecord::Retained {
                position,
                mechanism,
                ..
            } => {
                let k = match mechanism {
                    Mechanism::Straining => {
                        mechanisms.straining += 1;
                        0
                    }
                    Mechanism::Bridging => {
                        mechanisms.bridging += 1;
                        1
                    }
                    Mechanism::Deposition => {
                        mechanisms.deposition += 1;
                        2
                    }
                };
                volumes[k] += e.volume();
                counts[k] += 1;
                if in_cohort {
                    positions.push(position[axis].clamp(0.0, length));
                }
            }
            FateRecord::Exited { position, .. } => {
                if is_outlet_exit(&position, sample) {
                    cohort_exited += usize::from(in_cohort);
                } else {
                    exited_elsewhere += 1;
                }
            }
            FateRecord::InFlight => cohort_in_flight += usize::from(in_cohort),
        }
    }
    let exited = cohort_exited;
    let total_volume: f64 = volumes.iter().sum();
    let retention_by_mechanism = ["straining", "bridging", "deposition"]
        .iter()
        .enumerate()
        .map(|(k, &name)| MechanismShare {
            mechanism: name,
            count: counts[k],
            volume_m3: volumes[k],
            fraction: if total_volume > 0.0 {
                volumes[k] / total_volume
            } else {
                0.0
            },
        })
        .collect();

    let effluent_per_m = Found::from_option(
        lambda_from_effluent(exited, positions.len(), length),
        || {
            format!(
                "{exited} outlet exits and {} retained particles: λ from the effluent needs at least one of each",
                positions.len()
            )
        },
    );
    let profile_per_m = Found::from_option(lambda_from_profile(&positions, length), || {
        format!(
            "{} capture positions: the profile estimate needs at least two, spread over the sample",
            positions.len()
        )
    });
    let effluent = effluent_history(events, sample, t_end, settings.effluent_bins);
    let profile = retention_profile(events, sample, settings.slices);
    let centres: Vec<f64> = profile.iter().map(|s| 0.5 * (s.x_from + s.x_to)).collect();
    let slice_counts: Vec<f64> = profile.iter().map(|s| s.retained as f64).collect();
    let profile_binned_per_m =
        Found::from_option(lambda_from_binned_profile(&centres, &slice_counts), || {
            "fewer than three slices hold a retained particle".into()
        });

    let v_particle = mean_particle_volume(events);
    let sigma_history = sigma_history(intervals, sample, v_particle);
    let lambda_best = effluent_per_m
        .value()
        .map(|e| e.value)
        .or(profile_per_m.value().map(|e| e.value));
    let (rates, lambda_rate) = rate_check(intervals, sample, v_particle, lambda_best);
    let rate_per_m = Found::from_option(
        lambda_rate.map(|(l, n)| {
            let half = Z95 / (n as f64).sqrt();
            Estimate {
                value: l,
                low: l * (1.0 - half).max(0.0),
                high: l * (1.0 + half),
                count: n as usize,
            }
        }),
        || "no particle retained at the end, or none in flight: no rate to compare".into(),
    );

    let table = lambda_windows(events, sample, &sigma_history, t_end, settings.windows);
    let fits = fit_windows(&table);

    let k_points = permeability_points(intervals, sample);
    let resolves = k_points.len() - 1;
    let sigma_k: Vec<f64> = k_points.iter().map(|p| p.sigma_painted).collect();
    let k_ratio: Vec<f64> = k_points.iter().map(|p| p.k_over_k0).collect();
    let beta_fit = fit_beta(&sigma_k, &k_ratio);
    let beta = Found::from_option(beta_fit.map(|b| b.beta), || {
        "no flow re-solve after particles were retained: k(σ) has only the clean bed".into()
    });
    let beta_se = match beta_fit {
        Some(b) if b.points > 1 => Found::Value(b.beta_se),
        Some(_) => Found::missing(format!(
            "{resolves} re-solve: one point through the origin has no error estimate"
        )),
        None => Found::missing("no β".into()),
    };

    let (model, lambda_source) = choose_model(&fits, &effluent_per_m, &profile_per_m);
    let beta_value = beta.value().copied();
    let sample_model = model.map(|m| {
        CoreFlood {
            length,
            darcy_velocity: sample.darcy_velocity_m_s,
            porosity: sample.porosity,
            c0: sample.concentration,
            injection_pore_volumes: t_end / sample.pore_volume_time_s,
            total_pore_volumes: t_end / sample.pore_volume_time_s,
            lambda: m,
            beta: beta_value.unwrap_or(0.0),
            cells: 100,
        }
        .solve(1)
    });
    let (core_prediction, core) = match model {
        None => (Found::missing(lambda_source.clone()), None),
        Some(m) => {
            let c = &settings.core;
            let u = c.darcy_velocity.unwrap_or(sample.darcy_velocity_m_s);
            let flood = CoreFlood {
                length: c.length,
                darcy_velocity: u,
                porosity: sample.porosity,
                c0: sample.concentration,
                injection_pore_volumes: c.pore_volumes,
                total_pore_volumes: c.pore_volumes,
                lambda: m,
                beta: beta_value.unwrap_or(0.0),
                cells: c.cells,
            };
            let every = (c.cells / 20).max(1);
            let r = flood.solve(every);
            let prediction = CorePrediction {
                length_m: c.length,
                darcy_velocity_m_s: u,
                porosity: sample.porosity,
                c0: sample.concentration,
                pore_volumes: c.pore_volumes,
                pore_volume_time_s: flood.porosity * c.length / u,
                lambda_model: m,
                lambda_source,
                beta: beta.clone(),
                final_effluent_ratio: r.effluent_ratio.last().copied().unwrap_or(0.0),
                final_impedance: match beta_value {
                    Some(_) => Found::Value(r.impedance.last().copied().unwrap_or(1.0)),
                    None => Found::missing("no β from the run: the pressure history is not predicted".into()),
                },
                retained_per_area_m: r.retained,
                mass_balance_relative: if r.injected > 0.0 {
                    (r.injected - r.exited - r.suspended - r.retained) / r.injected
                } else {
                    0.0
                },
                note: "λ(σ) and β are the pore-scale values at the run's Darcy velocity and concentration; a different core rate only rescales time",
            };
            (Found::Value(prediction), Some(r))
        }
    };

    let clogged_at_s = intervals
        .iter()
        .find(|r| r.permeability_m2 <= 0.0)
        .map(|r| r.time_s);
    let filtration = Filtration {
        injected: last.map(|r| r.injected).unwrap_or(0),
        exited: last.map(|r| r.exited).unwrap_or(0),
        retained: last.map(|r| r.retained).unwrap_or(0),
        in_flight: last.map(|r| r.in_flight).unwrap_or(0),
        exited_elsewhere,
        mechanisms,
        retention_by_mechanism,
        lambda: LambdaResults {
            cohort,
            cohort_in_flight,
            effluent_per_m,
            profile_per_m,
            profile_binned_per_m,
            rate_per_m,
            lambda_of_sigma: LambdaOfSigma { table, fits },
            beta: BetaResult {
                table: k_points,
                beta,
                beta_se,
            },
            core_prediction,
        },
        pore_volumes_injected: t_end / sample.pore_volume_time_s,
        flow_solves: 1 + resolves,
        clogged_at_s,
        final_k_over_k0: last
            .map(|r| r.permeability_m2 / sample.clean_permeability_m2)
            .unwrap_or(1.0),
        work: None,
        particle_solver: None,
        exchange: None,
        checks: None,
    };
    Analysis {
        filtration,
        effluent,
        profile,
        sigma_history,
        rates,
        sample_model,
        core,
    }
}

/// Fewest decided particles for the one-pore-volume cohort to be used.
const MIN_COHORT: usize = 20;

/// The particles the effluent and profile estimates rest on: those injected at least one pore
/// volume before the end of the record, when enough of them have a known fate. A particle
/// injected later is decided only if it was caught (or passed) quickly, which biases λ upwards.
fn cohort_of(events: &[EventRow], sample: &SampleInfo, t_end: f64) -> (f64, String) {
    let t_cut = t_end - sample.pore_volume_time_s;
    let decided = events
        .iter()
        .filter(|e| e.injected_s <= t_cut && !matches!(e.fate, FateRecord::InFlight))
        .count();
    if decided >= MIN_COHORT {
        (
            t_cut,
            format!(
                "particles injected before {:.2} pore volumes, one pore volume before the end of the record ({decided} with a known fate); later ones are decided only when their fate came early",
                t_cut / sample.pore_volume_time_s
            ),
        )
    } else {
        (
            f64::INFINITY,
            format!(
                "all particles with a known fate: only {decided} of those injected one pore volume before the end of the record are decided, so the estimates lean towards early captures (λ biased upwards); inject more pore volumes"
            ),
        )
    }
}

/// λ(σ) for the DBF solver: the fitted form the data support, else a constant λ from the
/// effluent (or the profile).
fn choose_model(
    fits: &Found<LambdaOfSigmaFits>,
    effluent: &Found<Estimate>,
    profile: &Found<Estimate>,
) -> (Option<LambdaModel>, String) {
    if let Some(f) = fits.value() {
        match f.better {
            "filling" => {
                return (
                    Some(LambdaModel::Linear {
                        lambda0: f.filling.lambda0,
                        epsilon: f.filling.epsilon,
                    }),
                    "the filling fit λ0(1 + εσ) of the windows".into(),
                )
            }
            "langmuir" => {
                if let Some(l) = f.langmuir.value() {
                    return (
                        Some(LambdaModel::Langmuir {
                            lambda0: l.lambda0,
                            sigma_max: l.sigma_max,
                        }),
                        "the Langmuir fit λ0(1 − σ/σ_max) of the windows".into(),
                    );
                }
            }
            _ => {}
        }
    }
    if let Some(e) = effluent.value() {
        return (
            Some(LambdaModel::Constant { lambda0: e.value }),
            "a constant λ from the effluent (λ(σ) not resolved by the run)".into(),
        );
    }
    if let Some(p) = profile.value().filter(|p| p.value > 0.0) {
        return (
            Some(LambdaModel::Constant { lambda0: p.value }),
            "a constant λ from the retention profile (no effluent estimate)".into(),
        );
    }
    (
        None,
        "no λ from the run (too few decided particles): no core-scale prediction".into(),
    )
}

#[cfg(test)]
#[path = "analysis_tests.rs"]
mod tests;
