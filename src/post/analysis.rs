//! All of a run's post-processing from its records: counts and mechanisms, λ from the effluent,
//! the path length, the rates and the profile, whether they agree, λ(σ) and its fits, k(σ) and
//! β, and the deep-bed filtration prediction for the sample itself and for a core. Pure:
//! records in, [`Analysis`] out.

use super::agreement::{agreement, Agreement};
use super::closure::{closure, Closure, ClosureInputs};
use super::dbf_solver::{CoreFlood, CoreFloodResult, LambdaModel};
use super::fit::fit_beta;
use super::found::Found;
use super::history::*;
use super::lambda::{lambda_from_effluent, Estimate};
use super::overdispersion::Scatter;
use super::path_length::lambda_from_path_length;
use super::profile_scatter::{
    binned_with_scatter, profile_check, profile_with_scatter, ProfileCheck,
};
use super::rate_estimate::{lambda_from_rates, RateWindow};
use super::records::{EventRow, FateRecord, IntervalRow};
use super::sample::SampleInfo;
use super::travel::{summary, transits, TravelSummary};
use super::windows::{fit_windows, lambda_windows, LambdaOfSigmaFits, Window};
use crate::native::dem::Mechanism;
use serde::Serialize;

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
    /// Which particles the effluent, path-length and profile estimates use, and why.
    pub cohort: String,
    /// Particles of that cohort still in flight (left out of the estimates).
    pub cohort_in_flight: usize,
    /// −ln(c_out/c_in)/L of the decided particles, 95 % Wilson interval.
    pub effluent_per_m: Found<Estimate>,
    /// Captures over the axial distance travelled by the cohort's decided particles
    /// (`path_length`), exact Poisson interval.
    pub path_length_per_m: Found<Estimate>,
    /// The cohort's decided particles' travel behind the path-length estimate.
    pub travel: TravelSummary,
    /// From the rates: net retained over the axial distance all particles travelled in a
    /// window, each at its own speed (`rate_estimate`), exact Poisson interval widened by the
    /// distance's bounds.
    pub rate_per_m: Found<Estimate>,
    pub rate_window: Found<RateWindow>,
    /// Maximum-likelihood decay rate of the capture positions; 95 % interval from the Fisher
    /// information, widened by the slices' scatter (`profile_scatter`).
    pub profile_per_m: Found<Estimate>,
    /// The slices' scatter about that fit.
    pub profile_scatter: Found<Scatter>,
    /// Weighted slope of ln σ over the slices (a cross-check of the above), widened likewise.
    pub profile_binned_per_m: Found<Estimate>,
    pub profile_binned_scatter: Found<Scatter>,
    /// Whether the sample is long enough for a profile estimate (λL against a bound).
    pub profile_check: Found<ProfileCheck>,
    /// One sentence per estimator: which others it agrees with within their intervals.
    pub agreement: Vec<Agreement>,
    /// Which λ the core prediction uses, and why.
    pub core_uses: String,
    pub lambda_of_sigma: LambdaOfSigma,
    pub beta: BetaResult,
    pub core_prediction: Found<CorePrediction>,
    /// The DBF model at the sample's scale against the run's own effluent and k/k0 histories.
    pub closure: Found<Closure>,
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
    let (profile_per_m, profile_scatter) =
        profile_with_scatter(&positions, length, settings.slices);
    let effluent = effluent_history(events, sample, t_end, settings.effluent_bins);
    let profile = retention_profile(events, sample, settings.slices);
    let centres: Vec<f64> = profile.iter().map(|s| 0.5 * (s.x_from + s.x_to)).collect();
    let slice_counts: Vec<f64> = profile.iter().map(|s| s.retained as f64).collect();
    let (profile_binned_per_m, profile_binned_scatter) =
        binned_with_scatter(&centres, &slice_counts);

    // The particles' own travel: the path-length estimate over the cohort's decided particles,
    // the rates over a window of the whole record.
    let travels = transits(events, sample, t_end);
    let injection_recorded = events.iter().all(|e| e.injected_position.is_some());
    let travel = summary(&travels, |t| t.t0 <= cohort_end, sample, injection_recorded);
    let path_length_per_m = Found::from_option(
        lambda_from_path_length(travel.captured as u64, travel.distance_m),
        || {
            format!(
                "{} decided particles travelled no distance: no path-length estimate",
                travel.decided
            )
        },
    );
    let (rate_per_m, rate_window) = match lambda_from_rates(intervals, &travels, cohort_end) {
        Ok((e, w)) => (Found::Value(e), Found::Value(w)),
        Err(why) => (Found::missing(why.clone()), Found::missing(why)),
    };

    // Too short for a profile? Judged with λ from an estimator that does not use the profile.
    let length_check = match (effluent_per_m.value(), path_length_per_m.value()) {
        (Some(e), _) => Found::Value(profile_check(
            e.value,
            "effluent",
            length,
            profile_scatter.value(),
        )),
        (None, Some(p)) => Found::Value(profile_check(
            p.value,
            "path length",
            length,
            profile_scatter.value(),
        )),
        (None, None) => {
            Found::missing("no effluent or path-length λ to judge the sample's length by".into())
        }
    };
    let agreements = agreement(&[
        ("effluent", &effluent_per_m),
        ("path length", &path_length_per_m),
        ("rates", &rate_per_m),
        ("profile likelihood", &profile_per_m),
        ("profile slope", &profile_binned_per_m),
    ]);

    let v_particle = mean_particle_volume(events);
    let sigma_history = sigma_history(intervals, sample, v_particle);
    let lambda_best = effluent_per_m
        .value()
        .or(path_length_per_m.value())
        .map(|e| e.value);
    let rates = rate_check(intervals, sample, v_particle, lambda_best, &travels);

    let table = lambda_windows(events, sample, &sigma_history, t_end, settings.windows);
    let fits = fit_windows(&table);

    let k_points = permeability_points(intervals, sample, v_particle);
    let resolves = k_points.len() - 1;
    let sigma_k: Vec<f64> = k_points.iter().map(|p| p.sigma).collect();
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

    let profile_usable = length_check.value().is_some_and(|c| !c.too_short);
    let (model, lambda_source) = choose_model(
        &fits,
        &effluent_per_m,
        &path_length_per_m,
        profile_per_m.value().filter(|_| profile_usable),
        &agreements,
    );
    let core_uses = match model {
        Some(_) => format!("The core prediction uses {lambda_source}."),
        None => format!("No core prediction: {lambda_source}."),
    };
    let beta_value = beta.value().copied();
    // The sample-scale model moves the particles at their own measured mean speed and spreads
    // them as their crossing times spread, so that its breakthrough is the run's (`dbf_solver`,
    // module doc).
    let sample_peclet = travel.crossing_peclet.unwrap_or(f64::INFINITY);
    let sample_speed_ratio = if travel.speed_over_pore_velocity > 0.0 {
        travel.speed_over_pore_velocity
    } else {
        1.0
    };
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
            particle_speed_ratio: sample_speed_ratio,
            peclet: sample_peclet,
        }
        .solve(1)
    });
    let closure_check = match &sample_model {
        Some(m) if t_end > 0.0 => {
            let injected = last.map(|r| r.injected).unwrap_or(0) as f64;
            Found::Value(closure(&ClosureInputs {
                effluent: &effluent,
                permeability: &k_points,
                model: m,
                particle_speed_ratio: sample_speed_ratio,
                peclet: sample_peclet,
                beta: beta_value,
                injected_per_pore_volume: injected * sample.pore_volume_time_s / t_end,
                particles_per_retained_m: if v_particle > 0.0 {
                    sample.cross_section_m2 / v_particle
                } else {
                    0.0
                },
            }))
        }
        _ => Found::missing(format!("no model to check: {lambda_source}")),
    };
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
                // the classical model: the core's particle speed is not the sample's to give
                particle_speed_ratio: 1.0,
                peclet: f64::INFINITY,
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
            path_length_per_m,
            travel,
            rate_per_m,
            rate_window,
            profile_per_m,
            profile_scatter,
            profile_binned_per_m,
            profile_binned_scatter,
            profile_check: length_check,
            agreement: agreements,
            core_uses: core_uses.clone(),
            lambda_of_sigma: LambdaOfSigma { table, fits },
            beta: BetaResult {
                table: k_points,
                beta,
                beta_se,
            },
            core_prediction,
            closure: closure_check,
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

