//! Enduring wall contacts advanced quasi-statically: a particle that the drag (and its buoyant
//! weight) presses onto a grain rolls or slides along it at the velocity where drag, contact
//! force and friction balance, so it takes steps set by the flow and the wall's shape instead of
//! the contact oscillation (1–2 δt per step when resolved; the oscillation lasts a fraction of
//! a microsecond and is long damped out in an enduring contact).
//!
//! Steady state of the model itself (Stokes drag ζ(w − v) with ζ = 3πμd·f, Stokes torque
//! −8πμa³ω, Hertz–Mindlin contact with Coulomb friction, non-rotating fluid), for a sphere of
//! radius a on a wall with unit normal n (into the pore) and drift w = u + v_t ĝ (fluid velocity
//! at the centre plus settling), split into w_n = w·n < 0 (pressing) and w_t = |w − w_n n|, ê:
//! - normal balance: F_n = −ζ w_n, at the Hertz overlap δ = (3F_n / (4E*√a))^{2/3};
//! - rolling without slip (v + ω × (−a n) = 0, friction f opposing ê):
//!   |f| = w_t / c with c = 1/ζ + a²/(8πμa³), v = (w_t − |f|/ζ) ê (= 3/7 w_t for f = 1),
//!   ω = a|f|/(8πμa³) · n × ê;
//! - when that needs more than the Coulomb limit (|f| > μ_f F_n), sliding: |f| = μ_f F_n, with
//!   the same v and ω formulas.
//!
//! The relaxation to this state takes a few τ_p, so a particle is advanced this way only once it
//! is there (its velocity within 20 % of the steady one and its normal velocity below 5 % of the
//! drift), it touches nothing but the wall, and a step is worth taking (longer than 4 δt). The
//! step moves the centre at most `GLIDE_LENGTH` · min(voxel, a) with the velocity at the
//! predicted midpoint (second order in the path), then back onto the surface φ = a − δ; it is
//! refused (and the contact resolved in δt steps) where the wall normal turns by more than
//! ~25° within the step (edges, the ridges between two grains), and where the drag stops
//! pressing the particle on. The tangential spring is left at the value that carries the
//! friction force, so a return to resolved steps continues without a jolt.

use super::contact::{static_overlap, tangential_stiffness};
use super::integrate::{dot, drift, faxen, norm, sub, Bodies, Env, Work};
use super::params::DemParams;
use super::state::{Spring, WALL};
use std::f64::consts::PI;

/// Largest centre displacement of one quasi-static step, as a fraction of min(voxel, a).
pub(super) const GLIDE_LENGTH: f64 = 0.1;

/// Smallest cosine between the wall normals at the start, the midpoint and the end of a step.
const NORMAL_COS: f64 = 0.9;

/// Steady rolling or sliding of a sphere pressed onto a wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Glide {
    /// Centre velocity, m/s (tangential to the wall).
    pub velocity: [f64; 3],
    /// Spin, rad/s.
    pub spin: [f64; 3],
    /// Normal contact force F_n, N.
    pub normal_force: f64,
    /// Friction force on the particle at the contact, N (tangential).
    pub friction_force: [f64; 3],
    /// Overlap that carries F_n, m.
    pub overlap: f64,
    /// Rolling without slip (false: sliding at the Coulomb limit).
    pub rolling: bool,
}

/// The steady state (module doc) for a sphere of radius `a` (m) with drag factor `faxen` under
/// the drift `w` (m/s) on a wall of unit normal `n`; `None` when the drift does not press it on
/// (w·n ≥ 0: it leaves the wall).
pub fn steady_glide(p: &DemParams, a: f64, faxen: f64, w: [f64; 3], n: [f64; 3]) -> Option<Glide> {
    let wn = dot(w, n);
    if wn >= 0.0 {
        return None;
    }
    let zeta = 6.0 * PI * p.fluid_viscosity * a * faxen;
    let rot = 8.0 * PI * p.fluid_viscosity * a * a * a;
    let normal_force = -zeta * wn;
    let wt = [w[0] - wn * n[0], w[1] - wn * n[1], w[2] - wn * n[2]];
    let s = norm(wt);
    let e = if s > 0.0 {
        [wt[0] / s, wt[1] / s, wt[2] / s]
    } else {
        [0.0; 3]
    };
    let c = 1.0 / zeta + a * a / rot;
    let roll = s / c;
    let limit = p.friction * normal_force;
    let (f, rolling) = if roll <= limit {
        (roll, true)
    } else {
        (limit, false)
    };
    let v = s - f / zeta;
    let nxe = [
        n[1] * e[2] - n[2] * e[1],
        n[2] * e[0] - n[0] * e[2],
        n[0] * e[1] - n[1] * e[0],
    ];
    let om = a * f / rot;
    let overlap = static_overlap(p, a, normal_force);
    Some(Glide {
        velocity: [v * e[0], v * e[1], v * e[2]],
        spin: [om * nxe[0], om * nxe[1], om * nxe[2]],
        normal_force,
        friction_force: [-f * e[0], -f * e[1], -f * e[2]],
        overlap,
        rolling,
    })
}

/// The steady state at `x` (fluid velocity sampled there) and the wall there.
fn glide_at(env: &Env, a: f64, x: [f64; 3]) -> Option<(Glide, [f64; 3], [f64; 3], f64)> {
    let (phi, n) = env.walls.distance_and_normal(x);
    if n == [0.0; 3] {
        return None;
    }
    let u = env.fluid.velocity(x);
    let f = faxen(env.p, a, phi);
    let g = steady_glide(env.p, a, f, drift(env.p, a, u, f), n)?;
    Some((g, n, u, phi))
}

