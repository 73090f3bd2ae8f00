//! Clusters in enduring contact advanced quasi-statically: particles that touch each other
//! (and maybe the wall and resting particles) and are carried along together by the drag, with
//! steps set by the flow and the geometry instead of the contact oscillation. It generalises
//! `rolling.rs` (one particle on the wall, in closed form) to any set of contacts.
//!
//! In an enduring contact the oscillation of the contact springs (period ~1 µs) is long damped
//! out and the particles' inertia (St ≪ 1) does not matter: each member k moves at the velocity
//! where drag, contact forces and friction balance,
//!   v_k = w_k + (1/ζ_k) Σ_c s_kc F_c,   ω_k = (1/(8πμa_k³)) Σ_c s_kc r_kc × F_c,
//! with w_k = u(x_k) + v_t ĝ (Faxén factor f in ζ_k = 6πμa_k f), F_c the force of contact c on
//! its first body (s = +1; −1 on the second), r_kc the contact point from k's centre. Each
//! contact's relative contact-point velocity g_c is linear in the forces, g = G F + g₀, and
//! - a sticking contact has g_c = 0 (3 equations),
//! - a sliding one has F_c = N_c (n_c + μ_f t̂_c), friction at the Coulomb limit along t̂_c,
//!   opposite to the slip, and only g_c · n_c = 0 (1 equation).
//!
//! The contacts start sticking; one whose friction would exceed μ_f N_c slides, and the slip
//! directions are iterated to a fixed point with diminishing steps (the k-th update moves the
//! direction 1/(k+2) of the way to the new one): the plain update falls into two-cycles, the
//! direction flipping by ~115° every iteration (a quarter of random pairs on a grain, and a
//! third of the quickstart's failed plans, never settled), and a fixed half step still cycles.
//! Only a state whose slip directions agree with the friction to 0.9999 is accepted, so the
//! steps change which states are found, not what a state is. A contact that would pull
//! (N_c < 0) separates: then the cluster is resolved in contact steps. The overlaps are the Hertz overlaps of N_c.
//!
//! A cluster is advanced this way only when every member has relaxed onto the steady state
//! (velocity within 20 % of the steady one, normal relative velocities below 5 % of the drift),
//! and for steps longer than 4 δt: at most `GLIDE_LENGTH` · min(voxel, a) of path for the
//! fastest member, half of every other gap (to the wall, resting or moving particles) at the
//! pair's speeds, and the wall normal turning by less than ~25°. The step is a midpoint
//! predictor–corrector; after each move the contacts are put back at their overlaps (wall
//! contacts along the wall normal, particle pairs along their line of centres, split by
//! mobility). The tangential springs are left at the values that carry the friction forces.

use super::contact::{static_overlap, tangential_stiffness};
use super::integrate::{dot, drift, faxen, norm, Bodies, Env, Work};
use super::rolling::GLIDE_LENGTH;
use super::state::{Spring, WALL};
use crate::geom::{add, cross, scale, sub, unit};
use std::f64::consts::PI;

/// Largest number of contacts solved as one cluster (3 unknowns each).
const MAX_CONTACTS: usize = 12;
/// After a cluster could not be planned (still relaxing, or a contact separating), its members
/// wait this many δt before the next try (the relaxation takes a few τ_p, ~100 δt and more).
pub(super) const RETRY_STEPS: f64 = 16.0;
/// Smallest cosine between a wall contact's normals along a step.
const NORMAL_COS: f64 = 0.9;

/// The other body of a contact.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Partner {
    /// Another member of the cluster (index into the members).
    Member(usize),
    /// The wall.
    Wall,
    /// A particle that does not move (retained), by its index in the set.
    Fixed(usize),
}

#[derive(Clone, Copy, Debug)]
struct Contact {
    /// Member the force `F_c` acts on (+).
    k: usize,
    partner: Partner,
}

