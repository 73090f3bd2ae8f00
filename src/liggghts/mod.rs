//! The external particle path: LIGGGHTS 3.8.0 driven through its C library, behind the same
//! `ParticleSolver` trait as the native DEM.
//!
//! - `deck`, `stl`: the case folder (in.liggghts from `templates/liggghts/`, the wall STL,
//!   in.byhand + Allrun for a rerun by hand);
//! - `api`: the C interface of libliggghts.so.3, loaded at run time (`libloading`), so the default
//!   build needs no LIGGGHTS;
//! - `worker`, `wire`, `client`: LIGGGHTS lives in a child process (`poretrap liggghts-worker`)
//!   speaking a small binary protocol over pipes, so that its `exit()` on an error or a crash
//!   ends only the child, and poretrap reports the command and the tail of LIGGGHTS' screen file;
//! - `solver`: the drag exchange (`couple/cfd` in mpi mode + `couple/cfd/force/implicit`), and
//!   the shared native code for injection, exits, capture and the event record;
//! - `journal`: every command sent, one file per coupling interval, which `in.byhand` replays;
//! - `dump`: reader of the by-hand run's custom dumps.

pub mod api;
pub mod client;
pub mod deck;
pub mod dump;
pub mod journal;
pub mod solver;
pub mod stl;
pub mod wire;
pub mod worker;

pub use solver::{ExchangeStats, LiggghtsError, LiggghtsParticles, LiggghtsSetup};
