//! Contact step sizes from the contacts themselves: enduring gentle contacts (rolling, resting)
//! take several δt, impacts take δt. Both rules keep ≥ 30 steps per contact period and ≥ 50 per
//! collision at the current approach speed, and never go below δt or above 32 δt.

use super::contact;
use super::integrate::{dot, mass, norm, sub, Bodies, Env, Work};
use super::params::ContactModel;

/// Phase advance per step of an enduring wall contact, rad (≥ 30 steps per contact period).
const CONTACT_PHASE_PER_STEP: f64 = 0.2;
/// Steps per Hertz collision at the current approach speed.
const STEPS_PER_COLLISION: f64 = 50.0;

/// Contact step of a solo particle touching only the wall, from the contact itself rather than
/// the worst case: min(0.2 / ω(δ), t_H(v_n) / 50), clamped to [δt, 32 δt]. ω(δ) is the fastest
/// frequency of the current contact, √(max(k_n, 3.5 k_t) / m) with the Hertz tangent stiffnesses
/// k_n = 2E*√(aδ), k_t = 8G*√(aδ) (3.5 = 1 + a²m/I for the slip mode coupled with spin); the
/// Hertz time at the normal approach speed v_n bounds a step that an impact may follow. A
/// particle rolling or resting on a grain (small δ, v_n ≈ 0) takes steps several times δt.
pub(super) fn wall_contact_step(env: &Env, a: f64, m: f64, overlap: f64, vn: f64) -> f64 {
    step_from_contact(env, a, m, overlap, vn, 1.0)
}

/// What the step rules need to know about a particle's surroundings, in one pass over its wall
/// and its candidate partners.
struct Surroundings {
    /// Deepest current overlap (wall or partner), m, and the number of current contacts.
    deepest: f64,
    contacts: usize,
    /// Smallest gap to the wall or a partner, m (negative when touching).
    gap: f64,
    /// Largest relative speed to a partner, or the normal speed at the wall, m/s.
    relative_speed: f64,
    /// Largest relative speed to a partner, or the approach speed to the wall, m/s.
    closing_speed: f64,
}

/// `wall`: φ and the wall normal at the particle's centre.
fn surroundings(b: &Bodies, w: &Work, nbrs: &[u32], wall: (f64, [f64; 3])) -> Surroundings {
    let a = b.radius[w.i];
    let (phi, nw) = wall;
    let vn = dot(w.v, nw);
    let mut s = Surroundings {
        deepest: (a - phi).max(0.0),
        contacts: (a > phi) as usize,
        gap: phi - a,
        relative_speed: vn.abs(),
        closing_speed: (-vn).max(0.0),
    };
    for &j in nbrs {
        let j = j as usize;
        let d = sub(w.x, b.pos[j]);
        let gap = norm(d) - a - b.radius[j];
        if gap < 0.0 {
            s.contacts += 1;
            s.deepest = s.deepest.max(-gap);
        }
        s.gap = s.gap.min(gap);
        let vj = b.vel[j];
        let dv = norm([w.v[0] - vj[0], w.v[1] - vj[1], w.v[2] - vj[2]]);
        s.relative_speed = s.relative_speed.max(dv);
        s.closing_speed = s.closing_speed.max(dv);
    }
    s
}

/// The contact rule of [`wall_contact_step`] applied to particle pairs (R* = a/2, m* = m/2, the
/// stiffer case): ω from the deepest current overlap times (contacts + 1), the Hertz time at
/// the largest relative speed to a partner (normal speed at the wall) plus a tenth of its own
/// speed.
fn pair_contact_step(env: &Env, a: f64, w: &Work, s: &Surroundings) -> f64 {
    let m = mass(env.p, a);
    let v = s.relative_speed + 0.1 * norm(w.v);
    // Pair of equal spheres: R* = a/2, m* = m/2; every current contact stiffens the mode.
    step_from_contact(env, 0.5 * a, 0.5 * m, s.deepest, v, (s.contacts + 1) as f64)
}

/// Largest safe contact step for a particle touching partners (and maybe the wall): the pair
/// rule of [`pair_contact_step`].
pub(super) fn lock_contact_step(
    env: &Env,
    b: &Bodies,
    w: &Work,
    nbrs: &[u32],
    wall: (f64, [f64; 3]),
) -> f64 {
    let s = surroundings(b, w, nbrs, wall);
    pair_contact_step(env, b.radius[w.i], w, &s)
}

/// Step of a lock particle for its group: the pair contact rule while it touches something;
/// while it touches nothing, long enough to close half its smallest gap (to the wall or a
/// partner) at its closing speed (largest relative speed to a partner, or its approach to the
/// wall, plus a quarter of its own speed), so two particles drifting side by side take long
/// drag-exact steps and an approach slows geometrically down to the contact step.
pub(super) fn lock_step(
    env: &Env,
    b: &Bodies,
    w: &Work,
    nbrs: &[u32],
    wall: (f64, [f64; 3]),
) -> f64 {
    let s = surroundings(b, w, nbrs, wall);
    let contact = pair_contact_step(env, b.radius[w.i], w, &s);
    if s.gap <= 0.0 {
        return contact;
    }
    let speed = s.closing_speed + 0.25 * norm(w.v) + 1e-300;
    contact.max(0.5 * s.gap / speed)
}

/// The shared rule: min(0.2 / ω, t_H(v) / 50) clamped to [δt, 32 δt], for a contact of
/// effective radius `r` and mass `m` at overlap `overlap` and approach speed `v`, with
/// ω = √(contacts · max(k_n, 3.5 k_t) / m), k_n = 2E*√(rδ), k_t = 8G*√(rδ) (Hertz–Mindlin).
fn step_from_contact(env: &Env, r: f64, m: f64, overlap: f64, v: f64, contacts: f64) -> f64 {
    let p = env.p;
    let (kn, kt, t_imp) = match p.contact {
        ContactModel::HertzMindlin => {
            let s = (r * overlap.max(0.0)).sqrt();
            let e = p.effective_modulus();
            (
                2.0 * e * s,
                8.0 * p.effective_shear_modulus() * s,
                contact::hertz_time(m, r, e, v.max(1e-12)),
            )
        }
        ContactModel::Linear { kn, kt_over_kn } => {
            (kn, kn * kt_over_kn, contact::linear_time(m, kn))
        }
    };
    let omega = (contacts * kn.max(3.5 * kt) / m).sqrt();
    let by_freq = if omega > 0.0 {
        CONTACT_PHASE_PER_STEP / omega
    } else {
        f64::INFINITY
    };
    by_freq
        .min(t_imp / STEPS_PER_COLLISION)
        .clamp(env.dt, 32.0 * env.dt)
}
