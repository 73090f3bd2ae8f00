//! Capture detection and classification (PHYSICS.md §5).
//!
//! Retained: a particle that stays arrested in contact (with a wall or another particle) for the
//! hold time t_hold = `hold_diameters` · d / U_s, where U_s = max(|u_f(centre)|, v_t,
//! `speed_floor`). It is then frozen (no integration) but stays an obstacle. The arrest clock
//! ([`Arrest`]) starts at a step that ends in contact with |v| < `speed_fraction` · U_s, anchored
//! at the centre there, and runs while the particle stays in contact and within the hold radius
//! r_hold = `speed_fraction` · `hold_diameters` · d of the anchor (the distance the threshold
//! speed covers in the hold time), so its mean speed over the hold is below the threshold:
//! - a particle slower than the threshold at every step of the hold (the instantaneous-speed
//!   rule) is retained at the same step as under that rule;
//! - a particle wedged where the wall's normal flips from step to step (a throat narrower than
//!   it, whose centre sits on the crease of the distance field) vibrates in place at up to a
//!   tenth of the flow speed: its instantaneous speed keeps crossing the threshold, but it does
//!   not move, and it is retained too. Under the instantaneous rule such particles were never
//!   retained and stayed in flight, one contact step δt at a time (on the quickstart, 58 % of
//!   the particle steps of the first pore volume went to them).
//!
//! Mechanism, decided once at capture from the contacts at that moment:
//! - wall contacts are found by probing the sphere surface: x + a·d̂ for 256 near-uniform
//!   directions d̂ (13° apart, so a point contact on a smooth grain, whose gap grows as a θ²/2
//!   away from it, is within `probe_tol`·a of a probe; 48 missed most contacts on refined walls);
//!   a probe touches when φ < `probe_tol`·a, and contributes the wall normal ∇φ/|∇φ| there
//!   (pointing into the pore, i.e. the direction the wall pushes);
//! - particle contacts are overlaps (gap < `probe_tol`·a) with partners that are retained or
//!   slow, each contributing the normal from the partner to the particle;
//! - **Straining**: the particle is held at a constriction narrower than itself: either two wall
//!   normals are opposed (n1·n2 < `opposed_cos`, default −0.5: touching walls on opposing sides),
//!   or the downstream clearance is below its radius: the largest φ over a disk of radius 1.5 a
//!   perpendicular to the local flow is < a on one of the disks ½, 1, 1½ and 2 radii ahead of
//!   the centre (the passage ahead cannot take it; robust against voxel steps that hide part of
//!   a contact ring, and against a particle stopped at the mouth of a throat). The downstream
//!   test applies only where the flow outruns settling (|u_f| > v_t): a particle at rest in
//!   still fluid, such as the floor of a dead-end pocket, is not carried into anything ahead;
//! - **Bridging**: not strained, at least one particle contact, and two opposed normals among all
//!   its contacts (walls and particles): a member of an arch of particles across a throat, each
//!   smaller than the throat (else the wall pair alone would have classified it as straining);
//! - **Deposition**: anything else — resting on one grain surface (or on deposits) without being
//!   wedged.
//!
//! Release (`Dem::release_check`, after a flow re-solve): the drag on a retained particle scales
//! with its approach flow, the mean fluid velocity over a shell of radius 2a around its centre
//! (48 probe points; solid points count as zero). The velocity at the centre cannot be used: once
//! the particle is painted into the pore space as solid its own voxels carry no flow. A particle
//! is released when its approach flow reverses (ū·ū_capture < 0), or, unless it is strained (held
//! by the geometry, which more drag only presses harder into the throat), when |ū| exceeds
//! (1 + `release_fraction`)·|ū_capture| + `speed_floor`.

use super::params::{CaptureParams, DemParams};
use super::state::Mechanism;
use super::walls::WallField;
use super::FluidVelocity;
use crate::geom::{add, cross, dot, norm, scale, sub, unit};
use std::sync::OnceLock;

/// `n` near-uniform unit directions (Fibonacci sphere).
fn fibonacci_directions(n: usize) -> Vec<[f64; 3]> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|k| {
            let z = 1.0 - (2.0 * k as f64 + 1.0) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let t = golden * k as f64;
            [r * t.cos(), r * t.sin(), z]
        })
        .collect()
}

/// 48 near-uniform unit directions: the approach-flow shell.
pub fn probe_directions() -> &'static [[f64; 3]] {
    static DIRS: OnceLock<Vec<[f64; 3]>> = OnceLock::new();
    DIRS.get_or_init(|| fibonacci_directions(48))
}

