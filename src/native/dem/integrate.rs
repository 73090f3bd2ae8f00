//! Per-particle kernels: contact forces, the exact drag step, and the three ways a particle is
//! advanced over a macro step (free flight, solo adaptive, one lock-step contact sub-step).

use super::capture;
use super::contact::ContactLaw;
use super::drag;
use super::params::DemParams;
use super::rolling;
use super::state::{Mechanism, Spring, WALL};
use super::stepsize::wall_contact_step;
use super::walls::WallField;
use super::FluidVelocity;
pub(super) use crate::geom::{cross, dot, norm, sub};
use std::f64::consts::PI;

/// Read-only view of all particles during one (sub-)step.
pub(super) struct Bodies<'a> {
    pub id: &'a [u64],
    pub pos: &'a [[f64; 3]],
    pub vel: &'a [[f64; 3]],
    pub omega: &'a [[f64; 3]],
    pub radius: &'a [f64],
    /// Retained (frozen) particles.
    pub frozen: &'a [bool],
    /// Retained or currently slow: counts as a partner for bridging.
    pub slow: &'a [bool],
}

impl<'a> Bodies<'a> {
    /// A read-only view of `set` with the step's frozen / slow flags.
    pub fn of(set: &'a super::state::ParticleSet, frozen: &'a [bool], slow: &'a [bool]) -> Self {
        Bodies {
            id: &set.id,
            pos: &set.position,
            vel: &set.velocity,
            omega: &set.omega,
            radius: &set.radius,
            frozen,
            slow,
        }
    }
}

/// Everything constant during a macro step.
pub(super) struct Env<'a> {
    pub p: &'a DemParams,
    pub law: &'a ContactLaw,
    pub walls: &'a WallField,
    pub fluid: &'a dyn FluidVelocity,
    /// Contact step, s.
    pub dt: f64,
}

/// Working copy of one particle integrated in a macro step.
#[derive(Clone, Debug, Default)]
pub(super) struct Work {
    pub i: usize,
    pub x: [f64; 3],
    pub v: [f64; 3],
    pub om: [f64; 3],
    /// Fluid velocity last sampled, and where.
    pub u: [f64; 3],
    pub u_at: [f64; 3],
    pub springs: Vec<Spring>,
    pub spare: Vec<Spring>,
    pub arrest: capture::Arrest,
    /// Set when retained during this macro step: mechanism and time offset in the step (s).
    pub retained: Option<(Mechanism, f64)>,
    pub steps: u64,
    pub contact_steps: u64,
    /// Contact steps in which the particle actually touched something.
    pub touching_steps: u64,
    /// Quasi-static steps of an enduring wall contact (`rolling::glide_advance`).
    pub glide_steps: u64,
    /// The current lock sub-step is a quasi-static one (set by the group's step choice): alone
    /// on the wall (`rolling.rs`) or as a member of a cluster (`cluster_glide.rs`).
    pub gliding: bool,
    pub in_cluster: bool,
    /// Sub-cycle time before which no cluster plan is tried again after one failed, s.
    pub next_cluster_try: f64,
    pub max_overlap: f64,
    pub x0: [f64; 3],
    pub reach: f64,
    pub violated: bool,
    /// Contact force and torque at the current state (velocity Verlet carry-over), if known.
    pub f_prev: Option<([f64; 3], [f64; 3])>,
    /// Half-step velocities kept while the predicted full-step ones are shared for damping.
    pub v_half: [f64; 3],
    pub om_half: [f64; 3],
    /// Cached kick factors (e^{−h/τ}, e^{−h/τ_r}) for step `kick_h` (no Faxén).
    pub kick_h: f64,
    pub kick_e: (f64, f64),
    /// No wall can be reached within this macro step: skip the wall lookup.
    pub wall_free: bool,
    /// φ and wall normal at `x` from the last force evaluation (valid while x is unchanged).
    pub wall_at: Option<([f64; 3], f64, [f64; 3])>,
}

/// Mass of a sphere of radius a, kg.
#[inline(always)]
pub(super) fn mass(p: &DemParams, a: f64) -> f64 {
    p.density * 4.0 / 3.0 * PI * a * a * a
}

/// Drift velocity without contacts: u + (1 − ρ_f/ρ_p) m g / ζ = u + v_t ĝ (Faxén factor f).
#[inline(always)]
pub(super) fn drift(p: &DemParams, a: f64, u: [f64; 3], f: f64) -> [f64; 3] {
    let vt = drag::settling_velocity(
        p.density,
        p.fluid_density,
        p.gravity,
        2.0 * a,
        p.fluid_viscosity,
    );
    [u[0] + vt[0] / f, u[1] + vt[1] / f, u[2] + vt[2] / f]
}

