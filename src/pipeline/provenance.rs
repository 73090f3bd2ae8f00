//! provenance.json: what produced a run (version, inputs and their hashes, seed, host, times).

use anyhow::{Context, Result};
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Serialize)]
pub struct InputFile {
    pub path: PathBuf,
    pub bytes: u64,
    pub sha256: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct Provenance {
    pub poretrap_version: &'static str,
    pub command: Vec<String>,
    pub inputs: Vec<InputFile>,
    pub seed: u64,
    pub host: String,
    pub threads: usize,
    /// Started with `--resume` (continued from checkpoints/ when one was there).
    pub resumed: bool,
    /// Seconds since the Unix epoch at the start of the run.
    pub started_unix_s: u64,
    pub wall_time_s: f64,
}

/// SHA-256 of a file, streamed.
pub fn hash_file(path: &Path) -> Result<InputFile> {
    let mut file =
        std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    let mut bytes = 0u64;
    loop {
        let n = file
            .read(&mut buf)
            .with_context(|| format!("reading {}", path.display()))?;
        if n == 0 {
            break;
        }
        bytes += n as u64;
        hasher.update(&buf[..n]);
    }
    let digest = hasher.finalize();
    Ok(InputFile {
        path: path.to_path_buf(),
        bytes,
        sha256: crate::coupling::checkpoint::hex(&digest),
    })
}

/// The machine's host name (empty when unknown).
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_default()
}
