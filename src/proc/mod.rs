//! External programs: finding them on PATH, probing their versions, and (for the solver runs)
//! supervising them.

pub mod limit;
pub mod orphan;
pub mod probe;
pub mod supervise;
