//! The near-wall fraction and the `auto` decision of the wall correction.

use crate::native::dem::{choose_near_wall, near_wall_fraction, NearWall};

/// A plane channel seen along its normal: distances 1..=6 voxels from the wall (and a solid
/// voxel, 0). With h = 1 and a = 1.5: reachable where d − ½ ≥ 1.5 (d = 2…6, five voxels),
/// near the wall where d − ½ < 3 (d = 2, 3): 2/5.
#[test]
fn the_near_wall_fraction_counts_reachable_voxels_within_a_radius_of_contact() {
    let d = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
    assert_eq!(near_wall_fraction(&d, 1.0, 1.5), Some(0.4));
    // Too big for every voxel: nothing is reachable.
    assert_eq!(near_wall_fraction(&d, 1.0, 6.0), None);
    // Units: the same channel in 5 µm voxels and a 7.5 µm radius.
    assert_eq!(near_wall_fraction(&d, 5e-6, 7.5e-6), Some(0.4));
}

#[test]
fn auto_switches_the_faxen_correction_on_above_a_tenth() {
    let on = choose_near_wall(NearWall::Auto, Some(0.4), 1e-6);
    assert!(on.faxen);
    assert_eq!(
        on.decision,
        "Faxén wall correction on: 40 % of the volume a particle centre can reach is within one radius of a wall (drag there ≥ 1.39 × Stokes), above 10 %"
    );
    let off = choose_near_wall(NearWall::Auto, Some(0.05), 1e-6);
    assert!(!off.faxen);
    assert_eq!(
        off.decision,
        "Stokes drag: 5 % of the volume a particle centre can reach is within one radius of a wall (drag there ≥ 1.39 × Stokes), at most 10 %"
    );
    assert!(!choose_near_wall(NearWall::Auto, None, 1e-6).faxen);
    // An explicit setting wins over the number.
    assert!(choose_near_wall(NearWall::Faxen, Some(0.0), 1e-6).faxen);
    assert!(!choose_near_wall(NearWall::None, Some(0.9), 1e-6).faxen);
    assert_eq!(
        choose_near_wall(NearWall::None, Some(0.9), 1e-6).setting,
        "none"
    );
}
