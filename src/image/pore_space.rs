//! `PoreSpace`: the analysed pore space of a sample for one flow axis (cluster, distances, sizes).
//!
//! [`PoreSpace::analyse`] labels the face-connected pore components once (run-length union-find,
//! see `components`), splits the porosity by connectivity along every axis, keeps the cluster that
//! percolates along the flow axis as the fluid domain, computes one exact Euclidean distance
//! transform and from it the pore distance field with the side walls of the flow axis.
//!
//! Two percolation diameters exist, on purpose: [`PoreAnalysis`] (what `inspect`, `plan` and
//! `run` report) takes it on the pore surface the flow and the particles' walls use, refined
//! (`surface_percolation`): the straining threshold. [`PoreSpace`] takes it on the image's own
//! voxels from the distance transform it already has (a lower bound, about a voxel low on real
//! rock), for the clogging loop, which re-analyses the painted pore space every flow update.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::geom::{unlinear, Axis, Dims};
use crate::image::components::{ComponentInfo, MaskError, PorosityStats, RunLabels};
use crate::image::distance::pore_squared_distance;
use crate::image::distance::Outside;
use crate::image::percolation::{percolation_diameter_from, PercolationDiameter};
use crate::image::surface_percolation::{surface_percolation, surface_refine, PoreSurface};
use crate::image::voxel::PoreMask;

/// Why a pore space cannot be analysed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PoreSpaceError {
    #[error(transparent)]
    Mask(#[from] MaskError),
    #[error("image has no pore voxels (pore_label or threshold selects nothing)")]
    NoPore,
    /// `detail` says what the largest cluster touches and which other axes percolate.
    #[error("pore space does not percolate along {axis}: {detail}")]
    NotPercolating { axis: Axis, detail: String },
}

/// One value per axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PerAxis<T> {
    pub x: T,
    pub y: T,
    pub z: T,
}

impl<T> PerAxis<T> {
    pub fn from_fn(mut f: impl FnMut(Axis) -> T) -> Self {
        PerAxis {
            x: f(Axis::X),
            y: f(Axis::Y),
            z: f(Axis::Z),
        }
    }

    pub fn get(&self, axis: Axis) -> &T {
        match axis {
            Axis::X => &self.x,
            Axis::Y => &self.y,
            Axis::Z => &self.z,
        }
    }

    pub fn map<U>(&self, mut f: impl FnMut(&T) -> U) -> PerAxis<U> {
        PerAxis {
            x: f(&self.x),
            y: f(&self.y),
            z: f(&self.z),
        }
    }
}

/// The analysed pore space for one flow axis.
#[derive(Clone, Debug)]
pub struct PoreSpace {
    pub flow_axis: Axis,
    pub dims: Dims,
    /// Voxel edge, m.
    pub voxel_size: f64,
    /// The pore voxels connected to both the inlet and the outlet face of the flow axis.
    pub fluid: PoreMask,
    /// Distance (voxel units) from each pore voxel centre of the input mask (isolated pores
    /// included) to the nearest solid voxel centre, with a solid layer just outside the four faces
    /// parallel to the flow axis (`Outside::FeatureOnSides(flow_axis)`); 0 in solid voxels.
    pub distance: Vec<f32>,
    /// Porosity split by connectivity along each axis.
    pub stats: PerAxis<PorosityStats>,
    /// Percolation diameter of the image's voxels along each axis (`None` where the axis does
    /// not percolate): a lower bound of the straining threshold ([`PoreAnalysis`] has that).
    pub percolation: PerAxis<Option<PercolationDiameter>>,
    /// Number of face-connected pore components.
    pub component_count: usize,
}

/// The JSON-ready summary of a [`PoreSpace`]; porosities are fractions of the image volume.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoreSpaceSummary {
    pub dims: Dims,
    pub voxel_size_m: f64,
    pub flow_axis: Axis,
    pub porosity: f64,
    /// Percolating along the flow axis.
    pub connected_porosity: f64,
    /// Components touching neither the inlet nor the outlet face of the flow axis.
    pub isolated_porosity: f64,
    /// Components touching exactly one of them.
    pub dead_end_porosity: f64,
    pub percolating: PerAxis<bool>,
    pub percolation_diameter_m: PerAxis<Option<f64>>,
    pub percolation_diameter_voxels: PerAxis<Option<f64>>,
}

