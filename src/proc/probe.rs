//! Find an external program and read its version, with a timeout (used by `poretrap doctor`).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The first executable called `name` on `PATH` (or `path_var` when given).
pub fn find_on_path(name: &str, path_var: Option<&std::ffi::OsStr>) -> Option<PathBuf> {
    let path = path_var
        .map(|p| p.to_os_string())
        .or_else(|| std::env::var_os("PATH"))?;
    std::env::split_paths(&path)
        .map(|dir| dir.join(name))
        .find(|candidate| is_executable(candidate))
}

fn is_executable(path: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(path)
        .map(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
        .unwrap_or(false)
}

/// Output of a short command run to completion (or killed at the timeout).
#[derive(Debug, Clone)]
pub struct ProbeOutput {
    pub status: Option<i32>,
    pub stdout: String,
    pub stderr: String,
    pub timed_out: bool,
}

/// Run `program args` with `env`, stdin closed, for at most `timeout`.
pub fn run_probe(
    program: &Path,
    args: &[&str],
    env: &[(&str, &str)],
    timeout: Duration,
) -> std::io::Result<ProbeOutput> {
    let mut cmd = Command::new(program);
    cmd.args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    for (k, v) in env {
        cmd.env(k, v);
    }
    let mut child = cmd.spawn()?;
    let mut stdout = child.stdout.take();
    let mut stderr = child.stderr.take();
    let out_thread = std::thread::spawn(move || read_all(stdout.as_mut()));
    let err_thread = std::thread::spawn(move || read_all(stderr.as_mut()));
    let start = Instant::now();
    let mut timed_out = false;
    let status = loop {
        if let Some(s) = child.try_wait()? {
            break s.code();
        }
        if start.elapsed() > timeout {
            let _ = child.kill();
            let _ = child.wait();
            timed_out = true;
            break None;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    Ok(ProbeOutput {
        status,
        stdout: out_thread.join().unwrap_or_default(),
        stderr: err_thread.join().unwrap_or_default(),
        timed_out,
    })
}

fn read_all<R: std::io::Read>(r: Option<&mut R>) -> String {
    let mut buf = Vec::new();
    if let Some(r) = r {
        let _ = r.read_to_end(&mut buf);
    }
    String::from_utf8_lossy(&buf).into_owned()
}

/// The first token in `text` that looks like a version number (`4.8.4`, `v1912`, `3.8.0`).
pub fn first_version(text: &str) -> Option<String> {
    text.split(|c: char| c.is_whitespace() || c == ',' || c == '(' || c == ')' || c == '\'')
        .map(|t| t.trim_matches(|c: char| c == ':' || c == ';'))
        .find(|t| {
            let t = t.strip_prefix('v').unwrap_or(t);
            !t.is_empty()
                && t.chars().next().is_some_and(|c| c.is_ascii_digit())
                && (t.contains('.') || t.len() == 4)
                && t.chars().all(|c| c.is_ascii_digit() || c == '.')
        })
        .map(str::to_string)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn versions_are_found_in_banners() {
        assert_eq!(first_version("4.8.4").as_deref(), Some("4.8.4"));
        assert_eq!(
            first_version("mpirun (Open MPI) 4.1.4\n").as_deref(),
            Some("4.1.4")
        );
        assert_eq!(first_version("OpenFOAM-v1912").as_deref(), None);
        assert_eq!(
            first_version("Build  : v1912 OPENFOAM=1912").as_deref(),
            Some("v1912")
        );
        assert_eq!(
            first_version("LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0, compiled").as_deref(),
            Some("3.8.0")
        );
    }

    #[test]
    fn probe_runs_and_times_out() {
        let sh = find_on_path("sh", None).expect("sh on PATH");
        let out = run_probe(&sh, &["-c", "echo 1.2.3"], &[], Duration::from_secs(5)).unwrap();
        assert_eq!(out.status, Some(0));
        assert_eq!(out.stdout.trim(), "1.2.3");
        let slow = run_probe(&sh, &["-c", "sleep 5"], &[], Duration::from_millis(100)).unwrap();
        assert!(slow.timed_out);
    }
}