/// A planned cluster: item indices of its members and its contacts.
#[derive(Clone, Debug)]
pub(super) struct ClusterPlan {
    pub members: Vec<usize>,
    contacts: Vec<Contact>,
    /// Longest step the plan allows, s.
    pub h: f64,
}

/// Slip-direction iterations of the friction fixed point (`Geometry::solve`).
const FRICTION_ITERATIONS: usize = 64;

/// Why a cluster has no quasi-static state at some positions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum NoSteadyState {
    /// A contact would pull: it separates.
    Separates,
    /// A wall normal is undefined, or the contact equations are singular.
    Degenerate,
    /// The friction iteration did not settle within `FRICTION_ITERATIONS`.
    Unsettled,
}

/// Quasi-static state of the cluster at some positions.
struct Solution {
    v: Vec<[f64; 3]>,
    om: Vec<[f64; 3]>,
    u: Vec<[f64; 3]>,
    /// Per contact: force on its first body, unit normal (towards it), overlap.
    force: Vec<[f64; 3]>,
    normal: Vec<[f64; 3]>,
    overlap: Vec<f64>,
}

/// Effective radius of a contact, m (R* = a for the wall).
fn r_eff(a: f64, partner_radius: Option<f64>) -> f64 {
    match partner_radius {
        Some(b) => a * b / (a + b),
        None => a,
    }
}

/// Solves the dense system `m` (n×n, row-major) x = `rhs` by Gaussian elimination with
/// partial pivoting; `None` when singular.
fn solve_dense(mut m: Vec<f64>, mut rhs: Vec<f64>) -> Option<Vec<f64>> {
    let n = rhs.len();
    let big = m.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    for col in 0..n {
        let piv =
            (col..n).max_by(|&a, &b| m[a * n + col].abs().total_cmp(&m[b * n + col].abs()))?;
        if m[piv * n + col].abs() <= 1e-13 * big {
            return None;
        }
        if piv != col {
            for c in 0..n {
                m.swap(piv * n + c, col * n + c);
            }
            rhs.swap(piv, col);
        }
        let d = m[col * n + col];
        for r in col + 1..n {
            let f = m[r * n + col] / d;
            if f != 0.0 {
                for c in col..n {
                    m[r * n + c] -= f * m[col * n + c];
                }
                rhs[r] -= f * rhs[col];
            }
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let mut s = rhs[r];
        for c in r + 1..n {
            s -= m[r * n + c] * x[c];
        }
        x[r] = s / m[r * n + r];
    }
    Some(x)
}

struct Geometry<'a> {
    env: &'a Env<'a>,
    b: &'a Bodies<'a>,
    radius: Vec<f64>,
}