/// What every flow axis of a sample shares: one labelling of the pore components (kept, run
/// length encoded), the porosity split along every axis, and the straining threshold along
/// every axis: the percolation diameter of each axis's percolating cluster bounded by the pore
/// surface, on its staircase `surface_refine` times finer (`surface_percolation`; clusters that
/// are the same for several axes are transformed once). A run along all three axes analyses once
/// and takes each axis's percolating cluster from it ([`PoreAnalysis::fluid`]).
pub struct PoreAnalysis {
    dims: Dims,
    voxel_size: f64,
    labels: RunLabels,
    stats: PerAxis<PorosityStats>,
    percolation: PerAxis<Option<PercolationDiameter>>,
    surface: PoreSurface,
    refine: usize,
}

impl PoreAnalysis {
    /// Labels `mask` and takes the percolation diameters on `surface`. Errors: an inconsistent
    /// mask, or no pore voxels.
    pub fn new(mask: &PoreMask, surface: PoreSurface) -> Result<PoreAnalysis, PoreSpaceError> {
        Self::along(mask, surface, &Axis::ALL)
    }

    /// As [`PoreAnalysis::new`], with the percolation diameters taken along `axes` only (`None`
    /// along the others; the porosity split is along all three): a run flows along its own axes,
    /// and on a 200³ image each axis's sweep of the 3× staircase costs about as much as the
    /// staircase and its distance transform.
    pub fn along(
        mask: &PoreMask,
        surface: PoreSurface,
        axes: &[Axis],
    ) -> Result<PoreAnalysis, PoreSpaceError> {
        let labels = RunLabels::new(mask)?;
        if labels.components().is_empty() {
            return Err(PoreSpaceError::NoPore);
        }
        let stats = PerAxis::from_fn(|a| labels.stats(a));
        let refine = surface_refine(mask.dims);
        let percolating: Vec<Axis> = Axis::ALL
            .into_iter()
            .filter(|&a| axes.contains(&a) && stats.get(a).connected_porosity > 0.0)
            .collect();
        // (cluster, its diameters along every percolating axis)
        let mut done: Vec<(Vec<bool>, [Option<PercolationDiameter>; 3])> = Vec::new();
        let mut percolation = PerAxis::from_fn(|_| None);
        for &a in &percolating {
            let cluster = labels.select(|c| c.spans(a));
            let at = match done.iter().position(|(c, _)| *c == cluster) {
                Some(at) => at,
                None => {
                    let fluid = PoreMask::new(mask.dims, mask.voxel_size, cluster.clone());
                    let p = surface_percolation(&fluid, surface, refine, &percolating)?;
                    done.push((cluster, p.diameters));
                    done.len() - 1
                }
            };
            let p = done[at].1[a.index()];
            match a {
                Axis::X => percolation.x = p,
                Axis::Y => percolation.y = p,
                Axis::Z => percolation.z = p,
            }
        }
        Ok(PoreAnalysis {
            dims: mask.dims,
            voxel_size: mask.voxel_size,
            labels,
            stats,
            percolation,
            surface,
            refine,
        })
    }

    /// The surface the percolation diameters were taken on, and its refinement.
    pub fn surface(&self) -> (PoreSurface, usize) {
        (self.surface, self.refine)
    }

    /// The pore voxels connected to both the inlet and the outlet face of `axis`, or why there
    /// are none.
    pub fn fluid(&self, axis: Axis) -> Result<PoreMask, PoreSpaceError> {
        if self.stats.get(axis).connected_porosity == 0.0 {
            return Err(not_percolating(&self.labels, &self.stats, axis));
        }
        Ok(PoreMask::new(
            self.dims,
            self.voxel_size,
            self.labels.select(|c| c.spans(axis)),
        ))
    }

