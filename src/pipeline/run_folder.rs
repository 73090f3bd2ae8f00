//! A run folder belongs to one run: an advisory lock (flock(2) on `.poretrap.lock`, released by
//! the kernel when the process ends, so a killed run never leaves a stale lock), a fresh run
//! only into a new or empty folder (`--force` first clears poretrap's own outputs; `--resume`
//! continues the run that is there), and `status.json` saying whether the run is running,
//! finished, failed or stopped, so that a folder is never taken for a result it does not hold.

use super::output::write_json;
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::fs::File;
use std::os::unix::io::AsRawFd;
use std::path::{Path, PathBuf};

/// The lock file inside a run folder.
pub const LOCK_FILE: &str = ".poretrap.lock";
/// What the run is doing or how it ended.
pub const STATUS_FILE: &str = "status.json";

/// Every name `poretrap run` writes at the top of its folder (files and folders); `--force`
/// removes these and nothing else.
pub const RUN_OUTPUTS: &[&str] = &[
    "plan.yaml",
    "results.json",
    "provenance.json",
    "report.md",
    STATUS_FILE,
    "events.csv",
    super::post_stage::SAMPLE_FILE,
    "tables",
    "vtk",
    "plots",
    "cases",
    "checkpoints",
];

/// How a run takes its folder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Claim {
    /// A new or empty folder only.
    New,
    /// Clear poretrap's outputs from the folder first (`--force`).
    Force,
    /// Continue the run in the folder (`--resume`).
    Resume,
}

/// status.json.
#[derive(Debug, Serialize)]
struct Status<'a> {
    /// running, finished, failed, stopped (on request after a checkpoint: resumable) or
    /// terminated (by a signal, where no checkpoint can be written).
    state: &'a str,
    pid: u32,
    command: &'a [String],
    started_unix_s: u64,
    updated_unix_s: u64,
    /// Why the run failed or stopped.
    #[serde(skip_serializing_if = "Option::is_none")]
    message: Option<String>,
}

/// The folder of a running run; holds its lock until dropped.
pub struct RunFolder {
    dir: PathBuf,
    command: Vec<String>,
    started_unix_s: u64,
    _lock: File,
}

/// Seconds since the Unix epoch (0 if the clock is before it).
pub fn unix_now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0)
}

impl RunFolder {
    /// Take `dir` for a run (creating it), or say why not: another run holds it, or it holds
    /// files and neither `--force` nor `--resume` was given.
    pub fn claim(dir: &Path, claim: Claim, command: &[String]) -> Result<RunFolder> {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating the output folder {}", dir.display()))?;
        let lock = lock(dir)?;
        match claim {
            Claim::Resume => remove_interrupted_writes(dir, 0)?,
            Claim::New => {
                let held = contents(dir)?;
                if !held.is_empty() {
                    bail!(
                        "{}: the output folder is not empty (it holds {}); a run writes only into a new or empty folder: give another --out, pass --force to clear poretrap's outputs from it first, or `poretrap run --resume {}` to continue the run in it",
                        dir.display(),
                        shown_list(&held),
                        dir.display()
                    );
                }
            }
            Claim::Force => clear_outputs(dir)?,
        }
        let folder = RunFolder {
            dir: dir.to_path_buf(),
            command: command.to_vec(),
            started_unix_s: unix_now(),
            _lock: lock,
        };
        folder.write_status("running", None)?;
        Ok(folder)
    }

    fn write_status(&self, state: &str, message: Option<String>) -> Result<()> {
        write_json(
            &self.dir.join(STATUS_FILE),
            &Status {
                state,
                pid: std::process::id(),
                command: &self.command,
                started_unix_s: self.started_unix_s,
                updated_unix_s: unix_now(),
                message,
            },
        )
    }

    /// Every output is written.
    pub fn finished(&self) -> Result<()> {
        self.write_status("finished", None)
    }

    /// The run stopped on request after a checkpoint (`poretrap run --resume` continues it).
    pub fn stopped(&self, message: String) -> Result<()> {
        self.write_status("stopped", Some(message))
    }

    /// The run failed: its results.json (if it got as far) is removed, so the folder holds no
    /// result, and status.json says why. The run's own error is what the caller reports; a
    /// failure to record it here is only noted.
    pub fn failed(&self, error: &anyhow::Error) {
        let results = self.dir.join("results.json");
        let removed = match std::fs::remove_file(&results) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
            _ => Ok(()),
        };
        let recorded = self.write_status("failed", Some(format!("{error:#}")));
        if let Err(e) = removed {
            eprintln!("note: could not remove {}: {e}", results.display());
        }
        if let Err(e) = recorded {
            eprintln!("note: could not record the failure in {STATUS_FILE}: {e:#}");
        }
    }
}

/// status.json of a run that a signal ends where it cannot checkpoint (a flow-only run, an
/// external solver's coupled run): state "terminated", written by the signal watcher just
/// before the process exits, while the run itself holds the lock.
pub fn record_terminated(
    dir: &Path,
    command: &[String],
    started_unix_s: u64,
    message: &str,
) -> Result<()> {
    write_json(
        &dir.join(STATUS_FILE),
        &Status {
            state: "terminated",
            pid: std::process::id(),
            command,
            started_unix_s,
            updated_unix_s: unix_now(),
            message: Some(message.to_string()),
        },
    )
}

