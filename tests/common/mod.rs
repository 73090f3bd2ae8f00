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
