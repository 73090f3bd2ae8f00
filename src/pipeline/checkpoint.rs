//! `checkpoints/` of a run: the coupling loop's state written at interval boundaries
//! (atomically: temp file + rename), read back by `poretrap run --resume`, and the stop request
//! (SIGTERM from a scheduler's time limit, SIGINT from Ctrl-C) that makes the loop checkpoint and
//! end cleanly.

use super::output::{write_atomic, write_json};
use crate::coupling::checkpoint::{self, Header};
use crate::coupling::run::LoopState;
use crate::coupling::{FlowSolver, ParticleSolver, SolvedFlow};
use crate::geom::Axis;
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicI32, Ordering};
use std::time::Instant;

/// The signal that asked for a stop (0: none).
static STOP: AtomicI32 = AtomicI32::new(0);

/// Ask the running loop to checkpoint at the next interval boundary and stop, because of
/// `signal` (SIGTERM, SIGINT). Async-signal-safe (one atomic store): a signal handler may call
/// it.
pub fn request_stop(signal: i32) {
    STOP.store(signal, Ordering::SeqCst);
}

/// A stop was requested.
pub fn stop_requested() -> bool {
    STOP.load(Ordering::SeqCst) != 0
}

/// The signal that asked for the stop, by name (SIGTERM, SIGINT), if one did.
pub fn stop_signal() -> Option<&'static str> {
    match STOP.load(Ordering::SeqCst) {
        0 => None,
        libc::SIGINT => Some("SIGINT"),
        libc::SIGTERM => Some("SIGTERM"),
        _ => Some("a signal"),
    }
}

/// The run stopped on request after writing a checkpoint; not a failure of the physics.
#[derive(Debug, thiserror::Error)]
#[error(
    "stopped on request ({signal}) after coupling interval {step} ({pore_volumes:.3} pore volumes, t = {time_s:e} s); checkpoint written to {}; continue with `poretrap run --resume {}`",
    file.display(), out.display()
)]
pub struct Interrupted {
    /// The signal that asked for the stop (SIGTERM, SIGINT).
    pub signal: &'static str,
    pub step: usize,
    pub time_s: f64,
    pub pore_volumes: f64,
    pub file: PathBuf,
    pub out: PathBuf,
}

/// How a run checkpoints.
#[derive(Clone, Debug)]
pub struct CheckpointOptions {
    /// The run's output folder (checkpoints go to `out/checkpoints/`).
    pub out: PathBuf,
    /// SHA-256 of plan.yaml: a checkpoint is only resumed by the plan that wrote it.
    pub plan_sha256: String,
    /// Wall-clock seconds between checkpoints; 0: after every coupling interval. The last
    /// interval, a clog and a stop request always write one.
    pub every_s: f64,
    /// Continue from the checkpoint when there is one.
    pub resume: bool,
}

/// checkpoints/<axis>.json: what the binary next to it holds, for people and scripts.
#[derive(Serialize)]
struct Summary {
    interval: usize,
    intervals_total: usize,
    time_s: f64,
    pore_volumes: f64,
    events: usize,
    flow_solves: usize,
    bytes: usize,
    threads: usize,
    plan_sha256: String,
}

impl CheckpointOptions {
    pub fn dir(&self) -> PathBuf {
        self.out.join("checkpoints")
    }

    pub fn file(&self, axis: Axis) -> PathBuf {
        self.dir().join(format!("{axis}.bin"))
    }

    fn header(&self, axis: Axis) -> Header {
        Header {
            plan_sha256: self.plan_sha256.clone(),
            axis,
            threads: rayon::current_num_threads(),
        }
    }

    /// The saved state to continue from (when resuming and one exists): restores both solvers,
    /// returns the loop state and the current flow.
    pub fn restore(
        &self,
        axis: Axis,
        flow: &mut dyn FlowSolver,
        particles: &mut dyn ParticleSolver,
    ) -> Result<Option<(LoopState, Box<dyn SolvedFlow>)>> {
        let file = self.file(axis);
        if !self.resume || !file.exists() {
            return Ok(None);
        }
        let bytes = std::fs::read(&file).with_context(|| format!("reading {}", file.display()))?;
        let header = checkpoint::read_header(&bytes).with_context(|| file.display().to_string())?;
        let want = self.header(axis);
        if header.plan_sha256 != want.plan_sha256 {
            bail!(
                "{}: written by a run of another plan.yaml (sha256 {}, this plan.yaml {}); remove {} to start afresh",
                file.display(),
                header.plan_sha256,
                want.plan_sha256,
                self.dir().display()
            );
        }
        if header.axis != axis {
            bail!(
                "{}: holds the run along {}, expected {axis}",
                file.display(),
                header.axis
            );
        }
        if header.threads != want.threads {
            eprintln!(
                "note: {} was written with {} threads, resuming with {}; the native path is deterministic per thread count",
                file.display(),
                header.threads,
                want.threads
            );
        }
        let (_, state, current) = checkpoint::restore(&bytes, flow, particles)
            .with_context(|| format!("{}: cannot restore", file.display()))?;
        eprintln!(
            "resuming from {} after coupling interval {} (t = {:e} s)",
            file.display(),
            state.step,
            state.time
        );
        Ok(Some((state, current)))
    }

    /// The hook the loop calls after every interval: writes a checkpoint when due, and ends
    /// the loop with [`Interrupted`] when a stop was requested.
    pub fn at_boundary(
        &self,
        axis: Axis,
        intervals_total: usize,
        pore_volume_time: f64,
    ) -> impl FnMut(&LoopState, &dyn FlowSolver, &dyn ParticleSolver) -> Result<()> + '_ {
        let mut last = Instant::now();
        move |state, flow, particles| {
            let stop = stop_requested();
            let due = self.every_s <= 0.0 || last.elapsed().as_secs_f64() >= self.every_s;
            let end = state.step >= intervals_total || state.clogged_at.is_some();
            if !(stop || due || end) {
                return Ok(());
            }
            let bytes = checkpoint::encode(&self.header(axis), state, flow, particles)
                .context("writing a checkpoint")?;
            let file = self.file(axis);
            write_atomic(&file, &bytes)?;
            write_json(
                &file.with_extension("json"),
                &Summary {
                    interval: state.step,
                    intervals_total,
                    time_s: state.time,
                    pore_volumes: state.time / pore_volume_time,
                    events: state.events.len(),
                    flow_solves: state.flow_solves,
                    bytes: bytes.len(),
                    threads: rayon::current_num_threads(),
                    plan_sha256: self.plan_sha256.clone(),
                },
            )?;
            last = Instant::now();
            if stop && !end {
                return Err(Interrupted {
                    signal: stop_signal().unwrap_or("a signal"),
                    step: state.step,
                    time_s: state.time,
                    pore_volumes: state.time / pore_volume_time,
                    file,
                    out: self.out.clone(),
                }
                .into());
            }
            Ok(())
        }
    }

    /// The run finished and its results are written: the checkpoints are no longer needed.
    pub fn remove(&self) -> Result<()> {
        let dir = self.dir();
        if dir.exists() {
            std::fs::remove_dir_all(&dir).with_context(|| format!("removing {}", dir.display()))?;
        }
        Ok(())
    }
}

/// SHA-256 (hex) of bytes.
pub fn sha256_hex(bytes: &[u8]) -> String {
    checkpoint::hex(&checkpoint::sha256(bytes))
}

/// True when `out` holds a finished run (results.json) and nothing to resume.
pub fn finished_without_checkpoint(out: &Path) -> bool {
    out.join("results.json").exists() && !out.join("checkpoints").exists()
}
