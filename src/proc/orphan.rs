//! Children never outlive poretrap: every external process is started with the parent-death
//! signal (Linux prctl(PR_SET_PDEATHSIG)) set to SIGTERM, so when poretrap ends for any reason
//! (SIGKILL, SIGTERM's default action, a panic) the kernel stops the child, and mpirun passes
//! that on to its ranks.

use std::io;

/// To run in the child between fork and exec (`CommandExt::pre_exec`): ask for SIGTERM when
/// the parent dies, and exit at once if it died before the request was made (the child was
/// then re-parented and would never get the signal). Async-signal-safe: two syscalls.
pub fn die_with_parent(parent: libc::pid_t) -> io::Result<()> {
    // SAFETY: prctl and getppid are async-signal-safe and touch no memory of ours.
    unsafe {
        if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM as libc::c_ulong) != 0 {
            return Err(io::Error::last_os_error());
        }
        if libc::getppid() != parent {
            libc::_exit(143);
        }
    }
    Ok(())
}

/// The process groups of the external programs running now (each leads its own group).
static GROUPS: std::sync::Mutex<Vec<libc::pid_t>> = std::sync::Mutex::new(Vec::new());

/// A started child's process group, listed for [`terminate_all`] until dropped.
pub struct Registered(libc::pid_t);

/// List `pgid` (a child that leads its own group) until the returned guard is dropped.
pub fn register(pgid: libc::pid_t) -> Registered {
    GROUPS.lock().unwrap_or_else(|e| e.into_inner()).push(pgid);
    Registered(pgid)
}

impl Drop for Registered {
    fn drop(&mut self) {
        let mut groups = GROUPS.lock().unwrap_or_else(|e| e.into_inner());
        groups.retain(|&g| g != self.0);
    }
}

/// Forward `signal` to the whole process group of every external program running now (a
/// SIGTERM or SIGINT to poretrap that ends the run: mpirun's ranks and gmsh's threads get it
/// too, not only the direct child that the parent-death signal reaches). Returns how many
/// groups were signalled.
pub fn terminate_all(signal: i32) -> usize {
    let groups = GROUPS.lock().unwrap_or_else(|e| e.into_inner());
    for &g in groups.iter() {
        // SAFETY: killpg only sends a signal; a group that is gone gives ESRCH, ignored.
        unsafe {
            libc::killpg(g, signal);
        }
    }
    groups.len()
}
