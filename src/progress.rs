//! Progress display for long stages (indicatif), silent with `--quiet` or when stderr is not a
//! terminal.

use indicatif::{ProgressBar, ProgressStyle};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

static QUIET: AtomicBool = AtomicBool::new(false);

/// Turn every progress display off (the `--quiet` flag).
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, Ordering::Relaxed);
}

pub fn is_quiet() -> bool {
    QUIET.load(Ordering::Relaxed)
}

/// A named stage with a spinner; reports its wall time when finished.
pub struct Stage {
    bar: ProgressBar,
    start: Instant,
    name: String,
}

impl Stage {
    pub fn start(name: &str) -> Stage {
        let bar = if is_quiet() {
            ProgressBar::hidden()
        } else {
            let bar = ProgressBar::new_spinner();
            bar.set_style(
                ProgressStyle::with_template("{spinner} {msg} [{elapsed}]")
                    .unwrap_or_else(|_| ProgressStyle::default_spinner()),
            );
            bar.enable_steady_tick(Duration::from_millis(120));
            bar
        };
        bar.set_message(name.to_string());
        Stage {
            bar,
            start: Instant::now(),
            name: name.to_string(),
        }
    }

    /// Update the message shown after the stage name.
    pub fn note(&self, detail: &str) {
        self.bar.set_message(format!("{}: {detail}", self.name));
    }

    /// Finish and return the stage's wall time in seconds.
    pub fn finish(self) -> f64 {
        let secs = self.start.elapsed().as_secs_f64();
        self.bar.finish_and_clear();
        secs
    }
}