#[inline(always)]
pub(super) fn faxen(p: &DemParams, a: f64, phi: f64) -> f64 {
    if p.faxen {
        drag::faxen_factor(a, phi)
    } else {
        1.0
    }
}

/// One exact step of length h with constant fluid velocity u, contact force `fc` and torque `tc`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn exact_step(
    env: &Env,
    w: &mut Work,
    a: f64,
    m: f64,
    phi: f64,
    fc: [f64; 3],
    tc: [f64; 3],
    h: f64,
) {
    let p = env.p;
    let f = faxen(p, a, phi);
    let zeta = drag::drag_coefficient(2.0 * a, p.fluid_viscosity) * f;
    let base = drift(p, a, w.u, f);
    let wv = [
        base[0] + fc[0] / zeta,
        base[1] + fc[1] / zeta,
        base[2] + fc[2] / zeta,
    ];
    let tau = m / zeta;
    drag::exact_step(&mut w.x, &mut w.v, wv, h, drag::decay(h, tau));
    let rot = PI * p.fluid_viscosity * 8.0 * a * a * a;
    let tau_r = 0.4 * m * a * a / rot;
    let ww = [tc[0] / rot, tc[1] / rot, tc[2] / rot];
    drag::exact_spin(&mut w.om, ww, (-h / tau_r).exp());
}

/// An exact drag step of `h` without contact forces (centre distance `phi` to the wall).
pub(super) fn drag_step(env: &Env, w: &mut Work, a: f64, phi: f64, h: f64) {
    let m = mass(env.p, a);
    exact_step(env, w, a, m, phi, [0.0; 3], [0.0; 3], h);
    w.springs.clear();
    w.f_prev = None;
    w.wall_at = None;
}

/// Velocity half of a contact step: exact drag relaxation of v and ω over `h` with the contact
/// force `fc` and torque `tc` held constant (the kick of velocity Verlet, drag-exact).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn kick(env: &Env, w: &mut Work, a: f64, m: f64, phi: f64, fc: [f64; 3], tc: [f64; 3], h: f64) {
    let p = env.p;
    let f = faxen(p, a, phi);
    let zeta = drag::drag_coefficient(2.0 * a, p.fluid_viscosity) * f;
    let rot = PI * p.fluid_viscosity * 8.0 * a * a * a;
    let (e, er) = if !p.faxen && h == w.kick_h {
        w.kick_e
    } else {
        let tau_r = 0.4 * m * a * a / rot;
        let ee = ((-h * zeta / m).exp(), (-h / tau_r).exp());
        if !p.faxen {
            w.kick_h = h;
            w.kick_e = ee;
        }
        ee
    };
    let base = drift(p, a, w.u, f);
    for k in 0..3 {
        let wk = base[k] + fc[k] / zeta;
        w.v[k] = wk + (w.v[k] - wk) * e;
    }
    let ww = [tc[0] / rot, tc[1] / rot, tc[2] / rot];
    drag::exact_spin(&mut w.om, ww, er);
}

/// First half of a contact step of length h: kick over h/2 with the carried force, drift over h.
#[inline]
fn kick_drift(env: &Env, b: &Bodies, w: &mut Work, nbrs: &[u32], a: f64, m: f64, h: f64) {
    let (phi, fc, tc) = match w.f_prev {
        Some((f, t)) if !env.p.faxen => (f64::INFINITY, f, t),
        _ => {
            let (phi, nw) = env.walls.distance_and_normal(w.x);
            let (f, t, _) = contact_forces(env, b, w, nbrs, phi, nw, m, 0.0);
            (phi, f, t)
        }
    };
    kick(env, w, a, m, phi, fc, tc, 0.5 * h);
    for k in 0..3 {
        w.x[k] += h * w.v[k];
    }
    // Predicted full-step velocity (old force over the second half) for the dashpots and the
    // tangential slip of phase 2: keeps the damping second-order.
    w.v_half = w.v;
    w.om_half = w.om;
    kick(env, w, a, m, phi, fc, tc, 0.5 * h);
}

