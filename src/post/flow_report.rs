//! `report.md` of a flow-only run: the permeability per axis with its estimated discretisation
//! error, the diagonal of the permeability tensor's anisotropy, and how the flow was solved.

use serde::Serialize;

/// One solved axis, as the report shows it.
#[derive(Clone, Debug)]
pub struct AxisRow {
    pub axis: String,
    pub k_m2: f64,
    pub k_md: f64,
    /// Estimated relative discretisation error and its band (None: not estimated, with why).
    pub error: Result<(f64, [f64; 2]), String>,
    /// Flow cells across the narrowest percolating throat.
    pub throat_cells: Option<f64>,
    pub solver: String,
    pub iterations: usize,
    pub time_s: f64,
}

/// Ratios of the diagonal permeabilities (k_i / k_j for every solved pair, i before j in x, y,
/// z order) and the largest over the smallest.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Anisotropy {
    pub ratios: Vec<(String, f64)>,
    pub max_over_min: f64,
}

/// The anisotropy of two or more solved axes (None for one).
pub fn anisotropy(axes: &[(String, f64)]) -> Option<Anisotropy> {
    if axes.len() < 2 {
        return None;
    }
    let mut ratios = Vec::new();
    for (i, (a, ka)) in axes.iter().enumerate() {
        for (b, kb) in &axes[i + 1..] {
            ratios.push((format!("{a}/{b}"), ka / kb));
        }
    }
    let max = axes.iter().map(|a| a.1).fold(f64::NEG_INFINITY, f64::max);
    let min = axes.iter().map(|a| a.1).fold(f64::INFINITY, f64::min);
    Some(Anisotropy {
        ratios,
        max_over_min: max / min,
    })
}

/// The page, in Markdown.
pub fn flow_report_markdown(name: &str, porosity: f64, rows: &[AxisRow], method: &str) -> String {
    let mut s = format!("# {name}: permeability\n\nPorosity {porosity:.4}.\n\n");
    s.push_str("| axis | k (m²) | k (mD) | estimated discretisation error | cells across the narrowest throat | solver | iterations | time (s) |\n");
    s.push_str("|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        let err = match &r.error {
            Ok((e, b)) => format!(
                "{:+.1} % ({:+.1} to {:+.1} %)",
                100.0 * e,
                100.0 * b[0],
                100.0 * b[1]
            ),
            Err(why) => format!("— ({why})"),
        };
        let cells = r
            .throat_cells
            .map(|c| format!("{c:.1}"))
            .unwrap_or_else(|| "—".into());
        s.push_str(&format!(
            "| {} | {:.4e} | {:.1} | {} | {} | {} | {} | {:.1} |\n",
            r.axis, r.k_m2, r.k_md, err, cells, r.solver, r.iterations, r.time_s
        ));
    }
    let ks: Vec<(String, f64)> = rows.iter().map(|r| (r.axis.clone(), r.k_m2)).collect();
    if let Some(a) = anisotropy(&ks) {
        let parts: Vec<String> = a
            .ratios
            .iter()
            .map(|(n, v)| format!("k_{} = {v:.3}", n.replace('/', "/k_")))
            .collect();
        s.push_str(&format!(
            "\nAnisotropy of the diagonal: {}; largest over smallest {:.3}.\n",
            parts.join(", "),
            a.max_over_min
        ));
    }
    if !method.is_empty() {
        s.push_str(&format!(
            "\nThe discretisation error is k with this run's discretisation against the converged k of the same voxel geometry, estimated on probe sub-volumes ({method}). A positive error means k is too high.\n"
        ));
    }
    s
}

#[cfg(test)]
mod unit {
    use super::*;

    #[test]
    fn anisotropy_ratios_of_three_axes() {
        let a = anisotropy(&[("x".into(), 2.0), ("y".into(), 1.0), ("z".into(), 4.0)]).unwrap();
        assert_eq!(
            a.ratios,
            vec![
                ("x/y".into(), 2.0),
                ("x/z".into(), 0.5),
                ("y/z".into(), 0.25)
            ]
        );
        assert_eq!(a.max_over_min, 4.0);
        assert_eq!(anisotropy(&[("x".into(), 2.0)]), None);
    }

    #[test]
    fn the_page_lists_every_axis_with_its_error() {
        let row = |axis: &str, k: f64, e: Result<(f64, [f64; 2]), String>| AxisRow {
            axis: axis.into(),
            k_m2: k,
            k_md: k / 9.869233e-16,
            error: e,
            throat_cells: Some(3.9),
            solver: "native".into(),
            iterations: 40,
            time_s: 1.0,
        };
        let md = flow_report_markdown(
            "b",
            0.2,
            &[
                row("x", 2e-12, Ok((0.031, [0.005, 0.07]))),
                row("y", 1e-12, Err("flow.resolution_probes is 0".into())),
            ],
            "3 probes",
        );
        assert!(
            md.contains("| x | 2.0000e-12 | 2026.5 | +3.1 % (+0.5 to +7.0 %) | 3.9 |"),
            "{md}"
        );
        assert!(md.contains("— (flow.resolution_probes is 0)"), "{md}");
        assert!(
            md.contains("k_x/k_y = 2.000; largest over smallest 2.000."),
            "{md}"
        );
    }
}
