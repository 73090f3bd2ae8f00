//! The parent's end of the worker: spawns `poretrap liggghts-worker` in its own process group,
//! speaks `wire.rs` over its pipes, and turns a worker that died into an error that shows the
//! request it was serving and the tail of LIGGGHTS' screen file. Every request has a wall-clock
//! limit (`proc::limit`: the manifest's step_time_limit, else 10 × its estimate from
//! [`S_PER_STEP`] and [`S_PER_ATOM_STEP`], at least 10 min); a watchdog thread kills the
//! worker's process group when a request runs past it.

use super::wire::{Reply, Request, State};
use std::io::{BufReader, BufWriter};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use crate::proc::limit::StepLimit;

/// LIGGGHTS' wall time per DEM step for the default limit, s: 11.4 ms measured with a
/// 238,020-triangle wall mesh and 8 atoms (Berea 200³, 30,351 steps in 345.6 s, loaded
/// machine, BENCHMARKS.md); rounded up.
pub const S_PER_STEP: f64 = 0.02;
/// ... and per atom and step, s (generous: pair and wall contacts of a dense bed).
pub const S_PER_ATOM_STEP: f64 = 1e-4;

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
    #[error(transparent)]
    TimedOut(Box<RequestTimedOut>),
    #[error("LIGGGHTS worker: unexpected reply to `{0}`")]
    Unexpected(String),
}

/// A request that ran past its wall-clock limit (its worker was killed).
#[derive(Debug, thiserror::Error)]
#[error("LIGGGHTS was stopped: `{request}` ran past {limit}; the case is kept in {dir}; last lines of {screen}:\n{tail}")]
pub struct RequestTimedOut {
    pub request: String,
    /// [`StepLimit::describe`] of the limit.
    pub limit: String,
    pub dir: String,
    pub screen: String,
    pub tail: String,
}

/// The request in flight, as the watchdog sees it.
#[derive(Default)]
struct Watch {
    deadline: Option<Instant>,
    /// The watchdog killed the worker (the request ran past its deadline).
    fired: bool,
    /// The worker is gone: the watchdog thread ends.
    done: bool,
}

type Shared = Arc<(Mutex<Watch>, Condvar)>;

/// Kills the process group `pgid` when a request's deadline passes; ends when `done` is set.
fn watchdog(pgid: libc::pid_t, shared: Shared) {
    let (lock, cv) = &*shared;
    let mut w = lock.lock().unwrap_or_else(|e| e.into_inner());
    loop {
        if w.done {
            return;
        }
        match w.deadline {
            None => w = cv.wait(w).unwrap_or_else(|e| e.into_inner()),
            Some(d) if Instant::now() >= d => {
                w.deadline = None;
                w.fired = true;
                // SAFETY: kill of the worker's own process group (pgid = its pid), which is
                // still there: the parent reaps it only after setting `done`.
                unsafe {
                    libc::kill(-pgid, libc::SIGKILL);
                }
            }
            Some(d) => {
                let wait = d.saturating_duration_since(Instant::now());
                w = cv
                    .wait_timeout(w, wait)
                    .unwrap_or_else(|e| e.into_inner())
                    .0;
            }
        }
    }
}