/// Second half: force at the new positions (half-step velocities), kick over h/2.
/// Returns whether the particle touches anything.
#[inline]
fn force_kick(env: &Env, b: &Bodies, w: &mut Work, nbrs: &[u32], a: f64, m: f64, h: f64) -> bool {
    let (phi, nw) = if w.wall_free && !env.p.faxen {
        (f64::INFINITY, [0.0; 3])
    } else {
        let r = env.walls.distance_and_normal(w.x);
        w.wall_at = Some((w.x, r.0, r.1));
        r
    };
    let (fc, tc, touching) = contact_forces(env, b, w, nbrs, phi, nw, m, h);
    w.v = w.v_half;
    w.om = w.om_half;
    kick(env, w, a, m, phi, fc, tc, 0.5 * h);
    w.f_prev = Some((fc, tc));
    w.touching_steps += touching as u64;
    touching
}

/// Contact force and torque on `w` from the wall (given φ, n at its centre) and from the
/// neighbours `nbrs`; updates the tangential springs. Returns (force, torque, in contact).
#[inline]
#[allow(clippy::too_many_arguments)]
fn contact_forces(
    env: &Env,
    b: &Bodies,
    w: &mut Work,
    nbrs: &[u32],
    phi: f64,
    nw: [f64; 3],
    m: f64,
    h: f64,
) -> ([f64; 3], [f64; 3], bool) {
    let i = w.i;
    let a = b.radius[i];
    let mut f = [0.0; 3];
    let mut t = [0.0; 3];
    let mut touching = false;
    std::mem::swap(&mut w.springs, &mut w.spare);
    w.springs.clear();
    let take = |spare: &[Spring], partner: u64| -> [f64; 3] {
        spare
            .iter()
            .find(|s| s.partner == partner)
            .map(|s| s.xi)
            .unwrap_or([0.0; 3])
    };
    let mut add = |w: &mut Work,
                   n: [f64; 3],
                   delta: f64,
                   r_eff: f64,
                   m_eff: f64,
                   vrel: [f64; 3],
                   mut xi: [f64; 3],
                   partner: u64| {
        let (fo, ft) = env.law.force(delta, r_eff, m_eff, n, vrel, &mut xi, h);
        let r = [-a * n[0], -a * n[1], -a * n[2]];
        let tq = cross(r, ft);
        for k in 0..3 {
            f[k] += fo[k];
            t[k] += tq[k];
        }
        w.springs.push(Spring { partner, xi });
        w.max_overlap = w.max_overlap.max(delta / a);
    };
    let delta = a - phi;
    if delta > 0.0 && nw != [0.0; 3] {
        touching = true;
        let vc = {
            let r = [-a * nw[0], -a * nw[1], -a * nw[2]];
            let s = cross(w.om, r);
            [w.v[0] + s[0], w.v[1] + s[1], w.v[2] + s[2]]
        };
        let xi = take(&w.spare, WALL);
        add(w, nw, delta, a, m, vc, xi, WALL);
    }
    for &j in nbrs {
        let j = j as usize;
        let aj = b.radius[j];
        let xj = b.pos[j];
        let d = [w.x[0] - xj[0], w.x[1] - xj[1], w.x[2] - xj[2]];
        let dist = norm(d);
        let delta = a + aj - dist;
        if delta <= 0.0 || dist <= 0.0 {
            continue;
        }
        touching = true;
        let n = [d[0] / dist, d[1] / dist, d[2] / dist];
        let ci = cross(w.om, [-a * n[0], -a * n[1], -a * n[2]]);
        let cj = cross(b.omega[j], [aj * n[0], aj * n[1], aj * n[2]]);
        let vj = b.vel[j];
        let vrel = [
            w.v[0] + ci[0] - vj[0] - cj[0],
            w.v[1] + ci[1] - vj[1] - cj[1],
            w.v[2] + ci[2] - vj[2] - cj[2],
        ];
        let mj = mass(env.p, aj);
        let m_eff = if b.frozen[j] { m } else { m * mj / (m + mj) };
        let r_eff = a * aj / (a + aj);
        let xi = take(&w.spare, b.id[j]);
        add(w, n, delta, r_eff, m_eff, vrel, xi, b.id[j]);
    }
    (f, t, touching)
}

/// Refreshes the sampled fluid velocity when the particle moved more than `dist` since.
#[inline]
fn refresh_u(env: &Env, w: &mut Work, dist: f64) {
    let d = [w.x[0] - w.u_at[0], w.x[1] - w.u_at[1], w.x[2] - w.u_at[2]];
    if dot(d, d) > dist * dist {
        w.u = env.fluid.velocity(w.x);
        w.u_at = w.x;
    }
}

