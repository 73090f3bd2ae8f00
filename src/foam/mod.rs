//! OpenFOAM: dictionary writing, case rendering from templates/openfoam/, running the steps
//! under supervision, and reading the results back.

pub mod case;
pub mod dict;
pub mod results;
pub mod run;
pub mod template;
pub mod tet_case;
pub mod warm;
