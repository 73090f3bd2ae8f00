//! Checkpoints of the coupling loop: a header (what run it belongs to), the loop's progress
//! (interval, time, painted spheres, events and interval records so far), then the flow and
//! particle solvers' own states, in one byte string, closed by the SHA-256 of everything before
//! it (32 bytes), so a damaged file is refused before any of it is decoded. Pure: the pipeline
//! writes and reads files.

use super::bytes::{Dec, DecodeError, Enc};
use super::native_state::{mechanism_code, mechanism_of};
use super::run::{IntervalRecord, LoopState};
use super::{Balance, FlowSolver, ParticleSolver, SolvedFlow};
use crate::geom::Axis;
use crate::native::dem::{EventKind, ParticleEvent};
use anyhow::{bail, Context, Result};

const MAGIC: &str = "poretrap-checkpoint";
/// Bumped whenever the layout changes; older checkpoints are refused by name. 3: the SHA-256
/// trailer and the particle frames' series; 4: the flow solves' records.
pub const FORMAT_VERSION: u64 = 4;
/// Bytes of the SHA-256 trailer.
const DIGEST_BYTES: usize = 32;

/// What run a checkpoint belongs to.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Header {
    /// SHA-256 (hex) of the plan.yaml the run was started from.
    pub plan_sha256: String,
    pub axis: Axis,
    /// rayon threads of the run that wrote it (determinism holds per thread count).
    pub threads: usize,
}

/// The whole checkpoint as bytes.
pub fn encode(
    header: &Header,
    state: &LoopState,
    flow: &dyn FlowSolver,
    particles: &dyn ParticleSolver,
) -> Result<Vec<u8>> {
    let mut e = Enc::new();
    e.str(MAGIC);
    e.u64(FORMAT_VERSION);
    e.str(&header.plan_sha256);
    e.usize(header.axis.index());
    e.usize(header.threads);
    encode_state(&mut e, state);
    flow.save_state(&mut e)?;
    particles.save_state(&mut e)?;
    e.tag("end");
    let digest = sha256(&e.bytes);
    e.bytes.extend_from_slice(&digest);
    Ok(e.bytes)
}

/// SHA-256 of `bytes`.
pub fn sha256(bytes: &[u8]) -> [u8; DIGEST_BYTES] {
    use sha2::{Digest, Sha256};
    Sha256::digest(bytes).into()
}

/// Lower-case hex of `bytes` (how digests are shown and stored in JSON).
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Only the header (to check that a checkpoint belongs to this run before restoring it); the
/// checksum is verified first, so a damaged file is never decoded further.
pub fn read_header(bytes: &[u8]) -> Result<Header> {
    read_header_from(&mut Dec::new(verified_contents(bytes)?))
}

/// The contents before the trailer, once the magic, the format version and the SHA-256 check.
fn verified_contents(bytes: &[u8]) -> Result<&[u8]> {
    let mut d = Dec::new(bytes);
    let magic = d.str("magic").unwrap_or_default();
    if magic != MAGIC {
        bail!("not a poretrap checkpoint");
    }
    let version = d.u64("format version")?;
    if version != FORMAT_VERSION {
        bail!(
            "checkpoint format {version}; this poretrap reads format {FORMAT_VERSION} (resume with the poretrap that wrote it)"
        );
    }
    let Some(split) = bytes.len().checked_sub(DIGEST_BYTES) else {
        bail!("truncated: {} bytes, no checksum", bytes.len());
    };
    let (contents, recorded) = bytes.split_at(split);
    let actual = sha256(contents);
    if actual != recorded {
        bail!(
            "damaged: the SHA-256 of its contents is {}, the checkpoint recorded {} (a disk or copy error, or an edit); it cannot be resumed",
            hex(&actual),
            hex(recorded)
        );
    }
    Ok(contents)
}

fn read_header_from(d: &mut Dec) -> Result<Header> {
    d.str("magic")?;
    d.u64("format version")?;
    let plan_sha256 = d.str("plan hash")?;
    let axis = match d.usize("axis")? {
        i @ 0..=2 => Axis::from_index(i),
        v => bail!("checkpoint: bad flow axis {v}"),
    };
    let threads = d.usize("threads")?;
    Ok(Header {
        plan_sha256,
        axis,
        threads,
    })
}