impl Geometry<'_> {
    /// Unit normal of contact `c` (towards its first body) and the partner's radius.
    fn normal(&self, xs: &[[f64; 3]], c: &Contact) -> ([f64; 3], Option<f64>) {
        match c.partner {
            Partner::Wall => (self.env.walls.distance_and_normal(xs[c.k]).1, None),
            Partner::Member(l) => (unit(sub(xs[c.k], xs[l])), Some(self.radius[l])),
            Partner::Fixed(j) => (unit(sub(xs[c.k], self.b.pos[j])), Some(self.b.radius[j])),
        }
    }

    /// The quasi-static state at positions `xs` (module doc), or why there is none.
    fn solve(&self, xs: &[[f64; 3]], contacts: &[Contact]) -> Result<Solution, NoSteadyState> {
        let p = self.env.p;
        let mu = p.fluid_viscosity;
        let nm = xs.len();
        let mut u = Vec::with_capacity(nm);
        let mut w = Vec::with_capacity(nm);
        let mut zeta = Vec::with_capacity(nm);
        let mut rot = Vec::with_capacity(nm);
        for (k, &x) in xs.iter().enumerate() {
            let a = self.radius[k];
            let phi = if p.faxen {
                self.env.walls.distance_and_normal(x).0
            } else {
                f64::INFINITY
            };
            let f = faxen(p, a, phi);
            let uk = self.env.fluid.velocity(x);
            u.push(uk);
            w.push(drift(p, a, uk, f));
            zeta.push(6.0 * PI * mu * a * f);
            rot.push(8.0 * PI * mu * a * a * a);
        }
        let nc = contacts.len();
        // per contact: normal, lever arms (first body, second body if a member)
        let mut normal = Vec::with_capacity(nc);
        let mut reff = Vec::with_capacity(nc);
        let mut arms: Vec<[(usize, f64, [f64; 3]); 2]> = Vec::with_capacity(nc);
        for c in contacts {
            let (n, rb) = self.normal(xs, c);
            if n == [0.0; 3] {
                return Err(NoSteadyState::Degenerate);
            }
            let a = self.radius[c.k];
            normal.push(n);
            reff.push(r_eff(a, rb));
            let first = (c.k, 1.0, scale(n, -a));
            let second = match c.partner {
                Partner::Member(l) => (l, -1.0, scale(n, self.radius[l])),
                _ => (usize::MAX, 0.0, [0.0; 3]),
            };
            arms.push([first, second]);
        }
        // G: 3×3 block (c, d) = Σ_m s_mc s_md (I/ζ_m − [r_mc]×[r_md]× / rot_m)
        let n3 = 3 * nc;
        let mut g = vec![0.0; n3 * n3];
        let mut g0 = vec![0.0; n3];
        for c in 0..nc {
            for &(m, s, _) in &arms[c] {
                if s != 0.0 {
                    for q in 0..3 {
                        g0[3 * c + q] += s * w[m][q];
                    }
                }
            }
            for d in 0..nc {
                for &(m1, s1, r1) in &arms[c] {
                    for &(m2, s2, r2) in &arms[d] {
                        if s1 == 0.0 || s2 == 0.0 || m1 != m2 {
                            continue;
                        }
                        let ss = s1 * s2;
                        for q in 0..3 {
                            for e in 0..3 {
                                // column e: unit force e_e at d; ω from r2 × e_e, velocity at
                                // the contact point −r1 × ω
                                let mut fe = [0.0; 3];
                                fe[e] = 1.0;
                                let om = scale(cross(r2, fe), 1.0 / rot[m1]);
                                let vr = cross(om, r1);
                                let lin = if q == e { 1.0 / zeta[m1] } else { 0.0 };
                                g[(3 * c + q) * n3 + 3 * d + e] += ss * (lin + vr[q]);
                            }
                        }
                    }
                }
            }
        }
        // sticking / sliding iteration
        let mut sliding: Vec<Option<[f64; 3]>> = vec![None; nc];
        let mut force = vec![[0.0; 3]; nc];
        for it in 0..FRICTION_ITERATIONS {
            // reduced unknowns y: 3 per sticking contact, 1 per sliding one (F = N (n + μ t̂))
            let mut col_of = Vec::with_capacity(nc);
            let mut nu = 0;
            for s in &sliding {
                col_of.push(nu);
                nu += if s.is_some() { 1 } else { 3 };
            }
            let mut a = vec![0.0; nu * nu];
            let mut rhs = vec![0.0; nu];
            for c in 0..nc {
                // equations of contact c: rows of G (and g0) projected on Q_c
                let rows: Vec<[f64; 3]> = match sliding[c] {
                    None => vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                    Some(_) => vec![normal[c]],
                };
                for (ri, qv) in rows.iter().enumerate() {
                    let row = col_of[c] + ri;
                    rhs[row] = -(0..3).map(|q| qv[q] * g0[3 * c + q]).sum::<f64>();
                    for d in 0..nc {
                        // G_cd projected: qvᵀ G_cd
                        let mut gq = [0.0; 3];
                        for e in 0..3 {
                            gq[e] = (0..3)
                                .map(|q| qv[q] * g[(3 * c + q) * n3 + 3 * d + e])
                                .sum();
                        }
                        match sliding[d] {
                            None => {
                                for e in 0..3 {
                                    a[row * nu + col_of[d] + e] += gq[e];
                                }
                            }
                            Some(t) => {
                                let dir = [
                                    normal[d][0] + p.friction * t[0],
                                    normal[d][1] + p.friction * t[1],
                                    normal[d][2] + p.friction * t[2],
                                ];
                                a[row * nu + col_of[d]] += dot(gq, dir);
                            }
                        }
                    }
                }
            }
            let y = solve_dense(a, rhs).ok_or(NoSteadyState::Degenerate)?;
            for c in 0..nc {
                force[c] = match sliding[c] {
                    None => [y[col_of[c]], y[col_of[c] + 1], y[col_of[c] + 2]],
                    Some(t) => {
                        let nn = y[col_of[c]];
                        [
                            nn * (normal[c][0] + p.friction * t[0]),
                            nn * (normal[c][1] + p.friction * t[1]),
                            nn * (normal[c][2] + p.friction * t[2]),
                        ]
                    }
                };
            }
            // relative contact velocities with these forces
            let mut changed = false;
            for c in 0..nc {
                let n = normal[c];
                let fnorm = dot(force[c], n);
                if fnorm < 0.0 {
                    return Err(NoSteadyState::Separates);
                }
                let ft = sub(force[c], scale(n, fnorm));
                match sliding[c] {
                    None => {
                        let ftm = norm(ft);
                        if ftm > p.friction * fnorm * (1.0 + 1e-9) {
                            sliding[c] = Some(scale(ft, 1.0 / ftm));
                            changed = true;
                        }
                    }
                    Some(t) => {
                        // friction opposes the slip: t̂ = −slip_t / |slip_t|
                        let mut gc = [0.0; 3];
                        for q in 0..3 {
                            gc[q] = g0[3 * c + q]
                                + (0..n3)
                                    .map(|j| g[(3 * c + q) * n3 + j] * force[j / 3][j % 3])
                                    .sum::<f64>();
                        }
                        let slip = sub(gc, scale(n, dot(gc, n)));
                        let sm = norm(slip);
                        let t_new = if sm > 0.0 { scale(slip, -1.0 / sm) } else { t };
                        if dot(t_new, t) < 0.9999 {
                            // diminishing steps toward the new direction (1/2, 1/3, …)
                            let beta = 1.0 / (2.0 + it as f64);
                            sliding[c] = Some(unit(add(scale(t, 1.0 - beta), scale(t_new, beta))));
                            changed = true;
                        }
                    }
                }
            }
            if !changed {
                let mut v = w.clone();
                let mut om = vec![[0.0; 3]; nm];
                for c in 0..nc {
                    for &(m, s, r) in &arms[c] {
                        if s == 0.0 {
                            continue;
                        }
                        let f = scale(force[c], s);
                        let t = cross(r, f);
                        for q in 0..3 {
                            v[m][q] += f[q] / zeta[m];
                            om[m][q] += t[q] / rot[m];
                        }
                    }
                }
                let overlap = (0..nc)
                    .map(|c| static_overlap(p, reff[c], dot(force[c], normal[c])))
                    .collect();
                return Ok(Solution {
                    v,
                    om,
                    u,
                    force,
                    normal,
                    overlap,
                });
            }
        }
        Err(NoSteadyState::Unsettled)
    }

    /// Puts every contact back at its overlap (three Gauss–Seidel passes, module doc).
    fn project(&self, xs: &mut [[f64; 3]], contacts: &[Contact], overlap: &[f64]) {
        let mu = self.env.p.fluid_viscosity;
        for _ in 0..3 {
            for (c, ct) in contacts.iter().enumerate() {
                let k = ct.k;
                let a = self.radius[k];
                match ct.partner {
                    Partner::Wall => {
                        let (phi, n) = self.env.walls.distance_and_normal(xs[k]);
                        let d = a - overlap[c] - phi;
                        for q in 0..3 {
                            xs[k][q] += d * n[q];
                        }
                    }
                    Partner::Fixed(j) => {
                        let d = sub(xs[k], self.b.pos[j]);
                        let n = unit(d);
                        let corr = a + self.b.radius[j] - overlap[c] - norm(d);
                        for q in 0..3 {
                            xs[k][q] += corr * n[q];
                        }
                    }
                    Partner::Member(l) => {
                        let d = sub(xs[k], xs[l]);
                        let n = unit(d);
                        let corr = a + self.radius[l] - overlap[c] - norm(d);
                        // split by mobility 1/ζ ∝ 1/a
                        let (mk, ml) = (1.0 / (mu * a), 1.0 / (mu * self.radius[l]));
                        let (fk, fl) = (mk / (mk + ml), ml / (mk + ml));
                        for q in 0..3 {
                            xs[k][q] += fk * corr * n[q];
                            xs[l][q] -= fl * corr * n[q];
                        }
                    }
                }
            }
        }
    }

    /// Midpoint predictor–corrector step of `h` from `x0` with the solution `s0` there.
    fn path(
        &self,
        x0: &[[f64; 3]],
        contacts: &[Contact],
        s0: &Solution,
        h: f64,
    ) -> Option<(Vec<[f64; 3]>, Solution, bool)> {
        let mut xm: Vec<[f64; 3]> = x0
            .iter()
            .zip(&s0.v)
            .map(|(x, v)| {
                [
                    x[0] + 0.5 * h * v[0],
                    x[1] + 0.5 * h * v[1],
                    x[2] + 0.5 * h * v[2],
                ]
            })
            .collect();
        self.project(&mut xm, contacts, &s0.overlap);
        let sm = self.solve(&xm, contacts).ok()?;
        let mut x1: Vec<[f64; 3]> = x0
            .iter()
            .zip(&sm.v)
            .map(|(x, v)| [x[0] + h * v[0], x[1] + h * v[1], x[2] + h * v[2]])
            .collect();
        self.project(&mut x1, contacts, &sm.overlap);
        let s1 = self.solve(&x1, contacts).ok()?;
        let smooth = contacts.iter().enumerate().all(|(c, ct)| {
            ct.partner != Partner::Wall
                || (dot(s0.normal[c], sm.normal[c]) >= NORMAL_COS
                    && dot(s0.normal[c], s1.normal[c]) >= NORMAL_COS)
        });
        Some((x1, s1, smooth))
    }
}

