//! Checkpoint encoding of the native solvers' state: the DEM particle set (every per-particle
//! array, contact springs, counters), the injector's progress (RNG position, fractional carry,
//! deferred particles), and the last Stokes field (the warm start and the flow the particles
//! move in). Bit patterns throughout, so a resumed run continues bit-identically.

use super::bytes::{Dec, DecodeError, Enc};
use crate::geom::Axis;
use crate::native::dem::{Arrest, InjectorProgress, Mechanism, ParticleSet, ParticleState, Spring};
use crate::native::stokes::{Drive, FluidField, Sides};

pub(crate) fn mechanism_code(m: Mechanism) -> u8 {
    match m {
        Mechanism::Straining => 0,
        Mechanism::Bridging => 1,
        Mechanism::Deposition => 2,
    }
}

pub(crate) fn mechanism_of(code: u8) -> Result<Mechanism, DecodeError> {
    match code {
        0 => Ok(Mechanism::Straining),
        1 => Ok(Mechanism::Bridging),
        2 => Ok(Mechanism::Deposition),
        v => Err(DecodeError::BadValue {
            what: "capture mechanism",
            value: v as u64,
        }),
    }
}

pub fn encode_particles(e: &mut Enc, set: &ParticleSet) {
    e.tag("particle-set");
    e.usize(set.len());
    for i in 0..set.len() {
        e.u64(set.id[i]);
        e.v3(set.position[i]);
        e.v3(set.velocity[i]);
        e.v3(set.omega[i]);
        e.f64(set.radius[i]);
        match set.state[i] {
            ParticleState::Free => e.u8(0),
            ParticleState::Retained { mechanism, time } => {
                e.u8(1 + mechanism_code(mechanism));
                e.f64(time);
            }
        }
        e.f64(set.injected_at[i]);
        e.f64(set.arrest[i].time);
        e.v3(set.arrest[i].anchor);
        e.v3(set.capture_fluid[i]);
        e.usize(set.springs[i].len());
        for s in &set.springs[i] {
            e.u64(s.partner);
            e.v3(s.xi);
        }
    }
    e.f64(set.time);
    e.u64(set.next_id);
    e.u64(set.injected);
    e.u64(set.exited);
    e.u64(set.exited_other);
}

pub fn decode_particles(d: &mut Dec) -> Result<ParticleSet, DecodeError> {
    d.tag("particle-set")?;
    let n = d.usize("particle count")?;
    let mut set = ParticleSet::new();
    for _ in 0..n {
        set.id.push(d.u64("particle id")?);
        let position = d.v3("position")?;
        if position.iter().any(|x| !x.is_finite()) {
            return Err(DecodeError::Inconsistent {
                what: "particle position",
                detail: format!("{position:?} m"),
            });
        }
        set.position.push(position);
        set.velocity.push(d.v3("velocity")?);
        set.omega.push(d.v3("angular velocity")?);
        let radius = d.f64("radius")?;
        if !(radius.is_finite() && radius > 0.0) {
            return Err(DecodeError::Inconsistent {
                what: "particle radius",
                detail: format!("{radius} m"),
            });
        }
        set.radius.push(radius);
        let state = match d.u8("particle state")? {
            0 => ParticleState::Free,
            c => ParticleState::Retained {
                mechanism: mechanism_of(c - 1)?,
                time: d.f64("retention time")?,
            },
        };
        set.state.push(state);
        set.injected_at.push(d.f64("injection time")?);
        set.arrest.push(Arrest {
            time: d.f64("arrest time")?,
            anchor: d.v3("arrest anchor")?,
        });
        set.capture_fluid.push(d.v3("capture fluid velocity")?);
        let ns = d.usize("spring count")?;
        let mut springs = Vec::with_capacity(ns.min(64));
        for _ in 0..ns {
            springs.push(Spring {
                partner: d.u64("spring partner")?,
                xi: d.v3("spring displacement")?,
            });
        }
        set.springs.push(springs);
    }
    set.time = d.f64("particle time")?;
    set.next_id = d.u64("next id")?;
    set.injected = d.u64("injected count")?;
    set.exited = d.u64("exited count")?;
    set.exited_other = d.u64("exited-other count")?;
    Ok(set)
}