/// 256 near-uniform unit directions: the wall-contact probes (module doc).
pub fn contact_directions() -> &'static [[f64; 3]] {
    static DIRS: OnceLock<Vec<[f64; 3]>> = OnceLock::new();
    DIRS.get_or_init(|| fibonacci_directions(256))
}

/// Wall normals at the probe points of a sphere (centre `x`, radius `a`) that touch the wall.
pub fn wall_contact_normals(walls: &WallField, x: [f64; 3], a: f64, tol: f64) -> Vec<[f64; 3]> {
    let mut out = Vec::new();
    for d in contact_directions() {
        let (phi, n) = walls.distance_and_normal(add(x, scale(*d, a)));
        if phi < tol * a && n != [0.0; 3] {
            out.push(n);
        }
    }
    out
}

fn has_opposed(a: &[[f64; 3]], b: &[[f64; 3]], cos: f64) -> bool {
    a.iter().any(|n1| b.iter().any(|n2| dot(*n1, *n2) < cos))
}

/// The narrowest passage ahead: over disks of radius 1.5 a perpendicular to `dir`, centred ½,
/// 1, 1½ and 2 radii ahead of `x`, the smallest [`clearance_disk`], m. `dir` need not be
/// normalised; zero gives +∞.
pub fn downstream_clearance(walls: &WallField, x: [f64; 3], a: f64, dir: [f64; 3]) -> f64 {
    [0.5, 1.0, 1.5, 2.0]
        .into_iter()
        .map(|ahead| clearance_disk(walls, x, a, dir, ahead))
        .fold(f64::INFINITY, f64::min)
}

/// Largest φ over a disk of radius 1.5 a perpendicular to `dir`, centred `ahead` radii ahead
/// of `x` (9 radii × 16 angles + centre), m. `dir` need not be normalised; zero gives +∞.
pub fn clearance_disk(walls: &WallField, x: [f64; 3], a: f64, dir: [f64; 3], ahead: f64) -> f64 {
    if norm(dir) == 0.0 {
        return f64::INFINITY;
    }
    let d = unit(dir);
    // two unit vectors perpendicular to d
    let t = if d[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let e1 = unit(cross(d, t));
    let e2 = cross(d, e1);
    let c = add(x, scale(d, ahead * a));
    let mut widest = walls.distance_and_normal(c).0;
    for ri in 1..=9 {
        let r = 1.5 * a * ri as f64 / 9.0;
        for k in 0..16 {
            let (s, co) = (std::f64::consts::PI * k as f64 / 8.0).sin_cos();
            let p = add(c, scale(add(scale(e1, co), scale(e2, s)), r));
            widest = widest.max(walls.distance_and_normal(p).0);
        }
    }
    widest
}

/// Mechanism from the wall normals, the particle-contact normals and whether the passage ahead
/// is narrower than the particle (see module doc).
pub fn classify(
    wall: &[[f64; 3]],
    particles: &[[f64; 3]],
    narrow: bool,
    opposed_cos: f64,
) -> Mechanism {
    if narrow || has_opposed(wall, wall, opposed_cos) {
        return Mechanism::Straining;
    }
    if !particles.is_empty() {
        let all: Vec<[f64; 3]> = wall.iter().chain(particles.iter()).copied().collect();
        if has_opposed(&all, &all, opposed_cos) {
            return Mechanism::Bridging;
        }
    }
    Mechanism::Deposition
}

/// Speed scale U_s = max(|u_f|, v_t, floor), m/s.
#[inline]
pub fn speed_scale(fluid_speed: f64, settling_speed: f64, cap: &CaptureParams) -> f64 {
    fluid_speed.max(settling_speed).max(cap.speed_floor)
}

/// The arrest clock of one particle (module doc): time arrested, s, and where the centre was
/// when the clock started, m. `time > 0`: the particle is "slow", a partner for bridging.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Arrest {
    pub time: f64,
    pub anchor: [f64; 3],
}

impl Arrest {
    /// Stopped (not in contact, or moving on).
    pub const STOPPED: Arrest = Arrest {
        time: 0.0,
        anchor: [0.0; 3],
    };

    /// Whether the clock runs: the particle counts as slow.
    #[inline]
    pub fn is_slow(&self) -> bool {
        self.time > 0.0
    }