/// Contacts among the members (item indices into `items`), with the wall and with resting
/// particles, at the current positions; `None` when a member touches a moving particle outside
/// the cluster.
fn find_contacts(
    env: &Env,
    b: &Bodies,
    items: &[Work],
    members: &[usize],
    nbrs: &[&[u32]],
) -> Option<Vec<Contact>> {
    let mut contacts = Vec::new();
    for (k, &it) in members.iter().enumerate() {
        let w = &items[it];
        let a = b.radius[w.i];
        if env.walls.distance_and_normal(w.x).0 < a {
            contacts.push(Contact {
                k,
                partner: Partner::Wall,
            });
        }
        for &j in nbrs[k] {
            let j = j as usize;
            let member = members.iter().position(|&m| items[m].i == j);
            let pos_j = match member {
                Some(l) => items[members[l]].x,
                None => b.pos[j],
            };
            if norm(sub(w.x, pos_j)) >= a + b.radius[j] {
                continue;
            }
            match member {
                Some(l) => {
                    let known = contacts.iter().any(|c: &Contact| {
                        (c.k == l && c.partner == Partner::Member(k))
                            || (c.k == k && c.partner == Partner::Member(l))
                    });
                    if !known {
                        contacts.push(Contact {
                            k,
                            partner: Partner::Member(l),
                        });
                    }
                }
                None if b.frozen[j] => contacts.push(Contact {
                    k,
                    partner: Partner::Fixed(j),
                }),
                None => return None,
            }
        }
    }
    Some(contacts)
}

