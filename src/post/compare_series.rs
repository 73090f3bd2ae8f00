//! The series of compared runs, recomputed from each run's records on common bins: the
//! retention profile σ(x) with its counting noise and the L2 difference from the first run, and
//! the overlay charts of σ(x), the effluent history and k/k0 against injected pore volumes.
//!
//! Counting noise: the particles retained in a slice are a Poisson count N, so σ of the slice
//! carries a standard deviation σ/√N (exact for one particle size). Two independent runs of the
//! same scene differ slice by slice with variance sd_A² + sd_B²; the L2 norm of the difference
//! is compared with √Σ(sd_A² + sd_B²), its expected size when the runs differ by chance alone,
//! and χ² = Σ (σ_B − σ_A)² / (sd_A² + sd_B²) over the slices holding a particle is given with
//! its degrees of freedom.

use super::compare::run_label;
use super::history::{effluent_history, retention_profile};
use super::plots::{Chart, Corner, Mark, Series};
use super::records::{EventRow, IntervalRow};
use super::sample::SampleInfo;
use serde::Serialize;

/// A run's records, as `poretrap post` reads them.
pub struct Records {
    pub sample: SampleInfo,
    pub events: Vec<EventRow>,
    pub intervals: Vec<IntervalRow>,
}

/// σ(x) of one run in the common slices.
#[derive(Clone, Debug, Serialize)]
pub struct Profile {
    /// Retained particles per slice.
    pub retained: Vec<usize>,
    /// σ per slice (retained volume / bulk volume).
    pub sigma: Vec<f64>,
    /// Counting noise of σ per slice, σ/√N.
    pub noise: Vec<f64>,
}

/// The difference of one run's σ(x) from the reference's.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ProfileDifference {
    /// √Σ (σ_run − σ_ref)².
    pub l2: f64,
    /// √Σ (sd_run² + sd_ref²): the L2 expected from counting noise alone.
    pub l2_noise: f64,
    /// l2 / l2_noise (about 1 or below: the profiles agree within counting noise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub l2_over_noise: Option<f64>,
    /// Σ (σ_run − σ_ref)² / (sd_run² + sd_ref²) over slices with a retained particle.
    pub chi2: f64,
    /// Slices in χ².
    pub dof: usize,
}

/// compare.json → retention_profile.
#[derive(Clone, Debug, Serialize)]
pub struct ProfileComparison {
    pub slices: usize,
    /// Slice centres as a fraction of each sample's length.
    pub x_over_length: Vec<f64>,
    /// One per run; `None` for a run without records (with the reason in `missing`).
    pub runs: Vec<Option<Profile>>,
    /// One per run, against run A (`None` for A itself and where a profile is missing).
    pub difference: Vec<Option<ProfileDifference>>,
    /// Why a run has no profile, one per run (`None` where it has one).
    pub missing: Vec<Option<String>>,
}

/// σ(x) of `r` in `slices` equal slices with its counting noise.
pub fn profile(r: &Records, slices: usize) -> Profile {
    let s = retention_profile(&r.events, &r.sample, slices);
    Profile {
        retained: s.iter().map(|s| s.retained).collect(),
        sigma: s.iter().map(|s| s.sigma).collect(),
        noise: s
            .iter()
            .map(|s| {
                if s.retained > 0 {
                    s.sigma / (s.retained as f64).sqrt()
                } else {
                    0.0
                }
            })
            .collect(),
    }
}

/// The L2 difference of `b` from `a` with the counting-noise scale and χ².
pub fn profile_difference(a: &Profile, b: &Profile) -> ProfileDifference {
    let (mut d2, mut n2, mut chi2, mut dof) = (0.0, 0.0, 0.0, 0);
    for i in 0..a.sigma.len().min(b.sigma.len()) {
        let d = b.sigma[i] - a.sigma[i];
        let var = a.noise[i].powi(2) + b.noise[i].powi(2);
        d2 += d * d;
        n2 += var;
        if var > 0.0 {
            chi2 += d * d / var;
            dof += 1;
        }
    }
    let (l2, l2_noise) = (d2.sqrt(), n2.sqrt());
    ProfileDifference {
        l2,
        l2_noise,
        l2_over_noise: (l2_noise > 0.0).then(|| l2 / l2_noise),
        chi2,
        dof,
    }
}

/// The profiles of every run and their differences from the first.
pub fn compare_profiles(runs: &[Result<&Records, String>], slices: usize) -> ProfileComparison {
    let slices = slices.max(1);
    let profiles: Vec<Option<Profile>> = runs
        .iter()
        .map(|r| r.as_ref().ok().map(|r| profile(r, slices)))
        .collect();
    let difference = profiles
        .iter()
        .enumerate()
        .map(|(i, p)| match (i, &profiles[0], p) {
            (1.., Some(a), Some(b)) => Some(profile_difference(a, b)),
            _ => None,
        })
        .collect();
    ProfileComparison {
        slices,
        x_over_length: (0..slices)
            .map(|i| (i as f64 + 0.5) / slices as f64)
            .collect(),
        runs: profiles,
        difference,
        missing: runs.iter().map(|r| r.as_ref().err().cloned()).collect(),
    }
}

