//! The LIGGGHTS worker: `poretrap liggghts-worker`, a child process that owns the LIGGGHTS
//! instance and answers the requests of `wire.rs` on its stdin/stdout.
//!
//! Why a child process: LIGGGHTS ends the process with `exit()` on any input error (and a bad
//! state can segfault); in a child that only ends the worker, and the parent reports the
//! command it was running and the tail of LIGGGHTS' screen file. The protocol keeps its own
//! copy of stdout; fd 1 is pointed at stderr so that anything LIGGGHTS prints cannot corrupt it.

use super::api::Liggghts;
use super::wire::{Reply, Request, State};
use std::collections::HashMap;
use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
use std::os::fd::FromRawFd;
use std::time::Instant;

/// Serves requests until the parent closes the pipe or sends `Close`. Returns the exit code.
pub fn serve() -> i32 {
    // SAFETY: plain fd juggling before any other thread exists in this process.
    let (input, output) = unsafe {
        let proto_in = libc::dup(0);
        let proto_out = libc::dup(1);
        if proto_in < 0 || proto_out < 0 {
            eprintln!("liggghts-worker: cannot duplicate stdin/stdout");
            return 2;
        }
        libc::dup2(2, 1);
        let null = libc::open(c"/dev/null".as_ptr(), libc::O_RDONLY);
        if null >= 0 {
            libc::dup2(null, 0);
            libc::close(null);
        }
        (File::from_raw_fd(proto_in), File::from_raw_fd(proto_out))
    };
    let mut input = BufReader::new(input);
    let mut output = BufWriter::new(output);
    let mut lmp: Option<Liggghts> = None;
    loop {
        let req = match Request::read(&mut input) {
            Ok(Some(r)) => r,
            Ok(None) => return 0,
            Err(e) => {
                eprintln!("liggghts-worker: bad request: {e}");
                return 2;
            }
        };
        let close = req == Request::Close;
        let reply = handle(&mut lmp, req);
        if reply.write(&mut output).is_err() {
            return 2;
        }
        if close {
            drop(lmp.take());
            let _ = output.flush();
            return 0;
        }
    }
}

fn handle(lmp: &mut Option<Liggghts>, req: Request) -> Reply {
    if let Request::Open { args } = &req {
        return match Liggghts::open(args) {
            Ok(l) => {
                *lmp = Some(l);
                Reply::Ok
            }
            Err(e) => Reply::Error(e.to_string()),
        };
    }
    if req == Request::Close {
        return Reply::Ok;
    }
    let Some(l) = lmp.as_mut() else {
        return Reply::Error("LIGGGHTS is not open yet".into());
    };
    match run(l, req) {
        Ok(r) => r,
        Err(e) => Reply::Error(e),
    }
}

fn index_of(l: &mut Liggghts) -> Result<HashMap<i32, usize>, String> {
    let n = l.nlocal();
    // SAFETY: n = nlocal; the slice is dropped before the next LIGGGHTS call.
    let tags = unsafe { l.tags(n) }.map_err(|e| e.to_string())?;
    Ok(tags.iter().enumerate().map(|(i, &t)| (t, i)).collect())
}

fn lookup(map: &HashMap<i32, usize>, tag: i32) -> Result<usize, String> {
    map.get(&tag)
        .copied()
        .ok_or_else(|| format!("LIGGGHTS has no atom with id {tag}"))
}

fn state(l: &mut Liggghts, run_seconds: f64) -> Result<State, String> {
    let n = l.nlocal();
    let e = |e: super::api::ApiError| e.to_string();
    // SAFETY: n = nlocal; copies are taken before the next LIGGGHTS call.
    unsafe {
        Ok(State {
            tags: l.tags(n).map_err(e)?.to_vec(),
            x: l.atom_vec3("x", n).map_err(e)?.to_vec(),
            v: l.atom_vec3("v", n).map_err(e)?.to_vec(),
            omega: l.atom_vec3("omega", n).map_err(e)?.to_vec(),
            run_seconds,
        })
    }
}

fn run(l: &mut Liggghts, req: Request) -> Result<Reply, String> {
    let e = |e: super::api::ApiError| e.to_string();
    match req {
        Request::Command { line } => {
            l.command(&line).map_err(e)?;
            Ok(Reply::Ok)
        }
        Request::Exchange {
            steps,
            setup,
            tags,
            ksl,
            uf,
        } => {
            if ksl.len() != tags.len() || uf.len() != 3 * tags.len() {
                return Err("exchange: Ksl and uf do not match the tags".into());
            }
            let start = Instant::now();
            if setup {
                // Setup first: it resets the per-atom properties of atoms created since the
                // last run, so Ksl and uf are written after it.
                l.command("run 0 pre yes post no").map_err(e)?;
            }
            let map = index_of(l)?;
            let n = l.nlocal();
            {
                // SAFETY: n = nlocal; the slices are dropped before the run below.
                let k = unsafe { l.fix_scalar("Ksl", n) }.map_err(e)?;
                for (t, &val) in tags.iter().zip(&ksl) {
                    k[lookup(&map, *t)?] = val;
                }
                let u = unsafe { l.fix_vec3("uf", n) }.map_err(e)?;
                for (j, t) in tags.iter().enumerate() {
                    let i = lookup(&map, *t)?;
                    u[3 * i..3 * i + 3].copy_from_slice(&uf[3 * j..3 * j + 3]);
                }
            }
            if steps > 0 {
                l.command(&format!("run {steps} pre no post no"))
                    .map_err(e)?;
            }
            let secs = start.elapsed().as_secs_f64();
            Ok(Reply::State(state(l, secs)?))
        }
        Request::SetVelocity { tags, v, omega } => {
            if v.len() != 3 * tags.len() || omega.len() != 3 * tags.len() {
                return Err("set velocity: v and omega do not match the tags".into());
            }
            let map = index_of(l)?;
            let n = l.nlocal();
            // SAFETY: n = nlocal; slices dropped before the next LIGGGHTS call.
            let vv = unsafe { l.atom_vec3("v", n) }.map_err(e)?;
            for (j, t) in tags.iter().enumerate() {
                let i = lookup(&map, *t)?;
                vv[3 * i..3 * i + 3].copy_from_slice(&v[3 * j..3 * j + 3]);
            }
            let ww = unsafe { l.atom_vec3("omega", n) }.map_err(e)?;
            for (j, t) in tags.iter().enumerate() {
                let i = lookup(&map, *t)?;
                ww[3 * i..3 * i + 3].copy_from_slice(&omega[3 * j..3 * j + 3]);
            }
            Ok(Reply::Ok)
        }
        Request::State => Ok(Reply::State(state(l, 0.0)?)),
        Request::File { path } => {
            l.file(&path).map_err(e)?;
            Ok(Reply::Ok)
        }
        Request::Open { .. } | Request::Close => Ok(Reply::Ok),
    }
}

/// Flushes stdout-like buffers of C code before exiting (LIGGGHTS writes its screen file
/// through stdio).
pub fn flush_c_stdio() {
    // SAFETY: fflush(NULL) flushes every open C stream.
    unsafe {
        libc::fflush(std::ptr::null_mut());
    }
    let _ = std::io::stderr().flush();
}