/// Plans a quasi-static step of at most `max_h` s for the cluster `members` (item indices of
/// particles in contact with each other, the wall or resting particles; `nbrs` their candidate
/// partners, in the same order); `None` when it must be resolved in contact steps (module doc).
pub(super) fn plan(
    env: &Env,
    b: &Bodies,
    items: &[Work],
    members: &[usize],
    nbrs: &[&[u32]],
    max_h: f64,
) -> Option<ClusterPlan> {
    let p = env.p;
    if !p.quasi_static_contacts {
        return None;
    }
    let contacts = find_contacts(env, b, items, members, nbrs)?;
    if contacts.is_empty() || contacts.len() > MAX_CONTACTS {
        return None;
    }
    let geo = Geometry {
        env,
        b,
        radius: members.iter().map(|&m| b.radius[items[m].i]).collect(),
    };
    let xs: Vec<[f64; 3]> = members.iter().map(|&m| items[m].x).collect();
    let s0 = geo.solve(&xs, &contacts).ok()?;
    // relaxed onto the steady state?
    let mut wmax = 0.0f64;
    for (k, u) in s0.u.iter().enumerate() {
        wmax = wmax.max(norm(drift(p, geo.radius[k], *u, 1.0)));
    }
    for (k, &m) in members.iter().enumerate() {
        let dv = norm(sub(items[m].v, s0.v[k]));
        if dv > 0.2 * norm(s0.v[k]) + 0.02 * wmax {
            return None;
        }
    }
    for (c, ct) in contacts.iter().enumerate() {
        let vk = items[members[ct.k]].v;
        let vl = match ct.partner {
            Partner::Member(l) => items[members[l]].v,
            _ => [0.0; 3],
        };
        if dot(sub(vk, vl), s0.normal[c]).abs() > 0.05 * wmax {
            return None;
        }
    }
    // step: path, and half of every other gap at the pair's speeds
    let speed = s0.v.iter().map(|v| norm(*v)).fold(0.0, f64::max);
    let amin = geo.radius.iter().copied().fold(f64::INFINITY, f64::min);
    let mut h = max_h.min(GLIDE_LENGTH * env.walls.voxel_size.min(amin) / speed.max(1e-300));
    for (k, &m) in members.iter().enumerate() {
        let w = &items[m];
        let a = geo.radius[k];
        let sk = norm(s0.v[k]);
        if !contacts
            .iter()
            .any(|c| c.k == k && c.partner == Partner::Wall)
        {
            let gap = env.walls.distance_and_normal(w.x).0 - a;
            h = h.min(0.5 * gap / sk.max(1e-300));
        }
        for &j in nbrs[k] {
            let j = j as usize;
            if members.iter().any(|&mm| items[mm].i == j) {
                continue;
            }
            let touching = contacts
                .iter()
                .any(|c| c.k == k && c.partner == Partner::Fixed(j));
            if touching {
                continue;
            }
            let gap = norm(sub(w.x, b.pos[j])) - a - b.radius[j];
            h = h.min(0.5 * gap / (sk + norm(b.vel[j])).max(1e-300));
        }
    }
    // member pairs not in contact
    for k in 0..members.len() {
        for l in k + 1..members.len() {
            let touching = contacts.iter().any(|c| {
                (c.k == k && c.partner == Partner::Member(l))
                    || (c.k == l && c.partner == Partner::Member(k))
            });
            if !touching {
                let gap = norm(sub(xs[k], xs[l])) - geo.radius[k] - geo.radius[l];
                h = h.min(0.5 * gap / (norm(s0.v[k]) + norm(s0.v[l])).max(1e-300));
            }
        }
    }
    if h.is_nan() || h < 4.0 * env.dt {
        return None;
    }
    let (_, _, smooth) = geo.path(&xs, &contacts, &s0, h)?;
    smooth.then(|| ClusterPlan {
        members: members.to_vec(),
        contacts,
        h,
    })
}

