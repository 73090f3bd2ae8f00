//! What post-processing needs to know about the sample and the injection of a run, written by
//! the run as `sample.json` before the particles start (so an interrupted run has it too).

use crate::geom::Axis;
use serde::{Deserialize, Serialize};

/// The sample and the injection, SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampleInfo {
    /// Scene name from the manifest.
    pub name: String,
    /// Flow axis.
    pub axis: Axis,
    /// Sample length along the flow axis L, m.
    pub length_m: f64,
    /// Bulk cross-section normal to the flow axis A, m².
    pub cross_section_m2: f64,
    /// Voxel edge, m.
    pub voxel_size_m: f64,
    /// Porosity of the percolating pore space the particles move in, φ.
    pub porosity: f64,
    /// Darcy velocity of the constant-rate injection u, m/s.
    pub darcy_velocity_m_s: f64,
    /// Injected particle volume concentration c0.
    pub concentration: f64,
    /// Time to inject one pore volume φL/u, s.
    pub pore_volume_time_s: f64,
    /// Pore volumes the run was planned to inject.
    pub planned_pore_volumes: f64,
    /// Clean-bed permeability k0 along the axis, m².
    pub clean_permeability_m2: f64,
    /// SHA-256 (hex) of the plan.yaml of the run that wrote the records, so that `post`
    /// refuses records beside another run's plan. Absent in folders of older runs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plan_sha256: Option<String>,
}

impl SampleInfo {
    /// Bulk volume A·L, m³.
    pub fn bulk_volume(&self) -> f64 {
        self.cross_section_m2 * self.length_m
    }

    /// Parse sample.json text; `file` names it in messages.
    pub fn from_reader(reader: impl std::io::Read, file: &str) -> Result<Self, String> {
        let info: SampleInfo =
            serde_json::from_reader(reader).map_err(|e| format!("{file}: {e}"))?;
        let positive = [
            ("length_m", info.length_m),
            ("cross_section_m2", info.cross_section_m2),
            ("voxel_size_m", info.voxel_size_m),
            ("porosity", info.porosity),
            ("darcy_velocity_m_s", info.darcy_velocity_m_s),
            ("concentration", info.concentration),
            ("pore_volume_time_s", info.pore_volume_time_s),
            ("clean_permeability_m2", info.clean_permeability_m2),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!(
                    "{file}: {key}: expected a positive number, got {v}"
                ));
            }
        }
        Ok(info)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_info_round_trips_and_refuses_bad_values() {
        let info = SampleInfo {
            name: "s".into(),
            axis: Axis::X,
            length_m: 3.2e-4,
            cross_section_m2: 1e-7,
            voxel_size_m: 5e-6,
            porosity: 0.35,
            darcy_velocity_m_s: 1e-3,
            concentration: 0.02,
            pore_volume_time_s: 0.1136,
            planned_pore_volumes: 1.0,
            clean_permeability_m2: 6.3e-12,
            plan_sha256: None,
        };
        let text = serde_json::to_string(&info).unwrap();
        assert_eq!(
            SampleInfo::from_reader(text.as_bytes(), "sample.json").unwrap(),
            info
        );
        let bad = text.replace("\"porosity\":0.35", "\"porosity\":0.0");
        assert_eq!(
            SampleInfo::from_reader(bad.as_bytes(), "sample.json").unwrap_err(),
            "sample.json: porosity: expected a positive number, got 0"
        );
        assert_eq!(
            SampleInfo::from_reader(&b"{\"name\": \"s\""[..], "sample.json").unwrap_err(),
            "sample.json: EOF while parsing an object at line 1 column 12"
        );
    }
}