/// Restore both solvers from `bytes`; returns the header, the loop state and the current flow.
pub fn restore(
    bytes: &[u8],
    flow: &mut dyn FlowSolver,
    particles: &mut dyn ParticleSolver,
) -> Result<(Header, LoopState, Box<dyn SolvedFlow>)> {
    let mut d = Dec::new(verified_contents(bytes)?);
    let header = read_header_from(&mut d)?;
    let state = decode_state(&mut d).context("loop state")?;
    let current = flow.restore_state(&mut d).context("flow solver state")?;
    particles
        .restore_state(&mut d)
        .context("particle solver state")?;
    d.tag("end")?;
    if !d.is_done() {
        bail!("checkpoint: unexpected bytes after the end");
    }
    Ok((header, state, current))
}

fn encode_state(e: &mut Enc, s: &LoopState) {
    e.tag("loop");
    e.usize(s.step);
    e.f64(s.time);
    e.f64(s.painted_volume);
    e.usize(s.painted_voxels);
    e.usize(s.painted.len());
    for (c, r) in &s.painted {
        e.v3(*c);
        e.f64(*r);
    }
    e.usize(s.flow_solves);
    e.opt_f64(s.clogged_at);
    e.usize(s.events.len());
    for ev in &s.events {
        e.u64(ev.id);
        e.u8(match ev.kind {
            EventKind::Injected => 0,
            EventKind::Exited => 1,
            EventKind::Released => 2,
            EventKind::Retained(m) => 3 + mechanism_code(m),
        });
        e.f64(ev.time);
        e.v3(ev.position);
        e.f64(ev.diameter);
    }
    e.usize(s.intervals.len());
    for r in &s.intervals {
        e.f64(r.time_s);
        e.f64(r.pore_volumes);
        for n in [
            r.balance.injected,
            r.balance.exited,
            r.balance.retained,
            r.balance.in_flight,
        ] {
            e.u64(n);
        }
        e.f64(r.permeability_m2);
        e.f64(r.pressure_drop_pa);
        e.usize(r.painted_voxels);
    }
}