/// Capture test after a step (`capture::assess`, shared with the LIGGGHTS path); freezes when
/// retained. Returns true if retained.
fn capture_check(
    env: &Env,
    b: &Bodies,
    w: &mut Work,
    nbrs: &[u32],
    touching: bool,
    h: f64,
    t_local: f64,
) -> bool {
    let probe = capture::CaptureProbe {
        x: w.x,
        v: w.v,
        u: w.u,
        a: b.radius[w.i],
        touching,
        h,
    };
    let partners = nbrs
        .iter()
        .map(|&j| j as usize)
        .filter(|&j| b.slow[j])
        .map(|j| (b.pos[j], b.radius[j]));
    let Some(mech) = capture::assess(env.p, env.walls, &probe, &mut w.arrest, partners) else {
        return false;
    };
    w.retained = Some((mech, t_local));
    w.v = [0.0; 3];
    w.om = [0.0; 3];
    true
}

/// Free flight over H: one exact step with the fluid velocity at the predicted midpoint.
pub(super) fn free_step(env: &Env, w: &mut Work, a: f64, h: f64) {
    let m = mass(env.p, a);
    let phi = if env.p.faxen {
        env.walls.distance_and_normal(w.x).0
    } else {
        f64::INFINITY
    };
    let mut half = w.clone_kinematics();
    exact_step(env, &mut half, a, m, phi, [0.0; 3], [0.0; 3], 0.5 * h);
    w.u = env.fluid.velocity(half.x);
    w.u_at = half.x;
    exact_step(env, w, a, m, phi, [0.0; 3], [0.0; 3], h);
    w.arrest = capture::Arrest::STOPPED;
    w.springs.clear();
    w.steps += 1;
}

impl Work {
    fn clone_kinematics(&self) -> Work {
        Work {
            i: self.i,
            x: self.x,
            v: self.v,
            om: self.om,
            u: self.u,
            ..Default::default()
        }
    }
}

/// Solo particle (no moving partner can reach it within H): adaptive steps over `h_total`,
/// long exact drag steps while the gap to walls and frozen neighbours allows, contact steps δt
/// while touching. Stops early when retained.
pub(super) fn solo_steps(env: &Env, b: &Bodies, w: &mut Work, nbrs: &[u32], h_total: f64) {
    let a = b.radius[w.i];
    let m = mass(env.p, a);
    let dt = env.dt;
    let du = 0.05 * env.walls.voxel_size.min(a);
    let mut t = 0.0;
    while t < h_total * (1.0 - 1e-12) {
        let rem = h_total - t;
        refresh_u(env, w, du);
        let (phi, nw) = match w.wall_at {
            Some((x, phi, nw)) if x == w.x => (phi, nw),
            _ => env.walls.distance_and_normal(w.x),
        };
        let w0 = drift(env.p, a, w.u, faxen(env.p, a, phi));
        let mut gap = phi - a;
        let mut approach = 0f64.max(-dot(w.v, nw)).max(-dot(w0, nw));
        for &j in nbrs {
            let j = j as usize;
            let d = sub(w.x, b.pos[j]);
            let dist = norm(d);
            let g = dist - a - b.radius[j];
            if g < gap {
                gap = g;
                let n = if dist > 0.0 {
                    [d[0] / dist, d[1] / dist, d[2] / dist]
                } else {
                    [0.0; 3]
                };
                approach = 0f64.max(-dot(w.v, n)).max(-dot(w0, n));
            }
        }
        let h;
        if gap > 0.0 {
            let s = approach + 0.25 * norm(w.v).max(norm(w0)) + 1e-300;
            // approach geometrically down to δt/32 so a contact starts near δ = 0
            h = rem.min((dt / 32.0).max(0.5 * gap / s));
            if h > 4.0 * dt {
                // long step: fluid velocity at the predicted midpoint
                let mut half = w.clone_kinematics();
                exact_step(env, &mut half, a, m, phi, [0.0; 3], [0.0; 3], 0.5 * h);
                w.u = env.fluid.velocity(half.x);
                w.u_at = half.x;
            }
            exact_step(env, w, a, m, phi, [0.0; 3], [0.0; 3], h);
            w.springs.clear();
            w.arrest = capture::Arrest::STOPPED;
            w.f_prev = None;
        } else if let Some(hq) = rolling::glide_plan(env, b, w, nbrs, phi, nw, rem) {
            // an enduring wall contact, rolling or sliding: one quasi-static step
            h = hq;
            rolling::glide_advance(env, b, w, h);
            w.touching_steps += 1;
            w.glide_steps += 1;
            if capture_check(env, b, w, nbrs, true, h, t + h) {
                w.steps += 1;
                return;
            }
        } else if let Some(plan) = solo_cluster_plan(env, b, w, nbrs, t, rem) {
            // resting on retained particles (and maybe the wall), carried along: quasi-static
            h = plan.h;
            super::cluster_glide::advance(env, b, std::slice::from_mut(w), &plan, h);
            w.touching_steps += 1;
            w.glide_steps += 1;
            if capture_check(env, b, w, nbrs, true, h, t + h) {
                w.steps += 1;
                return;
            }
        } else {
            h = if nbrs.is_empty() {
                rem.min(wall_contact_step(
                    env,
                    a,
                    m,
                    -gap,
                    approach.max(dot(w.v, nw).abs()),
                ))
            } else {
                // touching a resting particle (and maybe a wall): the pair rule, which is
                // δt for an impact and several δt for a gentle enduring contact
                rem.min(super::stepsize::lock_contact_step(
                    env,
                    b,
                    w,
                    nbrs,
                    (phi, nw),
                ))
            };
            kick_drift(env, b, w, nbrs, a, m, h);
            let touching = force_kick(env, b, w, nbrs, a, m, h);
            w.contact_steps += 1;
            if capture_check(env, b, w, nbrs, touching, h, t + h) {
                w.steps += 1;
                return;
            }
        }
        w.steps += 1;
        t += h;
        let dx = [w.x[0] - w.x0[0], w.x[1] - w.x0[1], w.x[2] - w.x0[2]];
        if dot(dx, dx) > w.reach * w.reach {
            w.violated = true;
        }
    }
}

