//! Wall-clock limits of external steps (an OpenFOAM program, one request to LIGGGHTS): the
//! manifest's `step_time_limit` when it is set, else the step's estimated wall time ×
//! [`FACTOR`], never below [`FLOOR`]. A step past its limit is stopped with its whole process
//! group (`supervise`), and the error says which limit it was and where it came from.

use std::time::Duration;

/// Default limit / estimated time: generous, because the estimates are per-cell rates measured
/// on a quiet machine and a shared one can be several times slower.
pub const FACTOR: f64 = 10.0;

/// The smallest default limit: process start, library loading and file reading on a loaded
/// machine stay far below it.
pub const FLOOR: Duration = Duration::from_secs(600);

/// One step's limit and where it came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepLimit {
    pub limit: Duration,
    /// The estimate the default was made from; `None` when the manifest set the limit.
    pub estimate: Option<Duration>,
}

impl StepLimit {
    /// `set` (the manifest's step_time_limit) when given, else [`FACTOR`] × `estimate`, at
    /// least [`FLOOR`].
    pub fn new(set: Option<Duration>, estimate: Duration) -> StepLimit {
        match set {
            Some(limit) => StepLimit {
                limit,
                estimate: None,
            },
            None => StepLimit {
                limit: estimate.mul_f64(FACTOR).max(FLOOR),
                estimate: Some(estimate),
            },
        }
    }

    /// Where the limit came from, for error messages.
    pub fn describe(&self) -> String {
        match self.estimate {
            None => format!(
                "its wall-clock limit step_time_limit = {} s from the manifest",
                seconds(self.limit)
            ),
            Some(e) => format!(
                "its default wall-clock limit of {} s ({FACTOR} × the estimated {} s, at least {} s); set step_time_limit in the manifest to change it",
                seconds(self.limit),
                seconds(e),
                seconds(FLOOR)
            ),
        }
    }
}

fn seconds(d: Duration) -> String {
    let s = d.as_secs_f64();
    if s >= 10.0 {
        format!("{s:.0}")
    } else {
        format!("{s:.3}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_manifest_wins_else_ten_times_the_estimate_at_least_ten_minutes() {
        let set = StepLimit::new(Some(Duration::from_secs(5)), Duration::from_secs(9999));
        assert_eq!(set.limit, Duration::from_secs(5));
        assert_eq!(
            set.describe(),
            "its wall-clock limit step_time_limit = 5.000 s from the manifest"
        );
        let small = StepLimit::new(None, Duration::from_secs(3));
        assert_eq!(small.limit, FLOOR);
        let big = StepLimit::new(None, Duration::from_secs(7200));
        assert_eq!(big.limit, Duration::from_secs(72_000));
        assert_eq!(
            big.describe(),
            "its default wall-clock limit of 72000 s (10 × the estimated 7200 s, at least 600 s); set step_time_limit in the manifest to change it"
        );
    }
}