/// Overlay charts of the runs that have records (the others are named in the titles' runs
/// list by their absence): σ(x) with counting-noise bars, c_out/c_in against injected pore
/// volumes, and k/k0 against injected pore volumes. Each chart is (file stem, chart).
pub fn overlay_charts(
    runs: &[Result<&Records, String>],
    names: &[String],
    profiles: &ProfileComparison,
    effluent_bins: usize,
) -> Vec<(&'static str, Chart)> {
    let label = |i: usize| format!("{}: {}", run_label(i), names[i]);
    let mut sigma = Vec::new();
    let mut effluent = Vec::new();
    let mut k = Vec::new();
    for (i, r) in runs.iter().enumerate() {
        let Ok(r) = r else { continue };
        if let Some(p) = &profiles.runs[i] {
            let mut s = Series::new(
                label(i),
                profiles
                    .x_over_length
                    .iter()
                    .zip(&p.sigma)
                    .map(|(&x, &s)| (x * r.sample.length_m * 1e3, s))
                    .collect(),
                Mark::LineAndPoints,
            );
            s.y_range = p
                .sigma
                .iter()
                .zip(&p.noise)
                .map(|(s, n)| (s - n, s + n))
                .collect();
            sigma.push(s);
        }
        let t_end = r.intervals.last().map(|x| x.time_s).unwrap_or(0.0);
        let bins = effluent_history(&r.events, &r.sample, t_end, effluent_bins);
        effluent.push(Series::new(
            label(i),
            bins.iter()
                .filter_map(|b| Some((0.5 * (b.pv_from + b.pv_to), b.ratio?)))
                .collect(),
            Mark::LineAndPoints,
        ));
        let k0 = r.sample.clean_permeability_m2;
        k.push(Series::new(
            label(i),
            std::iter::once((0.0, 1.0))
                .chain(
                    r.intervals
                        .iter()
                        .map(|x| (x.pore_volumes, x.permeability_m2 / k0)),
                )
                .collect(),
            Mark::Line,
        ));
    }
    let chart = |title: &str, x: &str, y: &str, series, legend_at| Chart {
        title: title.into(),
        x_label: x.into(),
        y_label: y.into(),
        series,
        log_x: false,
        log_y: false,
        legend_at,
    };
    let mut out = Vec::new();
    if !sigma.is_empty() {
        out.push((
            "retention_profile",
            chart(
                "retention profile σ(x), bars: counting noise σ/√N",
                "distance from the inlet, mm",
                "σ (retained volume / bulk volume)",
                sigma,
                Corner::UpperRight,
            ),
        ));
        out.push((
            "effluent",
            chart(
                "effluent history",
                "pore volumes injected",
                "c_out / c_in",
                effluent,
                Corner::UpperLeft,
            ),
        ));
        out.push((
            "permeability",
            chart(
                "permeability during the run",
                "pore volumes injected",
                "k / k0",
                k,
                Corner::LowerLeft,
            ),
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::post::records::FateRecord;

    fn records(xs: &[f64]) -> Records {
        let events = xs
            .iter()
            .enumerate()
            .map(|(i, &x)| EventRow {
                id: i as u64,
                diameter: 1e-5,
                injected_s: 0.0,
                injected_position: None,
                fate: FateRecord::Retained {
                    time: 1.0,
                    position: [x, 0.0, 0.0],
                    mechanism: crate::native::dem::Mechanism::Straining,
                },
            })
            .collect();
        Records {
            sample: SampleInfo {
                name: "s".into(),
                axis: crate::geom::Axis::X,
                length_m: 1.0,
                cross_section_m2: 1.0,
                voxel_size_m: 0.1,
                porosity: 0.5,
                darcy_velocity_m_s: 1.0,
                concentration: 0.01,
                pore_volume_time_s: 0.5,
                planned_pore_volumes: 1.0,
                clean_permeability_m2: 1.0,
                plan_sha256: None,
            },
            events,
            intervals: Vec::new(),
        }
    }

    #[test]
    fn the_profile_difference_is_scaled_by_counting_noise() {
        // Two slices of 0.5 m³; A has 4 + 1 particles, B has 1 + 1.
        let a = records(&[0.1, 0.2, 0.3, 0.4, 0.9]);
        let b = records(&[0.1, 0.9]);
        let v = std::f64::consts::PI / 6.0 * 1e-15 / 0.5;
        let c = compare_profiles(&[Ok(&a), Ok(&b)], 2);
        let pa = c.runs[0].as_ref().unwrap();
        assert_eq!(pa.retained, vec![4, 1]);
        assert!((pa.sigma[0] - 4.0 * v).abs() < 1e-30);
        // σ/√N = √N v
        assert!((pa.noise[0] - 2.0 * v).abs() < 1e-30);
        let d = c.difference[1].as_ref().unwrap();
        // Slice 0: Δ = −3v, var = 4v² + v²; slice 1: Δ = 0, var = 2v².
        assert!((d.l2 / v - 3.0).abs() < 1e-12);
        assert!((d.l2_noise / v - 7f64.sqrt()).abs() < 1e-12);
        assert!((d.chi2 - 9.0 / 5.0).abs() < 1e-12);
        assert_eq!(d.dof, 2);
        assert!(c.difference[0].is_none());
        // Identical records: no difference.
        let same = compare_profiles(&[Ok(&a), Ok(&a)], 2);
        let d = same.difference[1].as_ref().unwrap();
        assert_eq!((d.l2, d.chi2), (0.0, 0.0));
        // A run without records is reported, not compared.
        let miss = compare_profiles(&[Ok(&a), Err("flow-only run".into())], 2);
        assert!(miss.runs[1].is_none() && miss.difference[1].is_none());
        assert_eq!(miss.missing[1].as_deref(), Some("flow-only run"));
    }
}