pub fn encode_injector(e: &mut Enc, p: &InjectorProgress) {
    e.tag("injector");
    e.f64(p.carry);
    e.u64(p.pending);
    e.u128(p.rng_word_pos);
}

pub fn decode_injector(d: &mut Dec) -> Result<InjectorProgress, DecodeError> {
    d.tag("injector")?;
    Ok(InjectorProgress {
        carry: d.f64("injector carry")?,
        pending: d.u64("pending injections")?,
        rng_word_pos: d.u128("injector RNG position")?,
    })
}

pub fn encode_field(e: &mut Enc, f: &FluidField) {
    e.tag("stokes-field");
    f.dims.iter().for_each(|&n| e.usize(n));
    e.f64(f.voxel_size);
    e.usize(f.axis.index());
    e.u8(match f.sides {
        Sides::Wall => 0,
        Sides::Symmetry => 1,
        Sides::Periodic => 2,
    });
    match f.drive {
        Drive::PressureDrop { pa } => {
            e.u8(0);
            e.f64(pa)
        }
        Drive::BodyForce { pa_per_m } => {
            e.u8(1);
            e.f64(pa_per_m)
        }
    }
    for v in [
        f.viscosity,
        f.permeability_m2,
        f.permeability_with_buffers_m2,
        f.flow_rate_m3_s,
        f.inlet_flow_m3_s,
        f.outlet_flow_m3_s,
        f.mean_pore_velocity,
        f.darcy_velocity,
        f.porosity_solved,
        f.final_residual,
        f.bytes_per_fluid_voxel,
        f.setup_s,
        f.solve_s,
        f.time_s,
    ] {
        e.f64(v);
    }
    for n in [
        f.buffer_slices,
        f.dropped_voxels,
        f.fluid_voxels,
        f.iterations,
        f.restarts,
        f.multigrid_levels,
    ] {
        e.usize(n);
    }
    e.bool(f.converged);
    e.bool(f.warm_started);
    e.f64s(&f.residual_history);
    e.f64s(&f.flow_rate_history_m3_s);
    e.f64s(&f.elapsed_history_s);
    e.u32s(&f.cells);
    f.face_velocity.iter().for_each(|c| e.f64s(c));
    e.u32s(&f.outlet_cells);
    e.f64s(&f.outlet_velocity);
    e.f64s(&f.pressure);
}

/// The saved Stokes field, checked to fit together before anything indexes with it.
pub fn decode_field(d: &mut Dec) -> Result<FluidField, DecodeError> {
    let field = decode_field_values(d)?;
    check_field(&field)?;
    Ok(field)
}

/// Largest net outflow of a cell of a restored field, relative to the largest face flux. A
/// solved MAC field conserves mass to the solver's tolerance: 1.7e-5 measured on the re-solves
/// of the 48³ quickstart crop at the default tolerance (tests/resume.rs), so a face velocity
/// that is not what the solver wrote (one that would send the particles off at absurd speeds)
/// shows at its two cells; 1e-2 leaves the solver a margin of several hundred.
pub const MAX_RELATIVE_DIVERGENCE: f64 = 1e-2;

