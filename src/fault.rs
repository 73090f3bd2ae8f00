//! Fault injection for the interruption tests: `PORETRAP_FAULT=<point>:<n>:<signal>` makes the
//! process send itself `signal` (KILL, TERM or INT) the n-th time (1-based) it reaches `point`,
//! so that a test can stop a run at a chosen place instead of at a time it guesses:
//!
//! - `flow_solve`: a flow re-solve of the coupling loop has begun (the re-solve's work is ahead),
//! - `dem`: the particle solver is about to advance one coupling interval,
//! - `write`: an output file's temp copy is written and synced, its rename not yet done
//!   (`pipeline::output::write_atomic_with`, every atomic write of the run),
//! - `outputs`: the run's final outputs are being written (an axis' flow fields are, its
//!   results.json and report not yet).
//!
//! Unset (the normal case), every point costs one relaxed atomic load. The variable is read once,
//! by [`arm_from_env`], which `poretrap run` calls before anything else.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

/// The places a fault can be injected at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Point {
    FlowSolve,
    Dem,
    Write,
    Outputs,
}

impl Point {
    const ALL: [Point; 4] = [Point::FlowSolve, Point::Dem, Point::Write, Point::Outputs];

    pub fn name(self) -> &'static str {
        match self {
            Point::FlowSolve => "flow_solve",
            Point::Dem => "dem",
            Point::Write => "write",
            Point::Outputs => "outputs",
        }
    }
}

/// One armed fault.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fault {
    pub point: Point,
    /// Fire the n-th time the point is reached (1-based).
    pub nth: u64,
    pub signal: i32,
}

/// The environment variable read by [`arm_from_env`].
pub const ENV: &str = "PORETRAP_FAULT";

static ARMED: OnceLock<Option<Fault>> = OnceLock::new();
static COUNTS: [AtomicU64; 4] = [const { AtomicU64::new(0) }; 4];

/// Parse `<point>:<n>:<signal>`, e.g. `write:12:KILL`.
pub fn parse(text: &str) -> Result<Fault, String> {
    let expected = "expected <point>:<n>:<signal> with point flow_solve, dem, write or outputs, n ≥ 1 and signal KILL, TERM or INT (e.g. dem:3:KILL)";
    let parts: Vec<&str> = text.trim().split(':').collect();
    let [point, nth, signal] = parts[..] else {
        return Err(format!("{ENV}={text}: {expected}"));
    };
    let point = Point::ALL
        .into_iter()
        .find(|p| p.name() == point)
        .ok_or_else(|| format!("{ENV}={text}: unknown point `{point}`; {expected}"))?;
    let nth = nth
        .parse::<u64>()
        .ok()
        .filter(|&n| n >= 1)
        .ok_or_else(|| format!("{ENV}={text}: `{nth}` is not a count ≥ 1; {expected}"))?;
    let signal = match signal {
        "KILL" => libc::SIGKILL,
        "TERM" => libc::SIGTERM,
        "INT" => libc::SIGINT,
        other => {
            return Err(format!(
                "{ENV}={text}: unknown signal `{other}`; {expected}"
            ))
        }
    };
    Ok(Fault { point, nth, signal })
}

/// Read [`ENV`] once; an unparsable value is an error (a test that meant to inject a fault must
/// not pass because none was injected).
pub fn arm_from_env() -> Result<Option<Fault>, String> {
    let fault = match std::env::var(ENV) {
        Ok(text) => Some(parse(&text)?),
        Err(_) => None,
    };
    let _ = ARMED.set(fault);
    Ok(fault)
}

/// The run has reached `point`: send the armed signal if this is its n-th time.
pub fn reached(point: Point) {
    let Some(Some(fault)) = ARMED.get() else {
        return;
    };
    if fault.point != point {
        return;
    }
    let n = COUNTS[point as usize].fetch_add(1, Ordering::SeqCst) + 1;
    if n == fault.nth {
        // SAFETY: raise(3) with a valid signal number; SIGTERM/SIGINT run the handlers poretrap
        // installed, SIGKILL ends the process here.
        unsafe {
            libc::raise(fault.signal);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_parse_and_bad_ones_say_what_is_expected() {
        assert_eq!(
            parse("write:12:KILL"),
            Ok(Fault {
                point: Point::Write,
                nth: 12,
                signal: libc::SIGKILL
            })
        );
        assert_eq!(parse("dem:1:TERM").unwrap().signal, libc::SIGTERM);
        assert_eq!(parse("flow_solve:2:INT").unwrap().point, Point::FlowSolve);
        let tail = "expected <point>:<n>:<signal> with point flow_solve, dem, write or outputs, n ≥ 1 and signal KILL, TERM or INT (e.g. dem:3:KILL)";
        assert_eq!(
            parse("dem:0:KILL").unwrap_err(),
            format!("PORETRAP_FAULT=dem:0:KILL: `0` is not a count ≥ 1; {tail}")
        );
        assert_eq!(
            parse("mesh:1:KILL").unwrap_err(),
            format!("PORETRAP_FAULT=mesh:1:KILL: unknown point `mesh`; {tail}")
        );
        assert_eq!(
            parse("dem:1:HUP").unwrap_err(),
            format!("PORETRAP_FAULT=dem:1:HUP: unknown signal `HUP`; {tail}")
        );
        assert_eq!(
            parse("dem").unwrap_err(),
            format!("PORETRAP_FAULT=dem: {tail}")
        );
    }
}