/// A quasi-static step for a solo particle touching resting particles, when one is due
/// (after a failed try, the next waits `CLUSTER_RETRY_STEPS` δt of the local time `t`).
fn solo_cluster_plan(
    env: &Env,
    b: &Bodies,
    w: &mut Work,
    nbrs: &[u32],
    t: f64,
    rem: f64,
) -> Option<super::cluster_glide::ClusterPlan> {
    if nbrs.is_empty() || w.next_cluster_try > t || !env.p.quasi_static_contacts {
        return None;
    }
    let plan = super::cluster_glide::plan(env, b, std::slice::from_ref(w), &[0], &[nbrs], rem);
    if plan.is_none() {
        w.next_cluster_try = t + super::cluster_glide::RETRY_STEPS * env.dt;
    }
    plan
}

/// Lock-step contact sub-step, phase 1 (all lock particles, then positions are shared).
pub(super) fn lock_kick_drift(
    env: &Env,
    b: &Bodies,
    w: &mut Work,
    nbrs: &[u32],
    h: f64,
    refresh: bool,
) {
    let a = b.radius[w.i];
    let m = mass(env.p, a);
    if refresh {
        w.u = env.fluid.velocity(w.x);
        w.u_at = w.x;
    }
    kick_drift(env, b, w, nbrs, a, m, h);
}

/// Lock-step contact sub-step, phase 2: forces from the shared new positions, second kick,
/// capture test, reach check.
pub(super) fn lock_force_kick(
    env: &Env,
    b: &Bodies,
    w: &mut Work,
    nbrs: &[u32],
    h: f64,
    t_local: f64,
) {
    let a = b.radius[w.i];
    let m = mass(env.p, a);
    let touching = force_kick(env, b, w, nbrs, a, m, h);
    w.steps += 1;
    w.contact_steps += 1;
    capture_check(env, b, w, nbrs, touching, h, t_local + h);
    let dx = [w.x[0] - w.x0[0], w.x[1] - w.x0[1], w.x[2] - w.x0[2]];
    if dot(dx, dx) > w.reach * w.reach {
        w.violated = true;
    }
}

/// Lock-step sub-step of a member in an enduring wall contact (planned by
/// `rolling::glide_plan` when the group chose its step), phase 1: the quasi-static step.
pub(super) fn lock_glide(env: &Env, b: &Bodies, w: &mut Work, h: f64) {
    rolling::glide_advance(env, b, w, h);
}

/// Phase 2 of a quasi-static lock sub-step: counts, capture test, reach check.
pub(super) fn lock_glide_finish(
    env: &Env,
    b: &Bodies,
    w: &mut Work,
    nbrs: &[u32],
    h: f64,
    t_local: f64,
) {
    w.steps += 1;
    w.touching_steps += 1;
    w.glide_steps += 1;
    capture_check(env, b, w, nbrs, true, h, t_local + h);
    let dx = [w.x[0] - w.x0[0], w.x[1] - w.x0[1], w.x[2] - w.x0[2]];
    if dot(dx, dx) > w.reach * w.reach {
        w.violated = true;
    }
}