/// What [`crate::native::stokes::VelocitySampler`] relies on: a grid of at most `u32::MAX`
/// voxels, fluid cells inside it, one face velocity per cell and component,
/// one pressure per cell, outlet cells inside the grid with one velocity each, finite values.
/// Mass conservation ([`check_mass`]) is checked once the grid is known to be the run's: the
/// check samples the field on its grid.
fn check_field(f: &FluidField) -> Result<(), DecodeError> {
    let bad = |what, detail: String| DecodeError::Inconsistent { what, detail };
    let voxels = crate::geom::checked_volume(f.dims)
        .filter(|&n| n > 0 && n <= u32::MAX as usize)
        .ok_or_else(|| {
            bad(
                "flow grid",
                format!("{:?} is not a grid of 1 to {} voxels", f.dims, u32::MAX),
            )
        })?;
    let cells = f.cells.len();
    for (what, list) in [("fluid cells", &f.cells), ("outlet cells", &f.outlet_cells)] {
        if let Some(&l) = list.iter().find(|&&l| l as usize >= voxels) {
            return Err(bad(
                what,
                format!("voxel {l} outside the {voxels}-voxel grid {:?}", f.dims),
            ));
        }
    }
    let lengths = [
        ("face velocity x", f.face_velocity[0].len(), cells),
        ("face velocity y", f.face_velocity[1].len(), cells),
        ("face velocity z", f.face_velocity[2].len(), cells),
        ("pressure", f.pressure.len(), cells),
        (
            "outlet velocity",
            f.outlet_velocity.len(),
            f.outlet_cells.len(),
        ),
    ];
    for (what, n, want) in lengths {
        if n != want {
            return Err(bad(what, format!("{n} values for {want} cells")));
        }
    }
    if !(f.voxel_size.is_finite() && f.voxel_size > 0.0) {
        return Err(bad("voxel size", format!("{} m", f.voxel_size)));
    }
    let values = [
        ("face velocity x", &f.face_velocity[0]),
        ("face velocity y", &f.face_velocity[1]),
        ("face velocity z", &f.face_velocity[2]),
        ("pressure", &f.pressure),
        ("outlet velocity", &f.outlet_velocity),
    ];
    for (what, list) in values {
        if let Some((n, v)) = list.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(bad(what, format!("value {n} is {v}")));
        }
    }
    Ok(())
}

/// A restored field is a solved one: mass conserved in every cell to
/// [`MAX_RELATIVE_DIVERGENCE`] of the largest face flux. Call after [`decode_field`] and after
/// the field's grid was found to be the run's (it allocates on that grid).
pub fn check_mass(f: &FluidField) -> Result<(), DecodeError> {
    let bad = |what, detail: String| DecodeError::Inconsistent { what, detail };
    let umax = f.face_velocity[..]
        .iter()
        .chain([&f.outlet_velocity])
        .flatten()
        .fold(0.0f64, |a, &b| a.max(b.abs()));
    let flux = umax * f.voxel_size * f.voxel_size;
    let divergence = f.cell_divergence();
    if let Some((n, d)) = divergence
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
    {
        // false for NaN too
        let conserved = d.abs() <= MAX_RELATIVE_DIVERGENCE * flux;
        if !conserved {
            return Err(bad(
                "flow field",
                format!(
                    "cell {} loses {:e} m³/s, {:.1e} of the largest face flux (a solved field conserves mass to {MAX_RELATIVE_DIVERGENCE:e})",
                    f.cells[n],
                    d,
                    d.abs() / flux
                ),
            ));
        }
    }
    Ok(())
}

