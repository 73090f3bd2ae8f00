//! Subcommands: each file holds its arguments and hands them to the library.

pub mod check;
pub mod doctor;
pub mod generate;
pub mod inspect;