/// Advances the planned cluster by `h` ≤ `plan.h`: positions, velocities and spins at the
/// quasi-static state at the end, fluid velocity sampled there, tangential springs that carry
/// the friction forces. Returns false (nothing changed) if the state can no longer be solved.
pub(super) fn advance(
    env: &Env,
    b: &Bodies,
    items: &mut [Work],
    plan: &ClusterPlan,
    h: f64,
) -> bool {
    let p = env.p;
    let geo = Geometry {
        env,
        b,
        radius: plan.members.iter().map(|&m| b.radius[items[m].i]).collect(),
    };
    let xs: Vec<[f64; 3]> = plan.members.iter().map(|&m| items[m].x).collect();
    let Ok(s0) = geo.solve(&xs, &plan.contacts) else {
        return false;
    };
    let Some((x1, s1, _)) = geo.path(&xs, &plan.contacts, &s0, h) else {
        return false;
    };
    let ids: Vec<u64> = plan.members.iter().map(|&m| b.id[items[m].i]).collect();
    for (k, &m) in plan.members.iter().enumerate() {
        let w = &mut items[m];
        w.x = x1[k];
        w.v = s1.v[k];
        w.om = s1.om[k];
        w.u = s1.u[k];
        w.u_at = x1[k];
        w.f_prev = None;
        w.wall_at = None;
        w.springs.clear();
    }
    for (c, ct) in plan.contacts.iter().enumerate() {
        let n = s1.normal[c];
        let f = s1.force[c];
        let ft = sub(f, scale(n, dot(f, n)));
        let (a, rb) = match ct.partner {
            Partner::Member(l) => (geo.radius[ct.k], Some(geo.radius[l])),
            Partner::Fixed(j) => (geo.radius[ct.k], Some(b.radius[j])),
            Partner::Wall => (geo.radius[ct.k], None),
        };
        let r = r_eff(a, rb);
        let kt = tangential_stiffness(p, r, s1.overlap[c]);
        let xi = if kt > 0.0 {
            scale(ft, -1.0 / kt)
        } else {
            [0.0; 3]
        };
        let first = &mut items[plan.members[ct.k]];
        first.max_overlap = first.max_overlap.max(s1.overlap[c] / a);
        let partner_id = match ct.partner {
            Partner::Wall => WALL,
            Partner::Fixed(j) => b.id[j],
            Partner::Member(l) => ids[l],
        };
        first.springs.push(Spring {
            partner: partner_id,
            xi,
        });
        if let Partner::Member(l) = ct.partner {
            let second = &mut items[plan.members[l]];
            second.springs.push(Spring {
                partner: ids[ct.k],
                xi: scale(xi, -1.0),
            });
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::native::dem::contact::ContactLaw;
    use crate::native::dem::params::DemParams;
    use crate::native::dem::state::ParticleSet;
    use crate::native::dem::tests::floor_box;
    use crate::native::dem::walls::WallField;
    use crate::native::dem::FluidVelocity;
    use rand::{Rng, SeedableRng};

    /// u = u0 + ∇u · (x − x0), m/s.
    struct Linear {
        u0: [f64; 3],
        grad: [[f64; 3]; 3],
        x0: [f64; 3],
    }
    impl FluidVelocity for Linear {
        fn velocity(&self, x: [f64; 3]) -> [f64; 3] {
            let d = sub(x, self.x0);
            let mut u = self.u0;
            for (q, row) in self.grad.iter().enumerate() {
                u[q] += dot(*row, d);
            }
            u
        }
    }

    /// Relative velocity of the contact points of contact `c` (first body minus partner), m/s.
    fn contact_slip(s: &Solution, radius: &[f64], c: &Contact, n: [f64; 3]) -> [f64; 3] {
        let a = radius[c.k];
        let own = add(s.v[c.k], cross(s.om[c.k], scale(n, -a)));
        match c.partner {
            Partner::Member(l) => sub(own, add(s.v[l], cross(s.om[l], scale(n, radius[l])))),
            _ => own,
        }
    }

    #[test]
    fn a_pair_on_a_grain_settles_into_a_coulomb_consistent_steady_state() {
        let p = DemParams::default();
        let law = ContactLaw::new(&p);
        let h = 2e-6;
        let walls = WallField::from_mask(&floor_box([40, 40, 20], h, 4)).unwrap();
        let floor = 4.0 * h;
        let a = 5e-6;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut draw = || rng.gen_range(-1.0..1.0);
        let (mut settled, mut separates, mut unsettled) = (0, 0, 0);
        for _ in 0..2000 {
            // member 0 on the floor, member 1 touching it from above at a random angle
            let x0 = [40e-6, 40e-6, floor + a - 1e-9];
            let mut n = [draw(), draw(), 0.5 * (draw() + 1.0)];
            n = unit(n);
            let x1 = add(x0, scale(n, 2.0 * a - 1e-9));
            let mut set = ParticleSet::new();
            set.push(x0, [0.0; 3], a);
            set.push(x1, [0.0; 3], a);
            let frozen = vec![false; 2];
            let b = Bodies::of(&set, &frozen, &frozen);
            // a shear flow of ~1 mm/s over a radius, of random orientation
            let mut grad = [[0.0; 3]; 3];
            for row in grad.iter_mut() {
                *row = [draw(), draw(), draw()].map(|g| 200.0 * g);
            }
            let fluid = Linear {
                u0: [1e-3 * draw(), 1e-3 * draw(), -1e-4 * (draw() + 1.0)],
                grad,
                x0,
            };
            let env = Env {
                p: &p,
                law: &law,
                walls: &walls,
                fluid: &fluid,
                dt: 1e-7,
            };
            let geo = Geometry {
                env: &env,
                b: &b,
                radius: vec![a, a],
            };
            let mut contacts = vec![
                Contact {
                    k: 0,
                    partner: Partner::Wall,
                },
                Contact {
                    k: 0,
                    partner: Partner::Member(1),
                },
            ];
            if walls.distance_and_normal(x1).0 < a {
                contacts.push(Contact {
                    k: 1,
                    partner: Partner::Wall,
                });
            }
            let xs = [x0, x1];
            match geo.solve(&xs, &contacts) {
                Ok(s) => {
                    settled += 1;
                    for (c, ct) in contacts.iter().enumerate() {
                        let n = s.normal[c];
                        let f = s.force[c];
                        let fnorm = dot(f, n);
                        let ft = sub(f, scale(n, fnorm));
                        let g = contact_slip(&s, &geo.radius, ct, n);
                        let gt = sub(g, scale(n, dot(g, n)));
                        let scale_v = 1e-3;
                        assert!(fnorm >= 0.0);
                        assert!(dot(g, n).abs() < 1e-6 * scale_v, "normal velocity {g:?}");
                        assert!(
                            norm(ft) <= p.friction * fnorm * (1.0 + 1e-6),
                            "{ft:?} {fnorm}"
                        );
                        if norm(ft) < p.friction * fnorm * (1.0 - 1e-6) {
                            assert!(norm(gt) < 1e-6 * scale_v, "sticking contact slips {gt:?}");
                        } else if norm(gt) > 1e-6 * scale_v {
                            // sliding: friction opposes the slip
                            let cos = -dot(ft, gt) / (norm(ft) * norm(gt));
                            assert!(cos > 0.999, "friction along the slip: cos {cos}");
                        }
                    }
                }
                Err(NoSteadyState::Separates) => separates += 1,
                Err(NoSteadyState::Unsettled) => unsettled += 1,
                Err(NoSteadyState::Degenerate) => {}
            }
        }
        // the plain 8-iteration update settled 380 and left 533 unsettled (this draw)
        eprintln!("settled {settled}, separates {separates}, unsettled {unsettled} of 2000");
        assert!(settled >= 850, "{settled}");
        assert!(unsettled <= 20, "{unsettled}");
    }
}