fn decode_field_values(d: &mut Dec) -> Result<FluidField, DecodeError> {
    d.tag("stokes-field")?;
    let dims = [d.usize("dims")?, d.usize("dims")?, d.usize("dims")?];
    let voxel_size = d.f64("voxel size")?;
    let axis = match d.usize("flow axis")? {
        i @ 0..=2 => Axis::from_index(i),
        v => {
            return Err(DecodeError::BadValue {
                what: "flow axis",
                value: v as u64,
            })
        }
    };
    let sides = match d.u8("side condition")? {
        0 => Sides::Wall,
        1 => Sides::Symmetry,
        2 => Sides::Periodic,
        v => {
            return Err(DecodeError::BadValue {
                what: "side condition",
                value: v as u64,
            })
        }
    };
    let drive = match d.u8("drive")? {
        0 => Drive::PressureDrop {
            pa: d.f64("pressure drop")?,
        },
        1 => Drive::BodyForce {
            pa_per_m: d.f64("body force")?,
        },
        v => {
            return Err(DecodeError::BadValue {
                what: "drive",
                value: v as u64,
            })
        }
    };
    let mut s = [0.0; 14];
    for v in &mut s {
        *v = d.f64("flow scalar")?;
    }
    let mut n = [0usize; 6];
    for v in &mut n {
        *v = d.usize("flow count")?;
    }
    Ok(FluidField {
        dims,
        voxel_size,
        axis,
        sides,
        drive,
        viscosity: s[0],
        permeability_m2: s[1],
        permeability_with_buffers_m2: s[2],
        flow_rate_m3_s: s[3],
        inlet_flow_m3_s: s[4],
        outlet_flow_m3_s: s[5],
        mean_pore_velocity: s[6],
        darcy_velocity: s[7],
        porosity_solved: s[8],
        final_residual: s[9],
        bytes_per_fluid_voxel: s[10],
        setup_s: s[11],
        solve_s: s[12],
        time_s: s[13],
        buffer_slices: n[0],
        dropped_voxels: n[1],
        fluid_voxels: n[2],
        iterations: n[3],
        restarts: n[4],
        multigrid_levels: n[5],
        converged: d.bool("converged")?,
        warm_started: d.bool("warm started")?,
        residual_history: d.f64s("residual history")?,
        flow_rate_history_m3_s: d.f64s("flow rate history")?,
        elapsed_history_s: d.f64s("elapsed time history")?,
        cells: d.u32s("fluid cells")?,
        face_velocity: [
            d.f64s("face velocity x")?,
            d.f64s("face velocity y")?,
            d.f64s("face velocity z")?,
        ],
        outlet_cells: d.u32s("outlet cells")?,
        outlet_velocity: d.f64s("outlet velocity")?,
        pressure: d.f64s("pressure")?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::voxel::PoreMask;
    use crate::native::stokes::{self, StokesParams};
    use rand::{Rng, SeedableRng};

    /// A 3 x 3 duct along x through 8 x 5 x 5 voxels of 2 µm, solved.
    fn duct_field() -> FluidField {
        let dims = [8usize, 5, 5];
        let mut pore = vec![false; dims.iter().product()];
        for i in 0..8 {
            for j in 1..4 {
                for k in 1..4 {
                    pore[i + 8 * (j + 5 * k)] = true;
                }
            }
        }
        let params = StokesParams {
            tolerance: 1e-8,
            ..StokesParams::default()
        };
        stokes::solve(&PoreMask::new(dims, 2e-6, pore), &params, None, &mut |_| {}).unwrap()
    }

    /// The decoder below the checksum, fuzzed: 4000 mutations of a saved field and particle set
    /// (bit flips, and 64-bit words overwritten with large or small values, where the counts and
    /// indices are) either decode to a state the sampler can use, or are refused; none panics.
    #[test]
    fn mutated_states_decode_or_are_refused_without_panicking() {
        let field = duct_field();
        let mut set = ParticleSet::new();
        set.push([4e-6, 5e-6, 5e-6], [1e-3, 0.0, 0.0], 1e-6);
        let mut e = Enc::new();
        encode_field(&mut e, &field);
        encode_particles(&mut e, &set);
        let clean = e.bytes;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(18);
        let (mut decoded, mut refused) = (0, 0);
        for _ in 0..4000 {
            let mut bytes = clean.clone();
            for _ in 0..rng.gen_range(1..4) {
                let at = rng.gen_range(0..bytes.len());
                if rng.gen_bool(0.5) {
                    bytes[at] ^= 1 << rng.gen_range(0..8);
                } else {
                    let at = at / 8 * 8;
                    let word: u64 = match rng.gen_range(0..3) {
                        0 => rng.gen_range(0..1000),
                        1 => rng.gen(),
                        _ => u32::MAX as u64 + rng.gen_range(0..3),
                    };
                    let end = (at + 8).min(bytes.len());
                    bytes[at..end].copy_from_slice(&word.to_le_bytes()[..end - at]);
                }
            }
            let mut d = Dec::new(&bytes);
            match decode_field(&mut d).and_then(|f| Ok((f, decode_particles(&mut d)?))) {
                // a grid other than the run's is refused by `NativeFlow::restore_state`
                Ok((f, _)) if f.dims == field.dims => {
                    decoded += 1;
                    let sampler = f.sampler();
                    let _ = sampler.speed_bound();
                    for p in [[1e-6, 5e-6, 5e-6], [15e-6, 3e-6, 7e-6], [-1.0, 1e300, 0.0]] {
                        let _ = sampler.velocity(p);
                    }
                }
                Ok(_) | Err(_) => refused += 1,
            }
        }
        assert!(
            decoded > 100 && refused > 100,
            "{decoded} decoded, {refused} refused"
        );
    }

    /// Why `field`, saved and read back, is refused by decoding, if it is.
    fn refusal_of_decoded(field: &FluidField) -> Option<String> {
        let mut e = Enc::new();
        encode_field(&mut e, field);
        decode_field(&mut Dec::new(&e.bytes))
            .err()
            .map(|e| e.to_string())
    }

    /// Why `field`, saved and read back, is refused.
    fn refusal(field: &FluidField) -> String {
        let mut e = Enc::new();
        encode_field(&mut e, field);
        decode_field(&mut Dec::new(&e.bytes))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn an_index_outside_the_grid_is_refused_by_name() {
        let mut field = duct_field();
        let last = field.cells.len() - 1;
        field.cells[last] = 200;
        assert_eq!(
            refusal(&field),
            "inconsistent fluid cells: voxel 200 outside the 200-voxel grid [8, 5, 5]"
        );
        let mut field = duct_field();
        field.pressure.pop();
        assert_eq!(
            refusal(&field),
            "inconsistent pressure: 71 values for 72 cells"
        );
    }

    /// A face velocity that is not the solver's breaks mass conservation at its two cells; a
    /// value that is not a number is named as such.
    #[test]
    fn a_field_that_loses_mass_or_holds_nan_is_refused() {
        let field = duct_field();
        let div = field.cell_divergence();
        let umax = field.face_velocity[0]
            .iter()
            .fold(0.0f64, |a, &b| a.max(b.abs()));
        let worst = div.iter().fold(0.0f64, |a, &b| a.max(b.abs())) / (umax * 4e-12);
        assert!(
            worst < MAX_RELATIVE_DIVERGENCE * 1e-2,
            "solved field: {worst:e}"
        );
        let mut bent = field.clone();
        // the x face between cells 20 and 21 of the middle row carries twice its flow
        let n = bent
            .cells
            .iter()
            .position(|&l| l == 4 + 8 * (2 + 5 * 2))
            .unwrap();
        bent.face_velocity[0][n] *= 2.0;
        assert!(
            refusal_of_decoded(&bent).is_none(),
            "decoding checks the structure only"
        );
        let msg = check_mass(&bent).unwrap_err().to_string();
        assert!(
            msg.starts_with("inconsistent flow field: cell ")
                && msg
                    .contains(" of the largest face flux (a solved field conserves mass to 1e-2)"),
            "{msg}"
        );
        let mut nan = field.clone();
        nan.pressure[3] = f64::NAN;
        assert_eq!(refusal(&nan), "inconsistent pressure: value 3 is NaN");
    }

    #[test]
    fn particle_set_round_trips_to_the_same_state_hash() {
        let mut set = ParticleSet::new();
        set.time = 1.25e-3;
        set.push([1e-6, 2e-6, 3e-6], [0.1, -0.2, 0.3], 5e-6);
        set.push([4e-6, 5e-6, 6e-6], [0.0; 3], 7e-6);
        set.state[1] = ParticleState::Retained {
            mechanism: Mechanism::Bridging,
            time: 1.0e-3,
        };
        set.springs[0].push(Spring {
            partner: 1,
            xi: [1e-9, -2e-9, 0.0],
        });
        set.exited = 3;
        let mut e = Enc::new();
        encode_particles(&mut e, &set);
        let back = decode_particles(&mut Dec::new(&e.bytes)).unwrap();
        assert_eq!(back.state_hash(), set.state_hash());
        assert_eq!(back.springs[0], set.springs[0]);
        assert_eq!(back.state, set.state);
        assert_eq!((back.next_id, back.injected, back.time), (2, 2, set.time));
    }
}