    /// Advances the clock over a step `h` s that ended at centre `x` (m) with speed `speed`
    /// (m/s), in contact or not, under the speed scale `u_scale` (m/s), for a particle of
    /// `diameter` m; returns true when the hold time is reached (retained).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn advance(
        &mut self,
        in_contact: bool,
        x: [f64; 3],
        speed: f64,
        u_scale: f64,
        diameter: f64,
        h: f64,
        cap: &CaptureParams,
    ) -> bool {
        if !cap.enabled || !in_contact {
            *self = Arrest::STOPPED;
            return false;
        }
        let r_hold = cap.speed_fraction * cap.hold_diameters * diameter;
        let d = sub(x, self.anchor);
        if self.is_slow() && dot(d, d) <= r_hold * r_hold {
            self.time += h;
        } else if speed < cap.speed_fraction * u_scale {
            *self = Arrest { time: h, anchor: x };
        } else {
            *self = Arrest::STOPPED;
            return false;
        }
        self.time >= cap.hold_diameters * diameter / u_scale
    }
}

/// One particle after a step, as the capture test sees it.
#[derive(Clone, Copy, Debug)]
pub struct CaptureProbe {
    /// Centre, m.
    pub x: [f64; 3],
    /// Velocity, m/s.
    pub v: [f64; 3],
    /// Fluid velocity at the centre, m/s.
    pub u: [f64; 3],
    /// Radius, m.
    pub a: f64,
    /// In contact with a wall or another particle during the step.
    pub touching: bool,
    /// Length of the step, s.
    pub h: f64,
}

/// The capture test after a step, shared by the native DEM and the LIGGGHTS path: advances the
/// arrest clock and, once it runs out, classifies the mechanism from the wall probes, the contacts
/// with `slow_partners` (centres and radii of retained or slow particles nearby) and the
/// downstream clearance. `None`: not (yet) retained.
pub fn assess(
    p: &DemParams,
    walls: &WallField,
    probe: &CaptureProbe,
    arrest: &mut Arrest,
    slow_partners: impl Iterator<Item = ([f64; 3], f64)>,
) -> Option<Mechanism> {
    if !probe.touching || !p.capture.enabled {
        *arrest = Arrest::STOPPED;
        return None;
    }
    let a = probe.a;
    let vt = norm(super::drag::settling_velocity(
        p.density,
        p.fluid_density,
        p.gravity,
        2.0 * a,
        p.fluid_viscosity,
    ));
    let us = speed_scale(norm(probe.u), vt, &p.capture);
    if !arrest.advance(
        probe.touching,
        probe.x,
        norm(probe.v),
        us,
        2.0 * a,
        probe.h,
        &p.capture,
    ) {
        return None;
    }
    let tol = p.capture.probe_tol;
    let wall = wall_contact_normals(walls, probe.x, a, tol);
    let mut parts = Vec::new();
    for (y, b) in slow_partners {
        let d = sub(probe.x, y);
        let dist = norm(d);
        if dist > 0.0 && dist - a - b < tol * a {
            parts.push([d[0] / dist, d[1] / dist, d[2] / dist]);
        }
    }
    // "downstream" is where the flow carries the particle; where settling outruns the flow (a
    // particle come to rest in still fluid, e.g. on the floor of a dead-end pocket) nothing
    // carries it into the passage ahead, so only wedging between walls can strain it
    let carried = norm(probe.u) > vt;
    let narrow = carried && downstream_clearance(walls, probe.x, a, probe.u) < a;
    Some(classify(&wall, &parts, narrow, p.capture.opposed_cos))
}

/// Approach flow of a sphere (centre `x`, radius `a`, m): the mean fluid velocity over the 48
/// probe points at distance 2a from the centre, m/s (see module doc).
pub fn approach_flow(fluid: &dyn FluidVelocity, x: [f64; 3], a: f64) -> [f64; 3] {
    let dirs = probe_directions();
    let mut sum = [0.0; 3];
    for d in dirs {
        let u = fluid.velocity([
            x[0] + 2.0 * a * d[0],
            x[1] + 2.0 * a * d[1],
            x[2] + 2.0 * a * d[2],
        ]);
        for c in 0..3 {
            sum[c] += u[c];
        }
    }
    sum.map(|v| v / dirs.len() as f64)
}

/// Whether a retained particle goes free when its approach flow changed from `at_capture` to
/// `now` (m/s; see module doc).
pub fn released(
    at_capture: [f64; 3],
    now: [f64; 3],
    mechanism: Mechanism,
    cap: &CaptureParams,
) -> bool {
    let dot: f64 = (0..3).map(|c| at_capture[c] * now[c]).sum();
    let speed = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let (s0, s1) = (speed(at_capture), speed(now));
    if dot < 0.0 && s1 > cap.speed_floor {
        return true;
    }
    mechanism != Mechanism::Straining && s1 > (1.0 + cap.release_fraction) * s0 + cap.speed_floor
}