/// flock(LOCK_EX | LOCK_NB) on the folder's lock file, naming the holder when it is taken.
fn lock(dir: &Path) -> Result<File> {
    let path = dir.join(LOCK_FILE);
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .read(true)
        .write(true)
        .open(&path)
        .with_context(|| format!("creating the lock file {}", path.display()))?;
    // SAFETY: flock on a file descriptor this function owns; no memory is shared.
    if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
        let e = std::io::Error::last_os_error();
        if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
            let holder = std::fs::read_to_string(&path).unwrap_or_default();
            bail!(
                "{}: another poretrap run is writing into this folder ({}); wait for it to end or give another --out",
                dir.display(),
                match holder.trim() {
                    "" => "its process id is not recorded".to_string(),
                    pid => format!("process {pid}"),
                }
            );
        }
        return Err(e).with_context(|| format!("locking {}", path.display()));
    }
    use std::io::{Seek, Write};
    let mut f = &file;
    f.set_len(0)
        .and_then(|_| f.seek(std::io::SeekFrom::Start(0)))
        .and_then(|_| writeln!(f, "{}", std::process::id()))
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(file)
}

/// The folder's entries other than its lock file, sorted.
fn contents(dir: &Path) -> Result<Vec<String>> {
    let mut names = Vec::new();
    for entry in std::fs::read_dir(dir).with_context(|| format!("listing {}", dir.display()))? {
        let name = entry
            .with_context(|| format!("listing {}", dir.display()))?
            .file_name()
            .to_string_lossy()
            .into_owned();
        if name != LOCK_FILE {
            names.push(name);
        }
    }
    names.sort();
    Ok(names)
}

fn shown_list(names: &[String]) -> String {
    const SHOWN: usize = 4;
    let mut s = names
        .iter()
        .take(SHOWN)
        .map(String::as_str)
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > SHOWN {
        s += &format!(" and {} more", names.len() - SHOWN);
    }
    s
}

/// The temp file of an atomic write (`output::write_atomic`) that was interrupted.
fn interrupted_write(name: &str) -> bool {
    name.starts_with(".poretrap-") && name.ends_with(".tmp")
}

/// Removes the temp files of interrupted atomic writes (a run killed while writing) from `dir`
/// and its output folders, before a resume writes those files anew; other files stay.
fn remove_interrupted_writes(dir: &Path, depth: usize) -> Result<()> {
    for name in contents(dir)? {
        let path = dir.join(&name);
        if interrupted_write(&name) && path.is_file() {
            std::fs::remove_file(&path).with_context(|| {
                format!(
                    "--resume: removing the interrupted write {}",
                    path.display()
                )
            })?;
        } else if path.is_dir()
            && !path.is_symlink()
            && depth < 3
            && (depth > 0 || RUN_OUTPUTS.contains(&name.as_str()))
        {
            remove_interrupted_writes(&path, depth + 1)?;
        }
    }
    Ok(())
}

/// Removes poretrap's outputs ([`RUN_OUTPUTS`], and temp files of an interrupted atomic write)
/// from `dir`; anything else stays.
fn clear_outputs(dir: &Path) -> Result<()> {
    for name in contents(dir)? {
        let ours = RUN_OUTPUTS.contains(&name.as_str()) || interrupted_write(&name);
        if !ours {
            continue;
        }
        let path = dir.join(&name);
        let removed = if path.is_dir() {
            std::fs::remove_dir_all(&path)
        } else {
            std::fs::remove_file(&path)
        };
        removed.with_context(|| format!("--force: removing {}", path.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_is_taken_once_and_only_when_empty_or_forced() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("out");
        let command = vec!["poretrap".to_string(), "run".to_string()];
        let first = RunFolder::claim(&dir, Claim::New, &command).unwrap();
        let status = std::fs::read_to_string(dir.join(STATUS_FILE)).unwrap();
        assert!(status.contains("\"state\": \"running\""), "{status}");
        // a second run while the first holds the lock
        let e = RunFolder::claim(&dir, Claim::Force, &command)
            .err()
            .unwrap();
        assert_eq!(
            e.to_string(),
            format!(
                "{}: another poretrap run is writing into this folder (process {}); wait for it to end or give another --out",
                dir.display(),
                std::process::id()
            )
        );
        std::fs::write(dir.join("results.json"), "{}").unwrap();
        std::fs::create_dir_all(dir.join("vtk/particles")).unwrap();
        std::fs::write(dir.join("notes.txt"), "mine").unwrap();
        std::fs::write(dir.join(".poretrap-abc.tmp"), "half").unwrap();
        first.failed(&anyhow::anyhow!("flow: not converged"));
        assert!(!dir.join("results.json").exists());
        let status = std::fs::read_to_string(dir.join(STATUS_FILE)).unwrap();
        assert!(
            status.contains("\"state\": \"failed\"")
                && status.contains("\"message\": \"flow: not converged\""),
            "{status}"
        );
        drop(first);
        let e = RunFolder::claim(&dir, Claim::New, &command).err().unwrap();
        assert_eq!(
            e.to_string(),
            format!(
                "{0}: the output folder is not empty (it holds .poretrap-abc.tmp, notes.txt, status.json, vtk); a run writes only into a new or empty folder: give another --out, pass --force to clear poretrap's outputs from it first, or `poretrap run --resume {0}` to continue the run in it",
                dir.display()
            )
        );
        let forced = RunFolder::claim(&dir, Claim::Force, &command).unwrap();
        assert_eq!(contents(&dir).unwrap(), ["notes.txt", "status.json"]);
        forced.finished().unwrap();
        let status = std::fs::read_to_string(dir.join(STATUS_FILE)).unwrap();
        assert!(status.contains("\"state\": \"finished\""), "{status}");
    }
}
