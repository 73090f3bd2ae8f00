//! One supervised external process under tokio: shown command line, working directory, a log
//! file per step, a timeout, progress read line by line, and the whole process group stopped
//! (SIGTERM, a grace period, then SIGKILL) on timeout, cancellation or a dropped future.

use std::ffi::{OsStr, OsString};
use std::fmt;
use std::path::{Path, PathBuf};
use std::process::{ExitStatus, Stdio};
use std::time::{Duration, Instant};

use std::io::Write as _;

use tokio::io::{AsyncBufReadExt, AsyncRead, BufReader};
use tokio::sync::{mpsc, watch};

/// Lines of the log shown in a [`ProcessError`].
pub const TAIL_LINES: usize = 20;

/// Time between SIGTERM and SIGKILL when a process group is stopped.
pub const GRACE: Duration = Duration::from_secs(3);

/// Program, arguments, environment and working directory of one step, plus where its output
/// goes. `Display` shows the command as it could be pasted into a shell.
#[derive(Clone, Debug)]
pub struct ProcessBuilder {
    program: OsString,
    args: Vec<OsString>,
    env: Vec<(OsString, OsString)>,
    cwd: PathBuf,
    log: Option<PathBuf>,
    timeout: Option<Duration>,
}

/// What a line handler asks the supervisor to do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LineAction {
    Continue,
    /// Send this signal to the process group (e.g. SIGUSR1 for OpenFOAM's stop-at-write-now).
    Signal(i32),
}

/// A cancellation flag shared by every step of a run.
#[derive(Clone, Debug)]
pub struct Cancel {
    rx: watch::Receiver<bool>,
    tx: std::sync::Arc<watch::Sender<bool>>,
}

impl Default for Cancel {
    fn default() -> Self {
        Self::new()
    }
}

impl Cancel {
    pub fn new() -> Self {
        let (tx, rx) = watch::channel(false);
        Cancel {
            rx,
            tx: std::sync::Arc::new(tx),
        }
    }

    pub fn cancel(&self) {
        let _ = self.tx.send(true);
    }

    pub fn is_cancelled(&self) -> bool {
        *self.rx.borrow()
    }

    async fn cancelled(&self) {
        let mut rx = self.rx.clone();
        let _ = rx.wait_for(|&c| c).await;
    }
}

/// A step that ran to a zero exit status.
#[derive(Clone, Debug)]
pub struct Finished {
    pub status: ExitStatus,
    pub elapsed: Duration,
    pub log: Option<PathBuf>,
}

/// Why a step failed.
#[derive(Debug)]
pub enum Failure {
    Spawn(std::io::Error),
    Io(std::io::Error),
    Exit(ExitStatus),
    Timeout(Duration),
    Cancelled,
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::Spawn(e) => write!(f, "could not be started: {e}"),
            Failure::Io(e) => write!(f, "failed while its output was read: {e}"),
            Failure::Exit(s) => {
                match (s.code(), std::os::unix::process::ExitStatusExt::signal(s)) {
                    (Some(c), _) => write!(f, "exited with status {c}"),
                    (None, Some(sig)) => {
                        write!(f, "was killed by signal {sig} ({})", signal_name(sig))
                    }
                    _ => write!(f, "ended with {s}"),
                }
            }
            Failure::Timeout(t) => {
                write!(f, "timed out after {:.0} s and was killed", t.as_secs_f64())
            }
            Failure::Cancelled => write!(f, "was cancelled and killed"),
        }
    }
}

/// A failed external step: the command, where it ran, how it ended and the end of its log.
#[derive(Debug)]
pub struct ProcessError {
    pub command: String,
    pub cwd: PathBuf,
    pub failure: Failure,
    pub log: Option<PathBuf>,
    pub tail: Vec<String>,
}

impl fmt::Display for ProcessError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "process didn't exit successfully: `{}` (in {}) {}",
            self.command,
            self.cwd.display(),
            self.failure
        )?;
        if !self.tail.is_empty() {
            match &self.log {
                Some(log) => write!(
                    f,
                    "\n--- last {} lines of {} ---",
                    self.tail.len(),
                    log.display()
                )?,
                None => write!(f, "\n--- last {} lines of output ---", self.tail.len())?,
            }
            for line in &self.tail {
                write!(f, "\n{line}")?;
            }
        }
        Ok(())
    }
}

impl std::error::Error for ProcessError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.failure {
            Failure::Spawn(e) | Failure::Io(e) => Some(e),
            _ => None,
        }
    }
}