/// Moves `x` along the wall normal onto φ = a − δ (two Newton steps on the distance field).
fn onto_surface(env: &Env, mut x: [f64; 3], target: f64) -> [f64; 3] {
    for _ in 0..2 {
        let (phi, n) = env.walls.distance_and_normal(x);
        let d = target - phi;
        for k in 0..3 {
            x[k] += d * n[k];
        }
    }
    x
}

/// The predictor–corrector path of a step `h` from `x` with the steady state `g0` there:
/// the end point, the steady state, fluid velocity and normal there, and whether the wall normal
/// stayed within `NORMAL_COS` of `n0` along the way.
#[allow(clippy::type_complexity)]
fn glide_path(
    env: &Env,
    a: f64,
    x: [f64; 3],
    n0: [f64; 3],
    g0: &Glide,
    h: f64,
) -> Option<([f64; 3], Glide, [f64; 3], bool)> {
    let mut xm = x;
    for k in 0..3 {
        xm[k] += 0.5 * h * g0.velocity[k];
    }
    let xm = onto_surface(env, xm, a - g0.overlap);
    let (gm, nm, _, _) = glide_at(env, a, xm)?;
    let mut x1 = x;
    for k in 0..3 {
        x1[k] += h * gm.velocity[k];
    }
    let x1 = onto_surface(env, x1, a - gm.overlap);
    let (g1, n1, u1, _) = glide_at(env, a, x1)?;
    let smooth =
        dot(nm, n0) >= NORMAL_COS && dot(n1, n0) >= NORMAL_COS && dot(n1, nm) >= NORMAL_COS;
    Some((x1, g1, u1, smooth))
}

/// Whether the particle of `w` (touching the wall only: distance `phi` and normal `nw` at its
/// centre) is in an enduring contact that may be advanced quasi-statically, and the longest
/// such step up to `max_h` s: the path (`GLIDE_LENGTH`), half the gap to any neighbour at
/// the pair's speeds, and a trial of the path at that length (the wall must stay smooth and
/// keep pressing). `None`: resolve the contact in contact steps.
pub(super) fn glide_plan(
    env: &Env,
    b: &Bodies,
    w: &Work,
    nbrs: &[u32],
    phi: f64,
    nw: [f64; 3],
    max_h: f64,
) -> Option<f64> {
    let p = env.p;
    let a = b.radius[w.i];
    if !p.quasi_static_contacts || nw == [0.0; 3] || phi >= a {
        return None;
    }
    let f = faxen(p, a, phi);
    let w0 = drift(p, a, w.u, f);
    let g0 = steady_glide(p, a, f, w0, nw)?;
    // relaxed onto the steady state?
    let scale = norm(w0);
    if dot(w.v, nw).abs() > 0.05 * scale {
        return None;
    }
    let dv = [
        w.v[0] - g0.velocity[0],
        w.v[1] - g0.velocity[1],
        w.v[2] - g0.velocity[2],
    ];
    if norm(dv) > 0.2 * norm(g0.velocity) + 0.02 * scale {
        return None;
    }
    let speed = norm(g0.velocity);
    let mut h = max_h.min(GLIDE_LENGTH * env.walls.voxel_size.min(a) / speed.max(1e-300));
    for &j in nbrs {
        let j = j as usize;
        let d = sub(w.x, b.pos[j]);
        let gap = norm(d) - a - b.radius[j];
        if gap <= 0.0 {
            return None;
        }
        h = h.min(0.5 * gap / (speed + norm(b.vel[j])).max(1e-300));
    }
    if h < 4.0 * env.dt {
        return None;
    }
    let (_, _, _, smooth) = glide_path(env, a, w.x, nw, &g0, h)?;
    smooth.then_some(h)
}

/// Advances `w` by one quasi-static step of `h` s (planned by [`glide_plan`] for at least
/// `h`): centre, velocity and spin at the steady state at the end of the step, the fluid
/// velocity sampled there, and the tangential spring that carries the friction force
/// (F_t = −k_t ξ). Where the drag no longer presses the particle on (a shorter step than the
/// planned one may end elsewhere), it takes an exact drag step instead.
pub(super) fn glide_advance(env: &Env, b: &Bodies, w: &mut Work, h: f64) {
    let p = env.p;
    let a = b.radius[w.i];
    let (phi, nw) = env.walls.distance_and_normal(w.x);
    let f = faxen(p, a, phi);
    let path = steady_glide(p, a, f, drift(p, a, w.u, f), nw)
        .and_then(|g0| glide_path(env, a, w.x, nw, &g0, h));
    let Some((x1, g1, u1, _)) = path else {
        super::integrate::drag_step(env, w, a, phi, h);
        return;
    };
    w.x = x1;
    w.v = g1.velocity;
    w.om = g1.spin;
    w.u = u1;
    w.u_at = x1;
    w.f_prev = None;
    w.wall_at = None;
    let kt = tangential_stiffness(p, a, g1.overlap);
    let xi = if kt > 0.0 {
        g1.friction_force.map(|c| -c / kt)
    } else {
        [0.0; 3]
    };
    w.springs.clear();
    w.springs.push(Spring { partner: WALL, xi });
    w.max_overlap = w.max_overlap.max(g1.overlap / a);
}
