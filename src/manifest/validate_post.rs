//! Checks of the `post` section and the post-processing settings built from it.

use super::raw_post::PostSection;
use crate::post::analysis::{CoreSettings, PostSettings};

pub fn validate_post(p: &PostSection) -> Result<PostSettings, String> {
    let count = |key: &str, v: usize, lo: usize, hi: usize| {
        if v < lo || v > hi {
            Err(format!(
                "post.{key}: expected a whole number from {lo} to {hi}, got {v}"
            ))
        } else {
            Ok(v)
        }
    };
    let slices = count("slices", p.slices, 3, 1000)?;
    let effluent_bins = count("effluent_bins", p.effluent_bins, 1, 10000)?;
    let windows = count("windows", p.windows, 3, 1000)?;
    let cells = count("core_cells", p.core_cells, 10, 100_000)?;
    if p.core_length.si <= 0.0 {
        return Err(format!(
            "post.core_length: expected a positive length, got '{}'",
            p.core_length.text
        ));
    }
    if let Some(u) = &p.core_darcy_velocity {
        if u.si <= 0.0 {
            return Err(format!(
                "post.core_darcy_velocity: expected a positive velocity, got '{}'",
                u.text
            ));
        }
    }
    if !(p.core_pore_volumes > 0.0 && p.core_pore_volumes <= 1000.0) {
        return Err(format!(
            "post.core_pore_volumes: expected a number of pore volumes above 0 and at most 1000, got {}",
            p.core_pore_volumes
        ));
    }
    Ok(PostSettings {
        slices,
        effluent_bins,
        windows,
        core: CoreSettings {
            length: p.core_length.si,
            darcy_velocity: p.core_darcy_velocity.as_ref().map(|u| u.si),
            pore_volumes: p.core_pore_volumes,
            cells,
        },
    })
}