impl ProcessBuilder {
    pub fn new(program: impl AsRef<OsStr>) -> Self {
        ProcessBuilder {
            program: program.as_ref().to_os_string(),
            args: Vec::new(),
            env: Vec::new(),
            cwd: PathBuf::from("."),
            log: None,
            timeout: None,
        }
    }

    pub fn arg(mut self, a: impl AsRef<OsStr>) -> Self {
        self.args.push(a.as_ref().to_os_string());
        self
    }

    pub fn args<I, S>(mut self, args: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: AsRef<OsStr>,
    {
        self.args
            .extend(args.into_iter().map(|a| a.as_ref().to_os_string()));
        self
    }

    pub fn env(mut self, key: impl AsRef<OsStr>, value: impl AsRef<OsStr>) -> Self {
        self.env
            .push((key.as_ref().to_os_string(), value.as_ref().to_os_string()));
        self
    }

    pub fn cwd(mut self, dir: impl AsRef<Path>) -> Self {
        self.cwd = dir.as_ref().to_path_buf();
        self
    }

    /// stdout and stderr of the process, merged line by line, go to this file (truncated).
    pub fn log_file(mut self, path: impl AsRef<Path>) -> Self {
        self.log = Some(path.as_ref().to_path_buf());
        self
    }

    pub fn timeout(mut self, t: Duration) -> Self {
        self.timeout = Some(t);
        self
    }

    pub fn get_program(&self) -> &OsStr {
        &self.program
    }

    pub fn get_args(&self) -> &[OsString] {
        &self.args
    }

    pub fn get_cwd(&self) -> &Path {
        &self.cwd
    }

    pub fn get_log(&self) -> Option<&Path> {
        self.log.as_deref()
    }

    /// Run to completion without looking at the output.
    pub async fn run(&self, cancel: &Cancel) -> Result<Finished, ProcessError> {
        self.run_with(cancel, |_| LineAction::Continue).await
    }

    /// Run to completion; `on_line` sees every line of stdout and stderr as it arrives.
    pub async fn run_with(
        &self,
        cancel: &Cancel,
        mut on_line: impl FnMut(&str) -> LineAction,
    ) -> Result<Finished, ProcessError> {
        let start = Instant::now();
        let mut tail = Tail::new(TAIL_LINES);
        let mut log = match &self.log {
            Some(path) => match std::fs::File::create(path) {
                Ok(f) => Some(std::io::BufWriter::new(f)),
                Err(e) => return Err(self.error(Failure::Io(e), tail)),
            },
            None => None,
        };

        let mut cmd = tokio::process::Command::new(&self.program);
        cmd.args(&self.args)
            .current_dir(&self.cwd)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .process_group(0)
            .kill_on_drop(true);
        for (k, v) in &self.env {
            cmd.env(k, v);
        }
        let parent = std::process::id() as libc::pid_t;
        // SAFETY: the closure only makes async-signal-safe calls (orphan.rs).
        unsafe {
            cmd.pre_exec(move || super::orphan::die_with_parent(parent));
        }
        let mut child = match cmd.spawn() {
            Ok(c) => c,
            Err(e) => return Err(self.error(Failure::Spawn(e), tail)),
        };
        // The child leads its own group (process_group(0)), so its pid is the group id.
        let pgid = child.id().map(|p| p as libc::pid_t);
        let group = GroupGuard {
            pgid,
            _listed: pgid.map(super::orphan::register),
        };

        let (tx, mut rx) = mpsc::channel::<std::io::Result<String>>(1024);
        if let Some(out) = child.stdout.take() {
            tokio::spawn(forward_lines(out, tx.clone()));
        }
        if let Some(err) = child.stderr.take() {
            tokio::spawn(forward_lines(err, tx.clone()));
        }
        drop(tx);

        let deadline = self.timeout.map(|t| tokio::time::Instant::now() + t);
        let sleep_until = async {
            match deadline {
                Some(d) => tokio::time::sleep_until(d).await,
                None => std::future::pending().await,
            }
        };
        tokio::pin!(sleep_until);

        // Once the leader has exited, what is left of its group gets GRACE to close the pipes.
        let drain = tokio::time::sleep(Duration::from_secs(365 * 86400));
        tokio::pin!(drain);

        let mut streams_open = true;
        let mut status: Option<ExitStatus> = None;
        let failure = loop {
            tokio::select! {
                line = rx.recv(), if streams_open => match line {
                    Some(Ok(line)) => {
                        if let Some(log) = log.as_mut() {
                            // Flushed per line so that the log can be followed while it runs.
                            let r = writeln!(log, "{line}").and_then(|_| log.flush());
                            if let Err(e) = r {
                                break Some(Failure::Io(e));
                            }
                        }
                        if let LineAction::Signal(sig) = on_line(&line) {
                            group.signal(sig);
                        }
                        tail.push(line);
                    }
                    Some(Err(e)) => break Some(Failure::Io(e)),
                    None => {
                        streams_open = false;
                        if status.is_some() {
                            break None;
                        }
                    }
                },
                s = child.wait(), if status.is_none() => match s {
                    Ok(s) => {
                        status = Some(s);
                        if !streams_open {
                            break None;
                        }
                        drain.as_mut().reset(tokio::time::Instant::now() + GRACE);
                    }
                    Err(e) => break Some(Failure::Io(e)),
                },
                _ = &mut drain, if status.is_some() => {
                    group.signal(libc::SIGKILL);
                    break None;
                }
                _ = &mut sleep_until => break Some(Failure::Timeout(self.timeout.unwrap_or_default())),
                _ = cancel.cancelled() => break Some(Failure::Cancelled),
            }
        };
        if let Some(log) = log.as_mut() {
            let _ = log.flush();
        }
        if let Some(failure) = failure {
            // Also stops grandchildren (mpirun's ranks) that may still hold the pipes open.
            group.stop(&mut child).await;
            return Err(self.error(failure, tail));
        }
        let status = status.expect("loop ends with a status");
        // Nothing of the group may outlive its step.
        group.signal(libc::SIGKILL);
        if !status.success() {
            return Err(self.error(Failure::Exit(status), tail));
        }
        Ok(Finished {
            status,
            elapsed: start.elapsed(),
            log: self.log.clone(),
        })
    }

    fn error(&self, failure: Failure, tail: Tail) -> ProcessError {
        ProcessError {
            command: self.to_string(),
            cwd: self.cwd.clone(),
            failure,
            log: self.log.clone(),
            tail: tail.into_lines(),
        }
    }
}

impl fmt::Display for ProcessBuilder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, v) in &self.env {
            write!(f, "{}={} ", k.to_string_lossy(), shell_escape(v))?;
        }
        write!(f, "{}", shell_escape(&self.program))?;
        for a in &self.args {
            write!(f, " {}", shell_escape(a))?;
        }
        Ok(())
    }
}

