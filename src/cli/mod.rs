//! Subcommands: each file holds its arguments and hands them to the library.

pub mod check;
pub mod collect;
pub mod compare;
pub mod constitutive;
pub mod convergence;
pub mod doctor;
pub mod export;
pub mod generate;
pub mod image_args;
pub mod inspect;
pub mod plan;
pub mod post;
pub mod run;
pub mod sweep;

/// Parse "200,200,200" (or "200x200x200") as voxel dims.
pub fn parse_dims(text: &str) -> Result<[usize; 3], String> {
    let parts: Vec<&str> = text
        .split([',', 'x', ' '])
        .filter(|p| !p.is_empty())
        .collect();
    let bad = || format!("expected three voxel counts such as 200,200,200, got '{text}'");
    if parts.len() != 3 {
        return Err(bad());
    }
    let mut dims = [0usize; 3];
    for (d, p) in dims.iter_mut().zip(parts) {
        *d = p.trim().parse().map_err(|_| bad())?;
    }
    Ok(dims)
}