    /// Porosity split by connectivity along each axis.
    pub fn stats(&self) -> &PerAxis<PorosityStats> {
        &self.stats
    }

    /// Percolation diameter along each axis (`None` where the axis does not percolate).
    pub fn percolation(&self) -> &PerAxis<Option<PercolationDiameter>> {
        &self.percolation
    }

    /// The summary for flow along `axis` (the same as [`PoreSpace::summary`]).
    pub fn summary(&self, axis: Axis) -> PoreSpaceSummary {
        summary_of(
            self.dims,
            self.voxel_size,
            axis,
            &self.stats,
            &self.percolation,
        )
    }
}

impl PoreSpace {
    /// The pore voxels of `mask` connected to both the inlet and the outlet face of `axis` (the
    /// [`PoreSpace::fluid`] of [`PoreSpace::analyse`] without its distance transform and
    /// percolation sweeps: what the clogging loop re-solves in), or why there are none.
    pub fn percolating_fluid(mask: &PoreMask, axis: Axis) -> Result<PoreMask, PoreSpaceError> {
        let labels = RunLabels::new(mask)?;
        if labels.components().is_empty() {
            return Err(PoreSpaceError::NoPore);
        }
        if !labels.components().iter().any(|c| c.spans(axis)) {
            let stats = PerAxis::from_fn(|a| labels.stats(a));
            return Err(not_percolating(&labels, &stats, axis));
        }
        Ok(PoreMask::new(
            mask.dims,
            mask.voxel_size,
            labels.select(|c| c.spans(axis)),
        ))
    }

    /// Analyses `mask` for flow along `axis`. Errors: an inconsistent mask, no pore voxels, or a
    /// pore space that does not percolate along `axis`.
    pub fn analyse(mask: &PoreMask, axis: Axis) -> Result<PoreSpace, PoreSpaceError> {
        let labels = RunLabels::new(mask)?;
        if labels.components().is_empty() {
            return Err(PoreSpaceError::NoPore);
        }
        let stats = PerAxis::from_fn(|a| labels.stats(a));
        if stats.get(axis).connected_porosity == 0.0 {
            return Err(not_percolating(&labels, &stats, axis));
        }
        let mut sq = pore_squared_distance(mask, Outside::Open)?;
        let mut percolation = PerAxis::from_fn(|_| None);
        for a in Axis::ALL {
            if stats.get(a).connected_porosity > 0.0 {
                let p = percolation_diameter_from(mask, &sq, a)?;
                match a {
                    Axis::X => percolation.x = p,
                    Axis::Y => percolation.y = p,
                    Axis::Z => percolation.z = p,
                }
            }
        }
        let fluid = PoreMask::new(mask.dims, mask.voxel_size, labels.select(|c| c.spans(axis)));
        let component_count = labels.components().len();
        drop(labels);
        // Open-boundary squared distance -> distance with the side walls of the flow axis.
        let dims = mask.dims;
        let ai = axis.index();
        let nx = dims[0];
        sq.par_chunks_mut(nx).enumerate().for_each(|(row, line)| {
            let c = unlinear(dims, row * nx);
            let mut wall = f32::INFINITY;
            for t in [1usize, 2] {
                if t != ai {
                    let w = (c[t] + 1).min(dims[t] - c[t]) as f32;
                    wall = wall.min(w * w);
                }
            }
            for (i, v) in line.iter_mut().enumerate() {
                let mut w = wall;
                if ai != 0 {
                    let wx = (i + 1).min(nx - i) as f32;
                    w = w.min(wx * wx);
                }
                *v = v.min(w).sqrt();
            }
        });
        Ok(PoreSpace {
            flow_axis: axis,
            dims,
            voxel_size: mask.voxel_size,
            fluid,
            distance: sq,
            stats,
            percolation,
            component_count,
        })
    }

    /// The serialisable summary.
    pub fn summary(&self) -> PoreSpaceSummary {
        summary_of(
            self.dims,
            self.voxel_size,
            self.flow_axis,
            &self.stats,
            &self.percolation,
        )
    }
}

