//! vtk/flow_<axis>.vti: the cell arrays `output.flow_fields` asks for (U, p, fluid), written z
//! slice by z slice from the solver's own field. The native field stays sparse: a slice of U or
//! p is filled from the fluid cells of that slice, so the run never holds a dense copy of any
//! array (a 400³ image would need 1.3 GB for U, p and fluid as Float32).

use super::flow_stage::{FlowOutcome, SolvedField};
use super::output::write_atomic_with;
use super::plan::{FlowFieldKind, OutputPlan, VtkCompression};
use crate::geom::unlinear;
use crate::image::voxel::PoreMask;
use crate::native::stokes::{FluidField, VelocitySampler};
use crate::post::vtk_field::{write_vti, Appended, CellArraySpec, VtiWritten};
use anyhow::{bail, Context, Result};
use std::path::Path;

/// zlib level of the .vti blocks: 1, the fastest. The zeros of the solid compress at any level
/// and the floats of the pore space hardly better at 6: U, p and fluid of a Berea 100³ crop
/// (z flow) take 3.44 MB at level 1 and 3.28 MB (−4.6 %) at 6, for 1.6 times the time.
pub const ZLIB_LEVEL: u32 = 1;

/// The fluid cells of a native field (positions in `FluidField::cells`) grouped by z slice,
/// ascending within a slice: a counting sort, 4 bytes per cell.
struct SliceIndex {
    /// `order[start[k]..start[k + 1]]` are the cells of slice k.
    start: Vec<usize>,
    order: Vec<u32>,
}

impl SliceIndex {
    fn new(field: &FluidField) -> Self {
        let slice_voxels = field.dims[0] * field.dims[1];
        let mut start = vec![0usize; field.dims[2] + 1];
        for &l in &field.cells {
            start[l as usize / slice_voxels + 1] += 1;
        }
        for k in 0..field.dims[2] {
            start[k + 1] += start[k];
        }
        let mut next = start.clone();
        let mut order = vec![0u32; field.cells.len()];
        for (n, &l) in field.cells.iter().enumerate() {
            let k = l as usize / slice_voxels;
            order[next[k]] = n as u32;
            next[k] += 1;
        }
        SliceIndex { start, order }
    }

    fn slice(&self, k: usize) -> &[u32] {
        &self.order[self.start[k]..self.start[k + 1]]
    }
}

/// What a slice of one array is filled from.
enum Source<'a> {
    /// Native U: the mean of the two MAC faces of each component (as
    /// `FluidField::cell_velocity`), through the sampler's face look-ups.
    NativeVelocity(&'a FluidField, VelocitySampler),
    NativePressure(&'a FluidField),
    Centres(&'a [[f32; 3]]),
    Fluid(&'a PoreMask),
}

/// Writes `path` (atomically) with the arrays of `output.flow_fields` that `flow`'s solver has
/// (OpenFOAM: no p), on `fluid`, the flow grid; `None` when there is none to write.
pub fn write_flow_vti(
    path: &Path,
    flow: &FlowOutcome,
    fluid: &PoreMask,
    output: &OutputPlan,
) -> Result<Option<VtiWritten>> {
    let dims = flow.dims;
    if fluid.dims != dims {
        bail!(
            "{}: the flow field's grid {:?} is not the pore mask's {:?}",
            path.display(),
            dims,
            fluid.dims
        );
    }
    let native = match &flow.field {
        SolvedField::Native(f) => Some(f.as_ref()),
        SolvedField::Centres(_) => None,
    };
    let index = native
        .filter(|_| {
            output
                .flow_fields
                .iter()
                .any(|k| matches!(k, FlowFieldKind::Velocity | FlowFieldKind::Pressure))
        })
        .map(SliceIndex::new);
    let mut specs = Vec::new();
    let mut sources = Vec::new();
    for kind in &output.flow_fields {
        let (name, components, source) = match (kind, &flow.field) {
            (FlowFieldKind::Velocity, SolvedField::Native(f)) => {
                ("U", 3, Source::NativeVelocity(f, f.sampler()))
            }
            (FlowFieldKind::Velocity, SolvedField::Centres(u)) => {
                if u.len() != fluid.pore.len() {
                    bail!(
                        "{}: {} velocities for {} voxels",
                        path.display(),
                        u.len(),
                        fluid.pore.len()
                    );
                }
                ("U", 3, Source::Centres(u))
            }
            (FlowFieldKind::Pressure, SolvedField::Native(f)) => {
                ("p", 1, Source::NativePressure(f))
            }
            (FlowFieldKind::Pressure, SolvedField::Centres(_)) => continue,
            (FlowFieldKind::Fluid, _) => ("fluid", 1, Source::Fluid(fluid)),
        };
        specs.push(CellArraySpec {
            name: name.into(),
            components,
        });
        sources.push(source);
    }
    if specs.is_empty() {
        return Ok(None);
    }
    let names: Vec<&str> = specs.iter().map(|s| s.name.as_str()).collect();
    let comment = format!(
        "poretrap {} flow along {}: cell arrays {} (U in m/s at voxel centres, p in Pa, fluid = 1 in the percolating pore voxels); spacing in m",
        flow.summary.solver,
        flow.summary.axis,
        names.join(", ")
    );
    let slice_voxels = dims[0] * dims[1];
    let mut fill = |a: usize, k: usize, out: &mut [f32]| {
        let base = k * slice_voxels;
        match &sources[a] {
            Source::NativeVelocity(f, s) => {
                let index = index.as_ref().expect("built for native U and p");
                for &n in index.slice(k) {
                    let l = f.cells[n as usize] as usize;
                    let p = unlinear(dims, l);
                    for c in 0..3 {
                        let mut hi = p;
                        hi[c] += 1;
                        out[3 * (l - base) + c] = (0.5 * (s.face(c, p) + s.face(c, hi))) as f32;
                    }
                }
            }
            Source::NativePressure(f) => {
                let index = index.as_ref().expect("built for native U and p");
                for &n in index.slice(k) {
                    let l = f.cells[n as usize] as usize;
                    out[l - base] = f.pressure[n as usize] as f32;
                }
            }
            Source::Centres(u) => {
                for (o, v) in out.chunks_exact_mut(3).zip(&u[base..base + slice_voxels]) {
                    o.copy_from_slice(v);
                }
            }
            Source::Fluid(m) => {
                for (o, &p) in out.iter_mut().zip(&m.pore[base..base + slice_voxels]) {
                    *o = f32::from(u8::from(p));
                }
            }
        }
    };
    let written = write_atomic_with(path, |w, dir| {
        let mut scratch;
        let appended = match output.vtk_compression {
            VtkCompression::None => Appended::Raw,
            VtkCompression::Zlib => {
                scratch = tempfile::tempfile_in(dir)
                    .with_context(|| format!("creating a scratch file in {}", dir.display()))?;
                Appended::Zlib {
                    level: ZLIB_LEVEL,
                    scratch: &mut scratch,
                }
            }
        };
        Ok(write_vti(
            w,
            dims,
            flow.voxel_size,
            &comment,
            &specs,
            appended,
            &mut fill,
        )?)
    })?;
    Ok(Some(written))
}

#[cfg(test)]
#[path = "flow_vti_tests.rs"]
mod tests;
