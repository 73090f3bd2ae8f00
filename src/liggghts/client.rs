//! The parent's end of the worker: spawns `poretrap liggghts-worker` in its own process group,
//! speaks `wire.rs` over its pipes, and turns a worker that died into an error that shows the
//! request it was serving and the tail of LIGGGHTS' screen file.

use super::wire::{Reply, Request, State};
use std::io::{BufReader, BufWriter};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::time::Instant;

/// Lines of the screen file shown when LIGGGHTS fails.
const TAIL_LINES: usize = 25;

#[derive(Debug, thiserror::Error)]
pub enum WorkerError {
    #[error("cannot start the LIGGGHTS worker `{command}`: {source}")]
    Spawn {
        command: String,
        source: std::io::Error,
    },
    #[error("LIGGGHTS stopped ({status}) while running `{request}` in {dir}; last lines of {screen}:\n{tail}")]
    Died {
        status: String,
        request: String,
        dir: String,
        screen: String,
        tail: String,
    },
    #[error("LIGGGHTS worker: {message} (while running `{request}`; screen file {screen})")]
    Refused {
        message: String,
        request: String,
        screen: String,
    },
    #[error("LIGGGHTS worker: unexpected reply to `{0}`")]
    Unexpected(String),
}

/// A running worker.
pub struct Worker {
    child: Child,
    tx: BufWriter<ChildStdin>,
    rx: BufReader<ChildStdout>,
    dir: PathBuf,
    screen: PathBuf,
    /// Wall time spent waiting for replies (pipe + LIGGGHTS), s.
    pub wait_seconds: f64,
    /// Requests sent.
    pub requests: u64,
}

/// The last `n` lines of a file (or why it cannot be read).
pub fn tail(path: &Path, n: usize) -> String {
    match std::fs::read(path) {
        Ok(bytes) => {
            let t = String::from_utf8_lossy(&bytes);
            let lines: Vec<&str> = t.lines().collect();
            let start = lines.len().saturating_sub(n);
            lines[start..].join("\n")
        }
        Err(e) => format!("({} unreadable: {e})", path.display()),
    }
}

fn describe(req: &Request) -> String {
    match req {
        Request::Open { args } => format!("open LIGGGHTS {}", args.join(" ")),
        Request::Command { line } => line.clone(),
        Request::Exchange { steps, tags, .. } => {
            format!("drag exchange for {} atoms + run {steps}", tags.len())
        }
        Request::SetVelocity { tags, .. } => format!("set velocity of {} atoms", tags.len()),
        Request::State => "read atom state".into(),
        Request::File { path } => format!("read input file {path}"),
        Request::Close => "close".into(),
    }
}

impl Worker {
    /// Starts `exe liggghts-worker` with working directory `dir` (the case folder). Its stderr
    /// goes to `dir/worker.log`. LIGGGHTS is opened with `-screen screen -log log` (in `dir`).
    /// `library`: a library file to load instead of the soname.
    pub fn start(
        exe: &Path,
        dir: &Path,
        screen: &str,
        log: &str,
        library: Option<&Path>,
    ) -> Result<Worker, WorkerError> {
        let command = format!("{} liggghts-worker", exe.display());
        let spawn_err = |source| WorkerError::Spawn {
            command: command.clone(),
            source,
        };
        let err_log = std::fs::File::create(dir.join("worker.log")).map_err(spawn_err)?;
        let mut cmd = Command::new(exe);
        if let Some(lib) = library {
            cmd.env(super::api::LIBRARY_ENV, lib);
        }
        let parent = std::process::id() as libc::pid_t;
        // SAFETY: the closure only makes async-signal-safe calls (proc/orphan.rs).
        unsafe {
            cmd.pre_exec(move || crate::proc::orphan::die_with_parent(parent));
        }
        let mut child = cmd
            .arg("liggghts-worker")
            .current_dir(dir)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(err_log)
            .process_group(0)
            .spawn()
            .map_err(spawn_err)?;
        let tx = BufWriter::new(child.stdin.take().expect("piped"));
        let rx = BufReader::new(child.stdout.take().expect("piped"));
        let mut w = Worker {
            child,
            tx,
            rx,
            dir: dir.to_path_buf(),
            screen: dir.join(screen),
            wait_seconds: 0.0,
            requests: 0,
        };
        w.ok(&Request::Open {
            args: vec![
                "-screen".into(),
                screen.to_string(),
                "-log".into(),
                log.to_string(),
            ],
        })?;
        Ok(w)
    }

    fn died(&mut self, req: &Request) -> WorkerError {
        // The worker may still be writing its last words; wait for it to end.
        let status = match self.child.wait() {
            Ok(s) => s.to_string(),
            Err(e) => format!("status unknown: {e}"),
        };
        WorkerError::Died {
            status,
            request: describe(req),
            dir: self.dir.display().to_string(),
            screen: self.screen.display().to_string(),
            tail: tail(&self.screen, TAIL_LINES),
        }
    }

    /// Sends one request and waits for its reply.
    pub fn call(&mut self, req: &Request) -> Result<Reply, WorkerError> {
        let start = Instant::now();
        self.requests += 1;
        if req.write(&mut self.tx).is_err() {
            return Err(self.died(req));
        }
        let reply = match Reply::read(&mut self.rx) {
            Ok(Some(r)) => r,
            Ok(None) | Err(_) => return Err(self.died(req)),
        };
        self.wait_seconds += start.elapsed().as_secs_f64();
        if let Reply::Error(message) = reply {
            return Err(WorkerError::Refused {
                message,
                request: describe(req),
                screen: self.screen.display().to_string(),
            });
        }
        Ok(reply)
    }

    /// A request that replies `Ok`.
    pub fn ok(&mut self, req: &Request) -> Result<(), WorkerError> {
        match self.call(req)? {
            Reply::Ok => Ok(()),
            _ => Err(WorkerError::Unexpected(describe(req))),
        }
    }

    /// A request that replies with the state.
    pub fn state(&mut self, req: &Request) -> Result<State, WorkerError> {
        match self.call(req)? {
            Reply::State(s) => Ok(s),
            _ => Err(WorkerError::Unexpected(describe(req))),
        }
    }

    /// One input line.
    pub fn command(&mut self, line: &str) -> Result<(), WorkerError> {
        self.ok(&Request::Command {
            line: line.to_string(),
        })
    }

    /// Closes LIGGGHTS and waits for the worker to exit.
    pub fn shutdown(&mut self) -> Result<(), WorkerError> {
        self.ok(&Request::Close)?;
        let _ = self.child.wait();
        Ok(())
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            // SAFETY: kill of the worker's own process group (it was started with pgid = pid).
            unsafe {
                libc::kill(-(self.child.id() as i32), libc::SIGKILL);
            }
            let _ = self.child.wait();
        }
    }
}
