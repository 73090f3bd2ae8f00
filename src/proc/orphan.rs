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