/// λ(σ) for the DBF solver and why: the fitted form the windows support, else a constant λ
/// from the effluent, else from the path length, else from the profile (only when the sample is
/// long enough for one: `profile`).
fn choose_model(
    fits: &Found<LambdaOfSigmaFits>,
    effluent: &Found<Estimate>,
    path_length: &Found<Estimate>,
    profile: Option<&Estimate>,
    agreement: &[Agreement],
) -> (Option<LambdaModel>, String) {
    if let Some(f) = fits.value() {
        match f.better {
            "filling" => {
                return (
                    Some(LambdaModel::Linear {
                        lambda0: f.filling.lambda0,
                        epsilon: f.filling.epsilon,
                    }),
                    format!(
                        "the filling fit λ0(1 + εσ) of the windows, since λ changes with σ ({}); a constant λ from any estimator would miss that",
                        f.why
                    ),
                )
            }
            "langmuir" => {
                if let Some(l) = f.langmuir.value() {
                    return (
                        Some(LambdaModel::Langmuir {
                            lambda0: l.lambda0,
                            sigma_max: l.sigma_max,
                        }),
                        format!(
                            "the Langmuir fit λ0(1 − σ/σ_max) of the windows, since λ changes with σ ({}); a constant λ from any estimator would miss that",
                            f.why
                        ),
                    );
                }
            }
            _ => {}
        }
    }
    let agrees = |name: &str, other: &str| {
        agreement
            .iter()
            .find(|a| a.estimator == name)
            .is_some_and(|a| a.agrees_with.iter().any(|o| o == other))
    };
    if let Some(e) = effluent.value() {
        let check = match path_length.value() {
            Some(_) if agrees("effluent", "path length") => {
                "; the path-length estimate agrees with it within their intervals"
            }
            Some(_) => "; the path-length estimate does not agree with it within their intervals (see the agreement sentences)",
            None => "",
        };
        return (
            Some(LambdaModel::Constant { lambda0: e.value }),
            format!(
                "a constant λ from the effluent (λ(σ) not resolved by the run): the effluent fraction e^(−λL) is what the DBF model must reproduce at the outlet, and it rests on every decided particle without assuming where or how fast they travelled{check}"
            ),
        );
    }
    if let Some(p) = path_length.value() {
        return (
            Some(LambdaModel::Constant { lambda0: p.value }),
            "a constant λ from the path length (no effluent estimate: no particle passed, or none decided)".into(),
        );
    }
    if let Some(p) = profile.filter(|p| p.value > 0.0) {
        return (
            Some(LambdaModel::Constant { lambda0: p.value }),
            "a constant λ from the retention profile (no effluent or path-length estimate)".into(),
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