/// `word` quoted for a POSIX shell when it needs it.
pub fn shell_escape(word: &OsStr) -> String {
    let s = word.to_string_lossy();
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
    if plain {
        s.into_owned()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

async fn forward_lines<R: AsyncRead + Unpin>(r: R, tx: mpsc::Sender<std::io::Result<String>>) {
    let mut reader = BufReader::new(r);
    let mut buf = Vec::new();
    loop {
        buf.clear();
        match reader.read_until(b'\n', &mut buf).await {
            Ok(0) => return,
            Ok(_) => {
                while buf.last().is_some_and(|&b| b == b'\n' || b == b'\r') {
                    buf.pop();
                }
                let line = String::from_utf8_lossy(&buf).into_owned();
                if tx.send(Ok(line)).await.is_err() {
                    return;
                }
            }
            Err(e) => {
                let _ = tx.send(Err(e)).await;
                return;
            }
        }
    }
}

/// Kills the child's process group when dropped (a cancelled future, a panic) unless disarmed.
struct GroupGuard {
    pgid: Option<libc::pid_t>,
    _listed: Option<super::orphan::Registered>,
}

impl GroupGuard {
    fn signal(&self, sig: i32) {
        if let Some(pgid) = self.pgid {
            // SAFETY: killpg only sends a signal; a group that is gone gives ESRCH, ignored.
            unsafe {
                libc::killpg(pgid, sig);
            }
        }
    }

    /// SIGTERM to the group, up to [`GRACE`] for the leader to exit, then SIGKILL.
    async fn stop(&self, child: &mut tokio::process::Child) {
        self.signal(libc::SIGTERM);
        if tokio::time::timeout(GRACE, child.wait()).await.is_err() {
            self.signal(libc::SIGKILL);
            let _ = child.wait().await;
        }
        self.signal(libc::SIGKILL);
    }
}

impl Drop for GroupGuard {
    fn drop(&mut self) {
        self.signal(libc::SIGKILL);
    }
}

/// The last `n` lines seen.
struct Tail {
    n: usize,
    lines: std::collections::VecDeque<String>,
}

impl Tail {
    fn new(n: usize) -> Self {
        Tail {
            n,
            lines: std::collections::VecDeque::with_capacity(n),
        }
    }

    fn push(&mut self, line: String) {
        if self.lines.len() == self.n {
            self.lines.pop_front();
        }
        self.lines.push_back(line);
    }

    fn into_lines(self) -> Vec<String> {
        self.lines.into()
    }
}

fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGFPE => "SIGFPE, floating point exception: the solution diverged",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGABRT => "SIGABRT",
        libc::SIGINT => "SIGINT",
        _ => "signal",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_display_shell_escaped() {
        let p = ProcessBuilder::new("postProcess")
            .args(["-latestTime", "-func", "flowRatePatch(name=outlet)"])
            .env("OMPI_ALLOW_RUN_AS_ROOT", "1");
        assert_eq!(
            p.to_string(),
            "OMPI_ALLOW_RUN_AS_ROOT=1 postProcess -latestTime -func 'flowRatePatch(name=outlet)'"
        );
        assert_eq!(shell_escape(OsStr::new("it's")), r"'it'\''s'");
    }

    #[tokio::test]
    async fn log_tail_and_status_are_reported() {
        let dir = tempfile::tempdir().unwrap();
        let p = ProcessBuilder::new("sh")
            .args([
                "-c",
                "for i in $(seq 1 30); do echo line $i; done; echo oops >&2; exit 3",
            ])
            .cwd(dir.path())
            .log_file(dir.path().join("log.test"));
        let err = p.run(&Cancel::new()).await.unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("`sh -c 'for i in"), "{msg}");
        assert!(msg.contains("exited with status 3"), "{msg}");
        assert!(
            msg.contains("oops") && msg.contains("line 30") && !msg.contains("line 10\n"),
            "{msg}"
        );
        assert_eq!(err.tail.len(), TAIL_LINES);
        let log = std::fs::read_to_string(dir.path().join("log.test")).unwrap();
        assert_eq!(log.lines().count(), 31);
    }

    #[tokio::test]
    async fn timeout_kills_the_whole_group() {
        let dir = tempfile::tempdir().unwrap();
        let pidfile = dir.path().join("grandchild.pid");
        // A grandchild in the same group: it must die with its parent.
        let script = format!("sleep 30 & echo $! > {}; wait", pidfile.display());
        let p = ProcessBuilder::new("sh")
            .args(["-c", &script])
            .timeout(Duration::from_millis(500));
        let t = Instant::now();
        let err = p.run(&Cancel::new()).await.unwrap_err();
        assert!(matches!(err.failure, Failure::Timeout(_)), "{err}");
        assert!(t.elapsed() < Duration::from_secs(10));
        let pid: i32 = std::fs::read_to_string(&pidfile)
            .unwrap()
            .trim()
            .parse()
            .unwrap();
        tokio::time::sleep(Duration::from_millis(200)).await;
        // Gone, or a zombie waiting for a reaper (state Z in /proc/<pid>/stat).
        let state = std::fs::read_to_string(format!("/proc/{pid}/stat"))
            .ok()
            .and_then(|s| s.rsplit(')').next().map(|r| r.trim().chars().next()))
            .flatten();
        assert!(
            matches!(state, None | Some('Z')),
            "grandchild {pid} survived: {state:?}"
        );
    }

    #[tokio::test]
    async fn a_leftover_grandchild_does_not_hold_the_step() {
        // The leader exits at once; its background child keeps stdout open for 30 s.
        let p = ProcessBuilder::new("sh").args(["-c", "sleep 30 & echo done"]);
        let t = Instant::now();
        let fin = p.run(&Cancel::new()).await.unwrap();
        assert!(fin.status.success());
        assert!(
            t.elapsed() < GRACE + Duration::from_secs(3),
            "{:?}",
            t.elapsed()
        );
    }

    #[tokio::test]
    async fn cancel_stops_and_lines_can_signal() {
        let cancel = Cancel::new();
        let c2 = cancel.clone();
        let p = ProcessBuilder::new("sh").args(["-c", "echo ready; sleep 30"]);
        let err = p
            .run_with(&cancel, |line| {
                if line == "ready" {
                    c2.cancel();
                }
                LineAction::Continue
            })
            .await
            .unwrap_err();
        assert!(matches!(err.failure, Failure::Cancelled), "{err}");

        // A handler that asks for SIGUSR1 ends a shell that traps it with exit 0.
        let p = ProcessBuilder::new("sh").args([
            "-c",
            "trap 'echo got; exit 0' USR1; echo ready; while true; do sleep 0.05; done",
        ]);
        let fin = p
            .run_with(&Cancel::new(), |line| {
                if line == "ready" {
                    LineAction::Signal(libc::SIGUSR1)
                } else {
                    LineAction::Continue
                }
            })
            .await
            .unwrap();
        assert!(fin.status.success());
    }
}
