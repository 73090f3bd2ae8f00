//! What `poretrap inspect` and `poretrap check` report about a pore mask: porosity, clusters,
//! percolation and percolation diameters on every axis, optionally pore sizes.

use crate::geom::Axis;
use crate::image::pore_size::{pore_size_distribution, PoreSizeDistribution, PoreSizeOptions};
use crate::image::pore_space::{PerAxis, PoreAnalysis};
use crate::image::surface_percolation::PoreSurface;
use crate::image::voxel::PoreMask;
use crate::progress::Stage;
use anyhow::Result;
use serde::Serialize;

/// The report; lengths in m are `None` when the voxel size is unknown.
#[derive(Clone, Debug, Serialize)]
pub struct InspectReport {
    pub dims: [usize; 3],
    pub voxel_size_m: Option<f64>,
    pub porosity: f64,
    /// The axis the connectivity split refers to.
    pub flow_axis: Axis,
    /// Pore volume in the cluster(s) joining the inlet and outlet faces of `flow_axis`.
    pub connected_porosity: f64,
    pub isolated_porosity: f64,
    pub dead_end_porosity: f64,
    /// Connected porosity along each axis.
    pub connected_porosity_by_axis: PerAxis<f64>,
    pub percolating: PerAxis<bool>,
    /// Largest sphere that crosses the sample from inlet to outlet face, per axis, bounded by
    /// `percolation_surface` (the straining threshold the particles meet).
    pub percolation_diameter_m: PerAxis<Option<f64>>,
    pub percolation_diameter_voxels: PerAxis<Option<f64>>,
    /// The surface the percolation diameters were taken on.
    pub percolation_surface: PoreSurface,
    /// Its staircase was this many times finer than the image.
    pub percolation_refine: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pore_size: Option<PoreSizeDistribution>,
    /// Wall time per stage, s.
    pub timings_s: Timings,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct Timings {
    pub analysis: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pore_size: Option<f64>,
}

/// Analyse `mask`, with percolation diameters on `surface`; `voxel_size_known` false prints
/// lengths in voxels only.
pub fn inspect(
    mask: &PoreMask,
    surface: PoreSurface,
    flow_axis: Axis,
    voxel_size_known: bool,
    with_pore_size: bool,
) -> Result<InspectReport> {
    let stage = Stage::start("pore-space analysis");
    // One labelling gives every axis's porosity split, and the surface's staircase the
    // percolation diameter of every axis that percolates, whichever axis was asked for.
    let space = PoreAnalysis::new(mask, surface)?;
    let (percolation_surface, percolation_refine) = space.surface();
    let stats = *space.stats();
    let here = stats.get(flow_axis);
    let length = |v: Option<f64>| if voxel_size_known { v } else { None };
    let percolation = space.percolation();
    let (diam_m, diam_vox) = (
        percolation.map(|p| length(p.map(|p| p.diameter_m))),
        percolation.map(|p| p.map(|p| p.diameter_voxels)),
    );
    drop(space);
    let analysis = stage.finish();
    let mut timings = Timings {
        analysis,
        pore_size: None,
    };
    let pore_size = if with_pore_size {
        let stage = Stage::start("pore sizes (local thickness)");
        let mut psd = pore_size_distribution(mask, PoreSizeOptions::default())?;
        timings.pore_size = Some(stage.finish());
        if !voxel_size_known {
            psd.bin_diameters_m.clear();
            psd.mean_diameter_m = f64::NAN;
            psd.median_diameter_m = f64::NAN;
        }
        Some(psd)
    } else {
        None
    };
    Ok(InspectReport {
        dims: mask.dims,
        voxel_size_m: voxel_size_known.then_some(mask.voxel_size),
        porosity: here.porosity,
        flow_axis,
        connected_porosity: here.connected_porosity,
        isolated_porosity: here.isolated_porosity,
        dead_end_porosity: here.dead_end_porosity,
        connected_porosity_by_axis: stats.map(|s| s.connected_porosity),
        percolating: stats.map(|s| s.connected_porosity > 0.0),
        percolation_diameter_m: diam_m,
        percolation_diameter_voxels: diam_vox,
        percolation_surface,
        percolation_refine,
        pore_size,
        timings_s: timings,
    })
}

/// A human-readable rendering.
pub fn render(report: &InspectReport) -> String {
    let mut s = String::new();
    let d = report.dims;
    match report.voxel_size_m {
        Some(v) => s.push_str(&format!(
            "image        {} x {} x {} voxels of {:.4} um\n",
            d[0],
            d[1],
            d[2],
            v * 1e6
        )),
        None => s.push_str(&format!(
            "image        {} x {} x {} voxels (voxel size unknown: lengths in voxels)\n",
            d[0], d[1], d[2]
        )),
    }
    s.push_str(&format!("porosity     {:.5}\n", report.porosity));
    s.push_str(&format!(
        "along {}      connected {:.5}, dead-end {:.5}, isolated {:.5}\n",
        report.flow_axis,
        report.connected_porosity,
        report.dead_end_porosity,
        report.isolated_porosity
    ));
    s.push_str("axis  percolates  connected   percolation diameter\n");
    for a in Axis::ALL {
        let diam = match (
            report.percolation_diameter_voxels.get(a),
            report.percolation_diameter_m.get(a),
        ) {
            (Some(v), Some(m)) => format!("{:.2} um ({v:.2} voxels)", m * 1e6),
            (Some(v), None) => format!("{v:.2} voxels"),
            _ => "-".to_string(),
        };
        s.push_str(&format!(
            "{:<5} {:<11} {:<11.5} {}\n",
            a.name(),
            if *report.percolating.get(a) {
                "yes"
            } else {
                "no"
            },
            report.connected_porosity_by_axis.get(a),
            diam
        ));
    }
    s.push_str(&format!(
        "             percolation diameters on {}, {}x finer than the image (the flow's surface and the particles' walls)\n",
        match report.percolation_surface {
            PoreSurface::Smoothed { sigma_voxels } =>
                format!("the smoothed pore surface (sigma {sigma_voxels} voxel)"),
            PoreSurface::Voxels => "the image's voxel faces".to_string(),
        },
        report.percolation_refine
    ));
    if let Some(p) = &report.pore_size {
        s.push_str(&format!(
            "pore size    mean {:.2} voxels, median {:.2} voxels (local thickness)\n",
            p.mean_diameter_voxels, p.median_diameter_voxels
        ));
    }
    s
}
