//! Helpers shared by integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// The shared data folder: `$PORETRAP_SHARED_DATA`, else `../shared/data` beside the project.
pub fn shared_data_dir() -> Option<PathBuf> {
    let candidates = [
        std::env::var_os("PORETRAP_SHARED_DATA").map(PathBuf::from),
        Some(Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data")),
    ];
    candidates.into_iter().flatten().find(|p| p.is_dir())
}

/// The data file `rel` under the shared data folder, or `None` with a printed skip message.
pub fn data_file(rel: &str) -> Option<PathBuf> {
    let Some(dir) = shared_data_dir() else {
        println!("skipping: ../shared/data not found");
        return None;
    };
    let p = dir.join(rel);
    if !p.is_file() {
        println!("skipping: {} not found", p.display());
        return None;
    }
    Some(p)
}

/// Exit status and both streams of one run of the real binary.
pub struct Outcome {
    pub status: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

impl Outcome {
    pub fn ok(&self) -> bool {
        self.status == Some(0)
    }

    /// Both streams, for assertion messages.
    pub fn log(&self) -> String {
        format!("{}{}", self.stdout, self.stderr)
    }
}

/// Run `poretrap ARGS --quiet` in `dir`.
pub fn poretrap(dir: &Path, args: &[&str]) -> Outcome {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_poretrap"))
        .args(args)
        .arg("--quiet")
        .current_dir(dir)
        .output()
        .expect("run poretrap");
    Outcome {
        status: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}
