//! The particle time series for ParaView: a [`ParticleSolver`] wrapper that, after each
//! coupling interval, writes the particles in the sample (in flight and retained) as
//! vtk/particles/particles_NNNN.vtp, rewrites vtk/particles.pvd and events.csv, so that an
//! interrupted run leaves a readable series and records. The loop itself is unchanged.

use super::output::write_atomic;
use crate::coupling::{bytes, Balance, ParticleSnapshot, ParticleSolver, ParticleWork, SolvedFlow};
use crate::native::dem::{Mechanism, ParticleEvent, WallField};
use crate::post::vtk_polydata::{points, pvd, to_vtp_bytes, PointArray};
use anyhow::{Context, Result};
use std::path::PathBuf;

/// Mechanism as a number for VTK: 1 straining, 2 bridging, 3 deposition (0: in flight).
pub fn mechanism_code(m: Mechanism) -> f32 {
    match m {
        Mechanism::Straining => 1.0,
        Mechanism::Bridging => 2.0,
        Mechanism::Deposition => 3.0,
    }
}

/// The file of frame `k`, relative to vtk/.
fn frame_name(k: usize) -> String {
    format!("particles/particles_{k:04}.vtp")
}

pub struct FrameWriter<'a> {
    inner: &'a mut dyn ParticleSolver,
    /// The run folder.
    out: PathBuf,
    vtk_dir: PathBuf,
    time: f64,
    frames: Vec<(f64, String)>,
    /// The first write that failed (the trait's `advance` errors stop the loop; this keeps the
    /// message for the caller).
    error: Option<anyhow::Error>,
}

impl<'a> FrameWriter<'a> {
    /// `out`: the run folder (frames go into `out`/vtk).
    pub fn new(inner: &'a mut dyn ParticleSolver, out: PathBuf) -> Self {
        FrameWriter {
            inner,
            vtk_dir: out.join("vtk"),
            out,
            time: 0.0,
            frames: Vec::new(),
            error: None,
        }
    }

    /// A write error seen so far.
    pub fn error(&mut self) -> Option<anyhow::Error> {
        self.error.take()
    }

    fn write_frame(&mut self, particles: &[ParticleSnapshot]) -> Result<()> {
        let name = frame_name(self.frames.len());
        let pos: Vec<[f64; 3]> = particles.iter().map(|p| p.position).collect();
        let arrays = vec![
            PointArray {
                name: "diameter".into(),
                components: 1,
                values: particles.iter().map(|p| p.diameter as f32).collect(),
            },
            PointArray {
                name: "velocity".into(),
                components: 3,
                values: particles
                    .iter()
                    .flat_map(|p| p.velocity.map(|v| v as f32))
                    .collect(),
            },
            PointArray {
                name: "state".into(),
                components: 1,
                values: particles
                    .iter()
                    .map(|p| if p.retained.is_some() { 1.0 } else { 0.0 })
                    .collect(),
            },
            PointArray {
                name: "mechanism".into(),
                components: 1,
                values: particles
                    .iter()
                    .map(|p| p.retained.map(mechanism_code).unwrap_or(0.0))
                    .collect(),
            },
            PointArray {
                name: "id".into(),
                components: 1,
                values: particles.iter().map(|p| p.id as f32).collect(),
            },
        ];
        let title = format!(
            "poretrap particles at t = {:e} s: diameter m, velocity m/s, state 0 in flight 1 retained, mechanism 1 straining 2 bridging 3 deposition",
            self.time
        );
        let bytes = to_vtp_bytes(points(&title, &pos, arrays))
            .with_context(|| format!("encoding vtk/{name}"))?;
        write_atomic(&self.vtk_dir.join(&name), &bytes)?;
        self.frames.push((self.time, name));
        write_atomic(
            &self.vtk_dir.join("particles.pvd"),
            pvd(&self.frames).as_bytes(),
        )
    }
}

impl FrameWriter<'_> {
    /// events.csv from the whole event record so far.
    fn write_events(&self, events: &[ParticleEvent]) -> Result<()> {
        write_atomic(
            &self.out.join("events.csv"),
            super::particle_stage::events_csv(events).as_bytes(),
        )
    }
}

impl ParticleSolver for FrameWriter<'_> {
    fn advance(
        &mut self,
        flow: &dyn SolvedFlow,
        walls: &WallField,
        duration: f64,
        events: &mut Vec<ParticleEvent>,
    ) -> Result<()> {
        self.inner.advance(flow, walls, duration, events)?;
        self.time += duration;
        let particles = self.inner.snapshot();
        let written = self
            .write_frame(&particles)
            .and_then(|_| self.write_events(events));
        if let Err(e) = written {
            let message = format!("{e:#}");
            self.error = Some(e);
            anyhow::bail!("{message}");
        }
        Ok(())
    }
    fn flow_changed(&mut self, flow: &dyn SolvedFlow, events: &mut Vec<ParticleEvent>) {
        self.inner.flow_changed(flow, events);
        // releases happen here, after the interval's frame: the record must show them too
        if let Err(e) = self.write_events(events) {
            self.error.get_or_insert(e);
        }
    }
    fn retained(&self) -> Vec<([f64; 3], f64)> {
        self.inner.retained()
    }
    fn balance(&self) -> Balance {
        self.inner.balance()
    }
    fn snapshot(&self) -> Vec<ParticleSnapshot> {
        self.inner.snapshot()
    }
    fn work(&self) -> ParticleWork {
        self.inner.work()
    }
    /// The wrapped solver's state, then the series so far (time and file of every frame), so a
    /// resumed run continues the series instead of restarting it at frame 0.
    fn save_state(&self, out: &mut bytes::Enc) -> Result<()> {
        self.inner.save_state(out)?;
        out.tag("particle-frames");
        out.f64(self.time);
        out.usize(self.frames.len());
        for (t, name) in &self.frames {
            out.f64(*t);
            out.str(name);
        }
        Ok(())
    }
    fn restore_state(&mut self, input: &mut bytes::Dec) -> Result<()> {
        self.inner.restore_state(input)?;
        input.tag("particle-frames")?;
        self.time = input.f64("frame time")?;
        let n = input.usize("frame count")?;
        let mut frames = Vec::with_capacity(n.min(1 << 16));
        for k in 0..n {
            let t = input.f64("frame time")?;
            let name = input.str("frame file")?;
            if name != frame_name(k) {
                return Err(bytes::DecodeError::Inconsistent {
                    what: "particle frames",
                    detail: format!("frame {k} is '{name}', expected '{}'", frame_name(k)),
                }
                .into());
            }
            frames.push((t, name));
        }
        self.frames = frames;
        Ok(())
    }
}
