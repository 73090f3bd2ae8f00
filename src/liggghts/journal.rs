//! The journal of a LIGGGHTS run: every command poretrap sent after `include in.liggghts`, so
//! that `in.byhand` replays the whole run (not only its start) with the plain `liggghts`
//! executable.
//!
//! Layout in the case folder:
//! - `journal/NNNNNN.liggghts`: the commands of one coupling interval (particles created, the
//!   drag coefficient Ksl and fluid velocity uf set before each exchange, the runs, captures
//!   (group frozen) and deletions), written when the interval ends;
//! - `journal.liggghts`: the index, one `include` per interval file, rewritten after each.
//!
//! poretrap writes Ksl and uf into LIGGGHTS' memory for every atom before every exchange; the
//! journal writes a value only when it differs from the one last written for that atom (or after
//! a setup run, which resets the per-atom properties of new atoms), since a `fix property/atom`
//! keeps its values between runs. Values are written with Rust's shortest round-trip formatting,
//! so the rerun reads back the same doubles and retraces poretrap's run step for step.
//! Every file goes through a temp name and a rename.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Name of the index file.
pub const INDEX: &str = "journal.liggghts";
/// Folder of the per-interval files.
pub const FOLDER: &str = "journal";
/// poretrap's particle state at the end of the run (what the rerun must reproduce).
pub const FINAL_STATE: &str = "final.poretrap";

/// Writes `text` to `path` through a temp file and a rename.
pub fn write_atomic(path: &Path, text: &str) -> Result<(), super::LiggghtsError> {
    let tmp = path.with_extension("tmp~");
    std::fs::write(&tmp, text)
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(|source| super::LiggghtsError::Journal {
            path: path.display().to_string(),
            source,
        })
}

/// The journal being written.
pub struct Journal {
    dir: PathBuf,
    buffer: String,
    files: Vec<String>,
    ksl: HashMap<i32, f64>,
    uf: HashMap<i32, [f64; 3]>,
}

fn e(x: f64) -> String {
    format!("{x:e}")
}

impl Journal {
    /// A journal in case folder `dir`.
    pub fn new(dir: PathBuf) -> Journal {
        Journal {
            dir,
            buffer: String::new(),
            files: Vec::new(),
            ksl: HashMap::new(),
            uf: HashMap::new(),
        }
    }

    /// One command as sent.
    pub fn line(&mut self, line: &str) {
        self.buffer.push_str(line);
        self.buffer.push('\n');
    }

    /// One exchange: the setup run if any, the values that changed, the run.
    pub fn exchange(&mut self, setup: bool, steps: u64, tags: &[i32], ksl: &[f64], uf: &[f64]) {
        if setup {
            self.line("run 0 pre yes post no");
        }
        for (k, &tag) in tags.iter().enumerate() {
            if setup || self.ksl.get(&tag) != Some(&ksl[k]) {
                let _ = writeln!(
                    self.buffer,
                    "set atom {tag} property/atom Ksl {}",
                    e(ksl[k])
                );
                self.ksl.insert(tag, ksl[k]);
            }
            let u = [uf[3 * k], uf[3 * k + 1], uf[3 * k + 2]];
            if setup || self.uf.get(&tag) != Some(&u) {
                let _ = writeln!(
                    self.buffer,
                    "set atom {tag} property/atom uf {} {} {}",
                    e(u[0]),
                    e(u[1]),
                    e(u[2])
                );
                self.uf.insert(tag, u);
            }
        }
        if steps > 0 {
            let _ = writeln!(self.buffer, "run {steps} pre no post no");
        }
    }

    /// Closes the current interval at time `t` (s), step `step`: writes its file and the index.
    /// Nothing is written if no command was sent since the last one.
    pub fn end_interval(&mut self, t: f64, step: u64) -> Result<(), super::LiggghtsError> {
        if self.buffer.is_empty() {
            return Ok(());
        }
        let folder = self.dir.join(FOLDER);
        std::fs::create_dir_all(&folder).map_err(|source| super::LiggghtsError::Journal {
            path: folder.display().to_string(),
            source,
        })?;
        let name = format!("{FOLDER}/{:06}.liggghts", self.files.len() + 1);
        let text = format!(
            "# poretrap's commands up to t = {} s (step {step})\n{}",
            e(t),
            std::mem::take(&mut self.buffer)
        );
        write_atomic(&self.dir.join(&name), &text)?;
        self.files.push(name);
        let mut index = String::from(
            "# Commands poretrap sent to LIGGGHTS after `include in.liggghts`, one file per coupling\n\
             # interval, in order (see in.byhand).\n",
        );
        for f in &self.files {
            let _ = writeln!(index, "include         {f}");
        }
        let _ = writeln!(
            index,
            "# the journal ends at t = {} s (step {step}), where poretrap's run ended",
            e(t)
        );
        write_atomic(&self.dir.join(INDEX), &index)
    }
}
