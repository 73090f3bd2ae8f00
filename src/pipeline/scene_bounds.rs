//! Checks of a plan against its image, once the image is read (`check`, `plan` and `run` call
//! them before any solve): the flow grid fits the solver's indices, the particles fit the
//! sample and are resolved by its walls, the run injects at least one particle, and the
//! coupling intervals are a number a run can write. The manifest's own ranges (units, signs,
//! physical bounds of each key) are checked earlier, in `manifest::validate`.

use super::plan::Plan;
use crate::image::voxel::PoreMask;

/// The native solver indexes flow cells with u32.
const MAX_FLOW_CELLS: u64 = u32::MAX as u64;
/// Particles smaller than this fraction of a voxel are not resolved by the walls (the walls
/// are the voxel surface refined at most 8×) and would move by Brownian motion, which poretrap
/// does not model.
const MIN_DIAMETER_VOXELS: f64 = 0.01;
/// Every coupling interval writes a particle frame and a row of the interval table.
const MAX_INTERVALS: f64 = 100_000.0;

/// What is wrong with `plan` on `mask`, naming the manifest key and the numbers.
pub fn check_scene(plan: &Plan, mask: &PoreMask) -> Result<(), String> {
    let voxels: u64 = mask.dims.iter().map(|&n| n as u64).product();
    let refine = plan.flow.refine as u64;
    let cells = voxels
        .checked_mul(refine.pow(3))
        .filter(|&c| c <= MAX_FLOW_CELLS);
    if cells.is_none() {
        return Err(format!(
            "flow.refine: {refine} splits the {} x {} x {} image into {:.3e} flow cells; the native solver indexes at most {MAX_FLOW_CELLS} (u32): lower flow.refine or crop the image",
            mask.dims[0],
            mask.dims[1],
            mask.dims[2],
            voxels as f64 * (refine as f64).powi(3)
        ));
    }
    let Some(p) = &plan.particles else {
        return Ok(());
    };
    let h = mask.voxel_size;
    let axis = plan.flow.axes[0].index();
    let (d_min, d_max) = p.dem.diameter.range();
    let side = (0..3)
        .filter(|&b| b != axis)
        .map(|b| mask.dims[b] as f64 * h)
        .fold(f64::INFINITY, f64::min);
    if d_max >= side {
        return Err(format!(
            "particles.diameter: {d_max:.4e} m is not smaller than the sample's cross-section ({side:.4e} m on its short side, {} voxels of {h:.4e} m): no particle fits through the inlet face",
            (side / h).round()
        ));
    }
    if d_min < MIN_DIAMETER_VOXELS * h {
        return Err(format!(
            "particles.diameter: {d_min:.4e} m is {:.3e} of a voxel ({h:.4e} m); expected at least {MIN_DIAMETER_VOXELS} of a voxel: the particles' walls are the voxel surface refined at most 8 times, and particles this small move by Brownian motion, which poretrap does not model",
            d_min / h
        ));
    }
    // Particles injected over the run: c·u·A·t / V_p with t = PV·φL/u, i.e. c·φ·A·L·PV / V_p.
    let length = mask.dims[axis] as f64 * h;
    let area = voxels as f64 * h.powi(3) / length;
    let porosity = mask.porosity();
    let volume = p.dem.diameter.mean_volume();
    let expected = p.concentration * porosity * area * length * p.pore_volumes / volume;
    if expected.is_nan() || expected < 1.0 {
        return Err(format!(
            "particles: the run would inject {expected:.3e} particles (concentration {:e} x porosity {porosity:.4} x bulk volume {:.4e} m3 x {} pore volumes / particle volume {volume:.4e} m3); raise particles.concentration or coupling.pore_volumes, or take a larger sample",
            p.concentration,
            area * length,
            p.pore_volumes
        ));
    }
    if let Some(interval) = p.interval {
        let duration = p.pore_volumes * porosity * length / p.darcy_velocity;
        let intervals = duration / interval;
        if intervals > MAX_INTERVALS {
            return Err(format!(
                "coupling.interval: {interval:e} s cuts the run ({duration:.4e} s: {} pore volumes of {:.4e} s) into {intervals:.3e} coupling intervals, each writing a particle frame; expected at most {MAX_INTERVALS:e}: lengthen coupling.interval or leave it out (the default is 1/50 of a pore volume)",
                p.pore_volumes,
                porosity * length / p.darcy_velocity
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn plan(extra: &str) -> Plan {
        let text = format!(
            "version: 1\nname: b\nimage: {{ path: pack.raw, dims: [20, 10, 10], voxel_size: 5 um }}\n{extra}"
        );
        crate::manifest::from_str(&text, Path::new("m.yaml"))
            .unwrap()
            .plan
    }

    /// 20 x 10 x 10 voxels of 5 µm, half pore.
    fn mask() -> PoreMask {
        let pore = (0..2000).map(|i| i % 2 == 0).collect();
        PoreMask::new([20, 10, 10], 5e-6, pore)
    }

    #[test]
    fn scenes_that_cannot_run_are_refused_with_their_numbers() {
        assert_eq!(check_scene(&plan(""), &mask()), Ok(()));
        let ok = "particles: { diameter: 10 um, concentration: 1 % }\n";
        assert_eq!(check_scene(&plan(ok), &mask()), Ok(()));
        assert_eq!(
            check_scene(&plan("flow: { refine: 16 }\n"), &mask()),
            Ok(()),
            "2000 x 16³ = 8.2 M cells"
        );
        assert_eq!(
            check_scene(
                &plan("particles: { diameter: 60 um, concentration: 1 % }\n"),
                &mask()
            )
            .unwrap_err(),
            "particles.diameter: 6.0000e-5 m is not smaller than the sample's cross-section (5.0000e-5 m on its short side, 10 voxels of 5.0000e-6 m): no particle fits through the inlet face"
        );
        assert_eq!(
            check_scene(
                &plan("particles: { diameter: 10 nm, concentration: 1 % }\n"),
                &mask()
            )
            .unwrap_err(),
            "particles.diameter: 1.0000e-8 m is 2.000e-3 of a voxel (5.0000e-6 m); expected at least 0.01 of a voxel: the particles' walls are the voxel surface refined at most 8 times, and particles this small move by Brownian motion, which poretrap does not model"
        );
        assert_eq!(
            check_scene(
                &plan("particles: { diameter: 10 um, concentration: 1e-300 }\n"),
                &mask()
            )
            .unwrap_err(),
            "particles: the run would inject 2.387e-298 particles (concentration 1e-300 x porosity 0.5000 x bulk volume 2.5000e-13 m3 x 1 pore volumes / particle volume 5.2360e-16 m3); raise particles.concentration or coupling.pore_volumes, or take a larger sample"
        );
        assert_eq!(
            check_scene(
                &plan(&format!("{ok}coupling: {{ interval: 1 ns, pore_volumes: 10 }}\n")),
                &mask()
            )
            .unwrap_err(),
            "coupling.interval: 1e-9 s cuts the run (5.0000e0 s: 10 pore volumes of 5.0000e-1 s) into 5.000e9 coupling intervals, each writing a particle frame; expected at most 1e5: lengthen coupling.interval or leave it out (the default is 1/50 of a pore volume)"
        );
    }
}