fn summary_of(
    dims: Dims,
    voxel_size: f64,
    axis: Axis,
    stats: &PerAxis<PorosityStats>,
    percolation: &PerAxis<Option<PercolationDiameter>>,
) -> PoreSpaceSummary {
    let s = stats.get(axis);
    PoreSpaceSummary {
        dims,
        voxel_size_m: voxel_size,
        flow_axis: axis,
        porosity: s.porosity,
        connected_porosity: s.connected_porosity,
        isolated_porosity: s.isolated_porosity,
        dead_end_porosity: s.dead_end_porosity,
        percolating: stats.map(|s| s.connected_porosity > 0.0),
        percolation_diameter_m: percolation.map(|p| p.map(|p| p.diameter_m)),
        percolation_diameter_voxels: percolation.map(|p| p.map(|p| p.diameter_voxels)),
    }
}

fn not_percolating(
    labels: &RunLabels,
    stats: &PerAxis<PorosityStats>,
    axis: Axis,
) -> PoreSpaceError {
    let comps = labels.components();
    let total: usize = labels.dims().iter().product();
    let largest: &ComponentInfo = match labels.largest() {
        Some(c) => &comps[c],
        None => return PoreSpaceError::NoPore,
    };
    let last = labels.dims()[axis.index()].saturating_sub(1);
    let inlet = format!("the inlet face ({axis} = 0)");
    let outlet = format!("the outlet face ({axis} = {last})");
    let touches = match (largest.touches_inlet(axis), largest.touches_outlet(axis)) {
        (true, false) => format!("touches {inlet} but not {outlet}"),
        (false, true) => format!("touches {outlet} but not {inlet}"),
        _ => format!("touches neither {inlet} nor {outlet}"),
    };
    let others: Vec<String> = Axis::ALL
        .iter()
        .filter(|&&a| a != axis && stats.get(a).connected_porosity > 0.0)
        .map(|&a| {
            format!(
                "{a} (connected porosity {:.4})",
                stats.get(a).connected_porosity
            )
        })
        .collect();
    let along = if others.is_empty() {
        "no axis".to_string()
    } else {
        others.join(" and ")
    };
    PoreSpaceError::NotPercolating {
        axis,
        detail: format!(
            "the largest pore cluster ({} voxels, porosity {:.4}) {touches}; the pore space \
             percolates along {along}",
            largest.voxels,
            largest.voxels as f64 / total.max(1) as f64
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{linear, volume};
    use crate::image::distance::pore_distance;
    use crate::image::synthetic::square_duct;

    #[test]
    fn errors_have_exact_messages() {
        let m = PoreMask::new([4, 4, 4], 1e-6, vec![false; 64]);
        let e = PoreSpace::analyse(&m, Axis::X).unwrap_err();
        assert_eq!(
            e.to_string(),
            "image has no pore voxels (pore_label or threshold selects nothing)"
        );
        // A duct along x that is closed at x = 9: percolates along no axis.
        let mut d = square_duct(3, 10, 1e-6).unwrap();
        for j in 0..5 {
            for k in 0..5 {
                d.pore[linear(d.dims, 9, j, k)] = false;
            }
        }
        let e = PoreSpace::analyse(&d, Axis::X).unwrap_err();
        assert_eq!(
            e.to_string(),
            "pore space does not percolate along x: the largest pore cluster (81 voxels, \
             porosity 0.3240) touches the inlet face (x = 0) but not the outlet face (x = 9); \
             the pore space percolates along no axis"
        );
        // A y-z slab of pore at x = 2 (and solid elsewhere): percolates along y and z only.
        let dims = [5, 4, 6];
        let pore: Vec<bool> = (0..volume(dims))
            .map(|n| unlinear(dims, n)[0] == 2)
            .collect();
        let m = PoreMask::new(dims, 1e-6, pore);
        let e = PoreSpace::analyse(&m, Axis::X).unwrap_err();
        assert_eq!(
            e.to_string(),
            "pore space does not percolate along x: the largest pore cluster (24 voxels, \
             porosity 0.2000) touches neither the inlet face (x = 0) nor the outlet face \
             (x = 4); the pore space percolates along y (connected porosity 0.2000) and z \
             (connected porosity 0.2000)"
        );
        let bad = PoreMask {
            dims,
            voxel_size: 1.0,
            pore: vec![],
            surface: None,
        };
        assert_eq!(
            PoreSpace::analyse(&bad, Axis::X).unwrap_err().to_string(),
            "pore mask has 0 voxels but its dims [5, 4, 6] need 120"
        );
    }

    #[test]
    fn duct_pore_space() {
        let d = square_duct(5, 12, 2e-6).unwrap();
        let ps = PoreSpace::analyse(&d, Axis::X).unwrap();
        let s = ps.summary();
        assert_eq!(s.connected_porosity, 25.0 / 49.0);
        assert_eq!(s.percolation_diameter_voxels.x, Some(5.0));
        assert!((s.percolation_diameter_m.x.unwrap() - 10e-6).abs() < 1e-18);
        assert_eq!(
            s.percolating,
            PerAxis {
                x: true,
                y: false,
                z: false
            }
        );
        assert_eq!(s.percolation_diameter_m.y, None);
        assert_eq!(ps.fluid.pore, d.pore);
        let want = pore_distance(&d, Outside::FeatureOnSides(Axis::X)).unwrap();
        assert_eq!(ps.distance, want);
        let json = serde_json::to_string(&s).unwrap();
        assert!(json.contains("\"percolating\":{\"x\":true,\"y\":false,\"z\":false}"));
        let back: PoreSpaceSummary = serde_json::from_str(&json).unwrap();
        assert_eq!(back.percolating, s.percolating);
        assert_eq!(
            back.percolation_diameter_voxels,
            s.percolation_diameter_voxels
        );
        assert!((back.percolation_diameter_m.x.unwrap() - 10e-6).abs() < 1e-18);
    }

    #[test]
    fn distance_field_uses_side_walls_of_the_flow_axis() {
        let m = PoreMask::new([6, 5, 7], 1.0, vec![true; 210]);
        for axis in Axis::ALL {
            let ps = PoreSpace::analyse(&m, axis).unwrap();
            let want = pore_distance(&m, Outside::FeatureOnSides(axis)).unwrap();
            assert_eq!(ps.distance, want);
        }
    }

    #[test]
    fn the_clogging_loops_fluid_is_the_analysed_one() {
        // a duct along x with a dead-end branch and an isolated pore
        let mut d = square_duct(3, 10, 1e-6).unwrap();
        d.pore[linear(d.dims, 4, 0, 2)] = true;
        d.pore[linear(d.dims, 7, 4, 4)] = true;
        let fluid = PoreSpace::percolating_fluid(&d, Axis::X).unwrap();
        assert_eq!(
            fluid.pore,
            PoreSpace::analyse(&d, Axis::X).unwrap().fluid.pore
        );
        assert_eq!(fluid.pore.iter().filter(|&&p| p).count(), 91);
        for axis in [Axis::Y, Axis::Z] {
            assert_eq!(
                PoreSpace::percolating_fluid(&d, axis)
                    .unwrap_err()
                    .to_string(),
                PoreSpace::analyse(&d, axis).unwrap_err().to_string()
            );
        }
    }

    #[test]
    fn an_analysis_along_one_axis_leaves_the_others_untaken() {
        let m = PoreMask::new([8, 8, 8], 1e-6, vec![true; 512]);
        let surface = PoreSurface::Voxels;
        let all = PoreAnalysis::new(&m, surface).unwrap();
        let x = PoreAnalysis::along(&m, surface, &[Axis::X]).unwrap();
        assert_eq!(x.percolation().x, all.percolation().x);
        assert!(all.percolation().y.is_some());
        assert_eq!(x.percolation().y, None);
        assert_eq!(x.percolation().z, None);
        let s = x.summary(Axis::X);
        assert_eq!(
            s.percolating,
            PerAxis {
                x: true,
                y: true,
                z: true
            }
        );
        assert_eq!(s.connected_porosity, 1.0);
    }
}