fn decode_state(d: &mut Dec) -> Result<LoopState, DecodeError> {
    d.tag("loop")?;
    let step = d.usize("interval")?;
    let time = d.f64("time")?;
    let painted_volume = d.f64("painted volume")?;
    let painted_voxels = d.usize("painted voxels")?;
    // centre (24 bytes) and radius (8)
    let n = d.count(32, "painted spheres")?;
    let mut painted = Vec::with_capacity(n);
    for _ in 0..n {
        painted.push((d.v3("painted centre")?, d.f64("painted radius")?));
    }
    let flow_solves = d.usize("flow solves")?;
    let clogged_at = d.opt_f64("clogging time")?;
    // id, kind, time, position, diameter: 8 + 1 + 8 + 24 + 8 bytes
    let n = d.count(49, "event count")?;
    let mut events = Vec::with_capacity(n);
    for _ in 0..n {
        let id = d.u64("event id")?;
        let kind = match d.u8("event kind")? {
            0 => EventKind::Injected,
            1 => EventKind::Exited,
            2 => EventKind::Released,
            c => EventKind::Retained(mechanism_of(c - 3)?),
        };
        events.push(ParticleEvent {
            id,
            kind,
            time: d.f64("event time")?,
            position: d.v3("event position")?,
            diameter: d.f64("event diameter")?,
        });
    }
    // nine 8-byte values
    let n = d.count(72, "interval count")?;
    let mut intervals = Vec::with_capacity(n);
    for _ in 0..n {
        let time_s = d.f64("interval time")?;
        let pore_volumes = d.f64("pore volumes")?;
        let balance = Balance {
            injected: d.u64("injected")?,
            exited: d.u64("exited")?,
            retained: d.u64("retained")?,
            in_flight: d.u64("in flight")?,
        };
        intervals.push(IntervalRecord {
            time_s,
            pore_volumes,
            balance,
            permeability_m2: d.f64("permeability")?,
            pressure_drop_pa: d.f64("pressure drop")?,
            painted_voxels: d.usize("painted voxels")?,
        });
    }
    Ok(LoopState {
        step,
        time,
        painted_volume,
        painted_voxels,
        painted,
        flow_solves,
        clogged_at,
        events,
        intervals,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::native::dem::Mechanism;

    struct Nothing;
    impl FlowSolver for Nothing {
        fn solve(&mut self, _: &crate::image::voxel::PoreMask) -> Result<Box<dyn SolvedFlow>> {
            unreachable!()
        }
    }

    #[test]
    fn header_is_checked_and_solvers_without_checkpoints_say_so() {
        let header = Header {
            plan_sha256: "ab".into(),
            axis: Axis::Y,
            threads: 2,
        };
        let mut e = Enc::new();
        e.str(MAGIC);
        e.u64(FORMAT_VERSION);
        e.str("ab");
        e.usize(1);
        e.usize(2);
        let digest = sha256(&e.bytes);
        e.bytes.extend_from_slice(&digest);
        assert_eq!(read_header(&e.bytes).unwrap(), header);
        // one flipped bit anywhere (here in the plan hash) is refused, naming both digests
        let mut damaged = e.bytes.clone();
        damaged[40] ^= 0x10;
        assert_eq!(
            read_header(&damaged).unwrap_err().to_string(),
            format!(
                "damaged: the SHA-256 of its contents is {}, the checkpoint recorded {} (a disk or copy error, or an edit); it cannot be resumed",
                hex(&sha256(&damaged[..damaged.len() - 32])),
                hex(&digest)
            )
        );
        assert_eq!(
            read_header(&e.bytes[..e.bytes.len() - 1])
                .unwrap_err()
                .to_string()
                .split(':')
                .next(),
            Some("damaged")
        );
        assert_eq!(
            read_header(b"garbage").unwrap_err().to_string(),
            "not a poretrap checkpoint"
        );
        let mut e = Enc::new();
        e.str(MAGIC);
        e.u64(9);
        assert_eq!(
            read_header(&e.bytes).unwrap_err().to_string(),
            "checkpoint format 9; this poretrap reads format 4 (resume with the poretrap that wrote it)"
        );
        let mut e = Enc::new();
        e.str(MAGIC);
        e.u64(FORMAT_VERSION);
        e.bytes.truncate(e.bytes.len() - 1);
        assert_eq!(
            read_header(&e.bytes).unwrap_err().to_string(),
            "truncated: needed 1 more bytes at offset 27 while reading format version"
        );
        let mut out = Enc::new();
        assert_eq!(
            Nothing.save_state(&mut out).unwrap_err().to_string(),
            "this flow solver cannot write checkpoints"
        );
    }

    #[test]
    fn loop_state_round_trips() {
        let mut s = LoopState::start();
        s.step = 3;
        s.time = 0.1 + 0.2;
        s.painted = vec![([1e-6, 2e-6, 3e-6], 5e-6)];
        s.clogged_at = Some(0.3);
        s.events.push(ParticleEvent {
            id: 4,
            kind: EventKind::Retained(Mechanism::Deposition),
            time: 1e-3,
            position: [1.0, 2.0, 3.0],
            diameter: 1e-5,
        });
        s.intervals.push(IntervalRecord {
            time_s: 0.3,
            pore_volumes: 0.01,
            balance: Balance {
                injected: 5,
                exited: 1,
                retained: 1,
                in_flight: 3,
            },
            permeability_m2: 1.5e-12,
            pressure_drop_pa: f64::INFINITY,
            painted_voxels: 9,
        });
        let mut e = Enc::new();
        encode_state(&mut e, &s);
        let back = decode_state(&mut Dec::new(&e.bytes)).unwrap();
        assert_eq!(back.step, 3);
        assert_eq!(back.time.to_bits(), s.time.to_bits());
        assert_eq!(back.painted, s.painted);
        assert_eq!(back.clogged_at, Some(0.3));
        assert_eq!(back.events, s.events);
        assert_eq!(back.intervals[0].balance, s.intervals[0].balance);
        assert_eq!(back.intervals[0].pressure_drop_pa, f64::INFINITY);
    }
}