/// Estimated wall time of one request: the DEM steps it runs, with `atoms` atoms.
fn estimate(req: &Request, atoms: usize) -> Duration {
    let steps = match req {
        Request::Exchange { steps, .. } => *steps,
        Request::Command { line } => {
            let mut words = line.split_whitespace();
            match (
                words.next(),
                words.next().and_then(|n| n.parse::<u64>().ok()),
            ) {
                (Some("run"), Some(n)) => n,
                _ => 0,
            }
        }
        _ => 0,
    };
    Duration::from_secs_f64(steps as f64 * (S_PER_STEP + atoms as f64 * S_PER_ATOM_STEP))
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
    /// Every request's limit (the manifest's step_time_limit); `None`: from its estimate.
    time_limit: Option<Duration>,
    /// Atoms in LIGGGHTS as of the last state read (for the estimates).
    atoms: usize,
    /// The limit of the request in flight (for the error when it fires).
    limit: Option<StepLimit>,
    watch: Shared,
    watchdog: Option<std::thread::JoinHandle<()>>,
    /// Listed for `proc::orphan::terminate_all` while the worker runs.
    _listed: crate::proc::orphan::Registered,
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
    /// `library`: a library file to load instead of the soname. `time_limit`: every request's
    /// wall-clock limit (`None`: 10 × its estimate, at least 10 min).
    pub fn start(
        exe: &Path,
        dir: &Path,
        screen: &str,
        log: &str,
        library: Option<&Path>,
        time_limit: Option<Duration>,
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
        let watch: Shared = Arc::default();
        let pgid = child.id() as libc::pid_t;
        let shared = watch.clone();
        let watchdog = std::thread::Builder::new()
            .name("liggghts-watchdog".into())
            .spawn(move || watchdog(pgid, shared))
            .map_err(spawn_err)?;
        let mut w = Worker {
            child,
            tx,
            rx,
            dir: dir.to_path_buf(),
            screen: dir.join(screen),
            wait_seconds: 0.0,
            requests: 0,
            time_limit,
            atoms: 0,
            limit: None,
            watch,
            watchdog: Some(watchdog),
            _listed: crate::proc::orphan::register(pgid),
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

    /// Arms (Some) or disarms (None) the watchdog; returns whether it fired.
    fn arm(&self, deadline: Option<Instant>) -> bool {
        let (lock, cv) = &*self.watch;
        let mut w = lock.lock().unwrap_or_else(|e| e.into_inner());
        w.deadline = deadline;
        cv.notify_one();
        w.fired
    }

    /// Stops the watchdog thread (before the worker is reaped: its pgid must not be reused
    /// while the watchdog may still kill it).
    fn stop_watchdog(&mut self) {
        {
            let (lock, cv) = &*self.watch;
            let mut w = lock.lock().unwrap_or_else(|e| e.into_inner());
            w.done = true;
            cv.notify_one();
        }
        if let Some(t) = self.watchdog.take() {
            let _ = t.join();
        }
    }

    fn died(&mut self, req: &Request) -> WorkerError {
        let fired = self.arm(None);
        self.stop_watchdog();
        // The worker may still be writing its last words; wait for it to end.
        let status = match self.child.wait() {
            Ok(s) => s.to_string(),
            Err(e) => format!("status unknown: {e}"),
        };
        if let (true, Some(limit)) = (fired, self.limit) {
            return WorkerError::TimedOut(Box::new(RequestTimedOut {
                request: describe(req),
                limit: limit.describe(),
                dir: self.dir.display().to_string(),
                screen: self.screen.display().to_string(),
                tail: tail(&self.screen, TAIL_LINES),
            }));
        }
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
        let limit = StepLimit::new(self.time_limit, estimate(req, self.atoms));
        self.limit = Some(limit);
        self.arm(Some(start + limit.limit));
        if req.write(&mut self.tx).is_err() {
            return Err(self.died(req));
        }
        let reply = match Reply::read(&mut self.rx) {
            Ok(Some(r)) => r,
            Ok(None) | Err(_) => return Err(self.died(req)),
        };
        self.arm(None);
        self.wait_seconds += start.elapsed().as_secs_f64();
        if let Reply::State(s) = &reply {
            self.atoms = s.tags.len();
        }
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
        self.stop_watchdog();
        let _ = self.child.wait();
        Ok(())
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.stop_watchdog();
        if let Ok(None) = self.child.try_wait() {
            // SAFETY: kill of the worker's own process group (it was started with pgid = pid).
            unsafe {
                libc::kill(-(self.child.id() as i32), libc::SIGKILL);
            }
            let _ = self.child.wait();
        }
    }
}
