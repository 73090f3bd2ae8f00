//! The macro step: choose H from the flow, mark what could touch what within H, advance free
//! particles with one exact drag step, solo particles adaptively, and groups of moving particles
//! that may collide in lock-step contact sub-steps; retained particles stay frozen.
//!
//! - H = min(remaining, `max_macro_step`, `macro_cfl` · min(voxel, a_min) / s_max), with
//!   s_max the largest of |v| and |w| (w = u + v_t ĝ, the drift) over moving particles and the
//!   injector's inflow speed.
//! - Reach of a moving particle: r = 2 s H + δt s + `skin_fraction` · a (its velocity stays
//!   between v and w under the exact drag solution; 2 is the safety factor).
//! - Candidates (cell list, rebuilt every macro step): a frozen partner within r; a moving
//!   partner within 2H (|Δv| + 0.1 (s_i + s_j)) + δt (s_i + s_j) + skins, |Δv| the larger of the
//!   relative velocity and relative drift (particles carried by the same flow close their gap
//!   only through their relative motion).
//! - Modes: Frozen (retained); Lock (a moving candidate: sub-cycled in lock step, velocity
//!   Verlet with drag-exact kicks, with the smallest of the members' `lock_contact_step`, ≥ δt);
//!   Solo (only walls within r or frozen candidates: adaptive steps,
//!   see `integrate::solo_steps`); Free (nothing within reach: one exact drag step of H with the
//!   fluid velocity at the predicted midpoint). `Scheme::FixedStep` puts every moving particle in
//!   Lock: one global contact step, the reference a LIGGGHTS-like code pays.
//! - A lock group whose particle outruns its reach cuts H short; the others then take the
//!   shortened H.

use super::capture;
use super::cells::CellList;
use super::cluster_glide;
use super::contact::{self, ContactLaw};
use super::error::DemError;
use super::inject::Injector;
use super::integrate::{self, norm, Bodies, Env, Work};
use super::params::{DemParams, Scheme};
use super::rolling;
use super::state::{EventKind, ParticleEvent, ParticleSet, ParticleState};
use super::stepsize;
use super::walls::WallField;
use super::FluidVelocity;
use crate::geom::sub;
use rayon::prelude::*;

/// What one call of [`Dem::advance`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepStats {
    /// Particle steps of any length (free flight, adaptive, contact).
    pub particle_steps: u64,
    /// Of those, steps of the contact size δt.
    pub contact_particle_steps: u64,
    /// Of those, steps in which the particle touched a wall or another particle.
    pub touching_particle_steps: u64,
    /// Of the touching steps, quasi-static steps of enduring wall contacts (`rolling.rs`).
    pub glide_particle_steps: u64,
    pub macro_steps: u64,
    /// Lock-step contact sub-steps (each over the whole lock group).
    pub lock_substeps: u64,
    /// Mean over macro steps of (solo + lock particles) / moving particles.
    pub active_fraction: f64,
    /// Mean over macro steps of lock particles / moving particles.
    pub lock_fraction: f64,
    /// Largest overlap / radius seen.
    pub max_overlap_ratio: f64,
    /// Kinetic energy at the end, J.
    pub kinetic_energy: f64,
    /// Largest kinetic energy at a macro-step end, J.
    pub max_kinetic_energy: f64,
    /// Largest speed of one particle at a macro-step end, m/s.
    pub max_speed: f64,
    pub injected: u64,
    pub exited: u64,
    pub retained: u64,
    /// Particles whose displacement exceeded their reach within a macro step (lock groups cut
    /// the step short instead; this counts solo particles and should stay 0).
    pub reach_violations: u64,
    /// Last contact step δt and mean macro step H, s.
    pub contact_step: f64,
    pub mean_macro_step: f64,
    /// Any non-finite position or velocity at the end.
    pub non_finite: bool,
}

/// Fraction of the particles' speeds added to their relative speed when bounding how fast a
/// moving pair can close its gap within a macro step (the flow changes along their paths).
const PAIR_FLOW_MARGIN: f64 = 0.1;

/// Lock groups smaller than this are sub-cycled on one thread: a sub-step of one member costs
/// about a microsecond, less than waking the pool twice per sub-step (measured on the quickstart
/// scene: with a threshold of 64 a third of the run was spent in futex waits).
const LOCK_PARALLEL_MIN: usize = 512;

/// A lock group plans its touching clusters for a quasi-static step (cluster_glide.rs) only
/// when its other members allow a sub-step of at least this many contact steps δt.
const CLUSTER_MIN_STEPS: f64 = 8.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    Frozen,
    Free,
    Solo,
    Lock,
}

/// The particle solver: parameters, contact constants and scratch memory; the state lives in
/// [`ParticleSet`].
pub struct Dem {
    pub params: DemParams,
    pub law: ContactLaw,
    /// Axis whose max face is the outlet (for `ParticleSet::exited_other`); `None`: any face.
    pub outlet_axis: Option<usize>,
    cells: CellList,
    mode: Vec<Mode>,
    reach: Vec<f64>,
    nbrs: Vec<Vec<u32>>,
    frozen: Vec<bool>,
    slow: Vec<bool>,
}

impl Dem {
    pub fn new(params: DemParams) -> Result<Dem, DemError> {
        params.validate()?;
        let law = ContactLaw::new(&params);
        Ok(Dem {
            params,
            law,
            outlet_axis: None,
            cells: CellList::default(),
            mode: Vec::new(),
            reach: Vec::new(),
            nbrs: Vec::new(),
            frozen: Vec::new(),
            slow: Vec::new(),
        })
    }

    /// Contact step δt for the current particles (smallest radius, impact speed ≥ `speed`), s.
    pub fn contact_step(&self, set: &ParticleSet, speed: f64) -> f64 {
        let a = set
            .radius
            .iter()
            .copied()
            .fold(0.5 * self.params.diameter.range().0, f64::min);
        contact::contact_step(&self.params, a, speed.max(self.params.impact_speed))
    }

    /// Advances the set by `duration` s without injection.
    pub fn advance(
        &mut self,
        set: &mut ParticleSet,
        fluid: &dyn FluidVelocity,
        walls: &WallField,
        duration: f64,
        events: &mut Vec<ParticleEvent>,
    ) -> StepStats {
        self.run(set, fluid, walls, duration, None, events)
    }

    /// Advances by `duration` s, injecting after every macro step for the time it covered.
    pub fn advance_with_injection(
        &mut self,
        set: &mut ParticleSet,
        fluid: &dyn FluidVelocity,
        walls: &WallField,
        injector: &mut Injector,
        duration: f64,
        events: &mut Vec<ParticleEvent>,
    ) -> StepStats {
        self.outlet_axis = Some(injector.axis.index());
        self.run(set, fluid, walls, duration, Some(injector), events)
    }

    /// Re-activates retained particles whose local flow changed: |u_now − u_capture| >
    /// `release_fraction` · |u_capture| + `speed_floor`. Returns the number released.
    pub fn release_check(
        &mut self,
        set: &mut ParticleSet,
        fluid: &dyn FluidVelocity,
        events: &mut Vec<ParticleEvent>,
    ) -> u64 {
        let cap = &self.params.capture;
        let mut n = 0;
        for i in 0..set.len() {
            let ParticleState::Retained { mechanism, .. } = set.state[i] else {
                continue;
            };
            let now = capture::approach_flow(fluid, set.position[i], set.radius[i]);
            if capture::released(set.capture_fluid[i], now, mechanism, cap) {
                set.state[i] = ParticleState::Free;
                set.arrest[i] = capture::Arrest::STOPPED;
                n += 1;
                events.push(ParticleEvent {
                    id: set.id[i],
                    kind: EventKind::Released,
                    time: set.time,
                    position: set.position[i],
                    diameter: 2.0 * set.radius[i],
                });
            }
        }
        n
    }

    fn run(
        &mut self,
        set: &mut ParticleSet,
        fluid: &dyn FluidVelocity,
        walls: &WallField,
        duration: f64,
        mut injector: Option<&mut Injector>,
        events: &mut Vec<ParticleEvent>,
    ) -> StepStats {
        let mut st = StepStats::default();
        let t_end = set.time + duration;
        let (mut act_sum, mut lock_sum, mut h_sum) = (0.0, 0.0, 0.0);
        let retained0 = set.retained();
        let injected0 = set.injected;
        let exited0 = set.exited;
        while set.time < t_end - 1e-12 * duration.max(1e-300) {
            let extra = injector.as_ref().map(|j| j.max_inflow_speed).unwrap_or(0.0);
            let (h, dt, moving, solo, lock) =
                self.macro_step(set, fluid, walls, t_end - set.time, extra, events, &mut st);
            if moving > 0 {
                act_sum += (solo + lock) as f64 / moving as f64;
                lock_sum += lock as f64 / moving as f64;
            }
            h_sum += h;
            st.macro_steps += 1;
            st.contact_step = dt;
            if let Some(inj) = injector.as_deref_mut() {
                inj.inject(set, fluid, walls, set.time - h, set.time, events);
            }
            let ke = set.kinetic_energy(self.params.density);
            st.max_kinetic_energy = st.max_kinetic_energy.max(ke);
            st.max_speed = st.max_speed.max(set.max_speed());
        }
        if st.macro_steps > 0 {
            st.active_fraction = act_sum / st.macro_steps as f64;
            st.lock_fraction = lock_sum / st.macro_steps as f64;
            st.mean_macro_step = h_sum / st.macro_steps as f64;
        }
        st.kinetic_energy = set.kinetic_energy(self.params.density);
        st.injected = set.injected - injected0;
        st.exited = set.exited - exited0;
        st.retained = set.retained().saturating_sub(retained0);
        st.non_finite = set
            .position
            .iter()
            .chain(set.velocity.iter())
            .any(|v| !v.iter().all(|c| c.is_finite()));
        st
    }

    /// One macro step; returns (H taken, δt, moving, solo, lock counts).
    #[allow(clippy::too_many_arguments)]
    fn macro_step(
        &mut self,
        set: &mut ParticleSet,
        fluid: &dyn FluidVelocity,
        walls: &WallField,
        remaining: f64,
        extra_speed: f64,
        events: &mut Vec<ParticleEvent>,
        st: &mut StepStats,
    ) -> (f64, f64, usize, usize, usize) {
        let p = &self.params;
        let n = set.len();
        // 1. Fluid velocity and drift at every moving particle; speed bound.
        let u0: Vec<[f64; 3]> = (0..n)
            .into_par_iter()
            .map(|i| {
                if set.is_retained(i) {
                    [0.0; 3]
                } else {
                    fluid.velocity(set.position[i])
                }
            })
            .collect();
        let mut vmax = extra_speed;
        let mut amin = 0.5 * p.diameter.range().0;
        let drifts: Vec<[f64; 3]> = (0..n)
            .map(|i| integrate::drift(p, set.radius[i], u0[i], 1.0))
            .collect();
        let speeds: Vec<f64> = (0..n)
            .map(|i| {
                if set.is_retained(i) {
                    return 0.0;
                }
                norm(set.velocity[i]).max(norm(drifts[i]))
            })
            .collect();
        for (&s, &a) in speeds.iter().zip(&set.radius) {
            vmax = vmax.max(s);
            amin = amin.min(a);
        }
        let len = walls.voxel_size.min(amin);
        let mut h = remaining.min(p.max_macro_step);
        if vmax > 0.0 {
            h = h.min(p.macro_cfl * len / vmax);
        }
        let dt = contact::contact_step(p, amin, (2.0 * vmax).max(p.impact_speed));
        h = h.min(p.max_substeps * dt);
        // 2. Reach and neighbour candidates.
        self.frozen.clear();
        self.frozen.extend((0..n).map(|i| set.is_retained(i)));
        self.reach.clear();
        self.reach.extend((0..n).map(|i| {
            if self.frozen[i] {
                0.0
            } else {
                2.0 * speeds[i] * h + p.skin_fraction * set.radius[i] + dt * speeds[i]
            }
        }));
        let amax = set.radius.iter().copied().fold(0.0, f64::max);
        let rmax = self.reach.iter().copied().fold(0.0, f64::max);
        self.cells.rebuild(&set.position, 2.0 * amax + 2.0 * rmax);
        self.nbrs.resize_with(n, Vec::new);
        {
            let cells = &self.cells;
            let reach = &self.reach;
            let frozen = &self.frozen;
            let pos = &set.position;
            let rad = &set.radius;
            let vel = &set.velocity;
            let speeds = &speeds;
            let drifts = &drifts;
            let skin = p.skin_fraction;
            self.nbrs.par_iter_mut().enumerate().for_each(|(i, list)| {
                list.clear();
                if frozen[i] {
                    return;
                }
                cells.for_each_near(pos[i], |j| {
                    if j == i {
                        return;
                    }
                    let d = [
                        pos[i][0] - pos[j][0],
                        pos[i][1] - pos[j][1],
                        pos[i][2] - pos[j][2],
                    ];
                    let gap = norm(d) - rad[i] - rad[j];
                    // Moving pairs: what closes the gap is their relative motion, bounded by
                    // the larger of the relative velocity and relative drift, plus a tenth of
                    // their speeds for changes of the flow along the way (see module doc).
                    let thr = if frozen[j] {
                        reach[i]
                    } else {
                        let dv = norm(sub(vel[i], vel[j])).max(norm(sub(drifts[i], drifts[j])));
                        let s = speeds[i] + speeds[j];
                        2.0 * h * (dv + PAIR_FLOW_MARGIN * s) + dt * s + skin * (rad[i] + rad[j])
                    };
                    if gap < thr {
                        list.push(j as u32);
                    }
                });
            });
        }
        // 3. Modes.
        let wall_gap: Vec<f64> = (0..n)
            .into_par_iter()
            .map(|i| {
                if set.is_retained(i) {
                    0.0
                } else {
                    walls.distance_and_normal(set.position[i]).0 - set.radius[i]
                }
            })
            .collect();
        self.mode.clear();
        let (mut moving, mut solo, mut lock) = (0, 0, 0);
        for (i, &gap) in wall_gap.iter().enumerate() {
            let m = if self.frozen[i] {
                Mode::Frozen
            } else if p.scheme == Scheme::FixedStep
                || self.nbrs[i].iter().any(|&j| !self.frozen[j as usize])
            {
                Mode::Lock
            } else if !self.nbrs[i].is_empty() || gap < self.reach[i] {
                Mode::Solo
            } else {
                Mode::Free
            };
            match m {
                Mode::Frozen => {}
                Mode::Free => moving += 1,
                Mode::Solo => {
                    moving += 1;
                    solo += 1
                }
                Mode::Lock => {
                    moving += 1;
                    lock += 1
                }
            }
            self.mode.push(m);
        }
        self.slow.clear();
        self.slow
            .extend((0..n).map(|i| self.frozen[i] || set.arrest[i].is_slow()));
        // 4. Work items.
        let mut lock_items: Vec<Work> = Vec::with_capacity(lock);
        let mut other_items: Vec<Work> = Vec::with_capacity(moving - lock);
        for i in 0..n {
            if self.mode[i] == Mode::Frozen {
                continue;
            }
            let w = Work {
                i,
                x: set.position[i],
                v: set.velocity[i],
                om: set.omega[i],
                u: u0[i],
                u_at: set.position[i],
                springs: std::mem::take(&mut set.springs[i]),
                arrest: set.arrest[i],
                x0: set.position[i],
                reach: self.reach[i],
                wall_free: wall_gap[i] > 2.0 * self.reach[i],
                ..Default::default()
            };
            if self.mode[i] == Mode::Lock {
                lock_items.push(w);
            } else {
                other_items.push(w);
            }
        }
        let env = Env {
            p,
            law: &self.law,
            walls,
            fluid,
            dt,
        };
        // 5. Lock groups: each connected group of candidates is sub-cycled in lock step with
        // its own steps; a group may cut H short, and groups that ran further are rerun.
        let mut h_eff = h;
        if !lock_items.is_empty() {
            let comp = lock_components(&lock_items, &self.nbrs, &self.frozen);
            let mut keyed: Vec<(u32, Work)> = comp.into_iter().zip(lock_items).collect();
            keyed.sort_by_key(|(c, _)| *c);
            let mut ranges: Vec<std::ops::Range<usize>> = Vec::new();
            for (k, (c, _)) in keyed.iter().enumerate() {
                match ranges.last_mut() {
                    Some(r) if keyed[r.start].0 == *c => r.end = k + 1,
                    _ => ranges.push(k..k + 1),
                }
            }
            lock_items = keyed.into_iter().map(|(_, w)| w).collect();
            let initial = lock_items.clone();
            let mut ran = vec![f64::INFINITY; ranges.len()];
            let fixed = p.scheme == Scheme::FixedStep;
            loop {
                let mut again = false;
                for (c, r) in ranges.iter().enumerate() {
                    if ran[c] <= h_eff * (1.0 + 1e-12) {
                        continue;
                    }
                    if ran[c].is_finite() {
                        // ran past a cut made by a later group: start it over
                        for (w, w0) in lock_items[r.clone()].iter_mut().zip(&initial[r.clone()]) {
                            *w = w0.clone();
                            set.position[w.i] = w0.x;
                            set.velocity[w.i] = w0.v;
                            set.omega[w.i] = w0.om;
                            self.frozen[w.i] = false;
                            self.slow[w.i] = w0.arrest.is_slow();
                        }
                    }
                    let group = LockGroup {
                        env: &env,
                        nbrs: &self.nbrs,
                        fixed,
                    };
                    ran[c] = group.sub_cycle(
                        set,
                        &mut self.frozen,
                        &mut self.slow,
                        &mut lock_items[r.clone()],
                        h_eff,
                        st,
                    );
                    if ran[c] < h_eff * (1.0 - 1e-12) {
                        h_eff = ran[c];
                        again = true;
                    }
                }
                if !again {
                    break;
                }
            }
        }
        // 6. Free and solo particles over h_eff.
        {
            let b = Bodies::of(set, &self.frozen, &self.slow);
            let nbrs = &self.nbrs;
            let mode = &self.mode;
            other_items.par_iter_mut().with_min_len(8).for_each(|w| {
                let a = b.radius[w.i];
                if mode[w.i] == Mode::Free {
                    integrate::free_step(&env, w, a, h_eff);
                } else {
                    integrate::solo_steps(&env, &b, w, &nbrs[w.i], h_eff);
                }
            });
        }
        // 7. Write back, captures, exits.
        let t0 = set.time;
        for w in lock_items.into_iter().chain(other_items) {
            let i = w.i;
            set.position[i] = w.x;
            set.velocity[i] = w.v;
            set.omega[i] = w.om;
            set.springs[i] = w.springs;
            set.arrest[i] = w.arrest;
            st.particle_steps += w.steps;
            st.contact_particle_steps += w.contact_steps;
            st.touching_particle_steps += w.touching_steps;
            st.glide_particle_steps += w.glide_steps;
            st.max_overlap_ratio = st.max_overlap_ratio.max(w.max_overlap);
            if w.violated && self.mode[i] != Mode::Lock {
                st.reach_violations += 1;
            }
            if let Some((mechanism, tl)) = w.retained {
                let time = t0 + tl.min(h_eff);
                set.state[i] = ParticleState::Retained { mechanism, time };
                set.capture_fluid[i] = capture::approach_flow(fluid, w.x, set.radius[i]);
                set.velocity[i] = [0.0; 3];
                set.omega[i] = [0.0; 3];
                events.push(ParticleEvent {
                    id: set.id[i],
                    kind: EventKind::Retained(mechanism),
                    time,
                    position: w.x,
                    diameter: 2.0 * set.radius[i],
                });
            }
        }
        set.time = t0 + h_eff;
        set.remove_outside(walls.extent(), self.outlet_axis, events);
        (h_eff, dt, moving, solo, lock)
    }
}

/// Connected groups of lock particles: two are in one group when either is a candidate of the
/// other (frozen partners do not join groups). Group ids per item, numbered in order of first
/// appearance.
fn lock_components(items: &[Work], nbrs: &[Vec<u32>], frozen: &[bool]) -> Vec<u32> {
    let mut slot = std::collections::HashMap::with_capacity(items.len());
    for (k, w) in items.iter().enumerate() {
        slot.insert(w.i as u32, k);
    }
    let mut parent: Vec<usize> = (0..items.len()).collect();
    for (k, w) in items.iter().enumerate() {
        for &j in &nbrs[w.i] {
            if frozen[j as usize] {
                continue;
            }
            if let Some(&l) = slot.get(&j) {
                join(&mut parent, k, l);
            }
        }
    }
    let mut ids = vec![u32::MAX; items.len()];
    let mut next = 0u32;
    let mut out = Vec::with_capacity(items.len());
    for k in 0..items.len() {
        let r = root(&mut parent, k);
        if ids[r] == u32::MAX {
            ids[r] = next;
            next += 1;
        }
        out.push(ids[r]);
    }
    out
}

/// One lock group's sub-cycling: velocity Verlet with drag-exact kicks, every member with the
/// same step, the smallest of the members' `stepsize::lock_step` (δt for `Scheme::FixedStep`).
struct LockGroup<'e, 'a> {
    env: &'e Env<'a>,
    nbrs: &'e [Vec<u32>],
    fixed: bool,
}

impl LockGroup<'_, '_> {
    /// Advances `items` by `h`; returns the time actually advanced (shorter when a member
    /// outran its reach: the group stops at the end of that sub-step).
    fn sub_cycle(
        &self,
        set: &mut ParticleSet,
        frozen: &mut [bool],
        slow: &mut [bool],
        items: &mut [Work],
        h: f64,
        st: &mut StepStats,
    ) -> f64 {
        let env = self.env;
        let nbrs = self.nbrs;
        // only particles that some moving particle may touch need sharing every sub-step
        let shared: Vec<bool> = items
            .iter()
            .map(|w| nbrs[w.i].iter().any(|&j| !frozen[j as usize]))
            .collect();
        let mut t = 0.0;
        let mut clusters: Vec<cluster_glide::ClusterPlan> = Vec::new();
        let slot: std::collections::HashMap<usize, usize> =
            items.iter().enumerate().map(|(k, w)| (w.i, k)).collect();
        let mut next_refresh = h / 8.0;
        let mut first = true;
        while t < h * (1.0 - 1e-12) {
            let step = {
                let b = Bodies::of(set, frozen, slow);
                if self.fixed {
                    env.dt
                } else {
                    // clusters of members touching each other or resting particles, and
                    // members alone on the wall, may glide (cluster_glide.rs, rolling.rs):
                    // their step is set by the path and their gaps; the others by
                    // `stepsize::lock_step`. Clusters are planned only when the rest of the
                    // group leaves room for a step worth gliding.
                    let mut step = f64::INFINITY;
                    clusters.clear();
                    let touching = touching_clusters(items, nbrs, &b, &slot);
                    for w in items.iter_mut() {
                        w.gliding = false;
                        w.in_cluster = false;
                    }
                    for members in &touching {
                        for &m in members {
                            items[m].in_cluster = true;
                        }
                    }
                    for w in items
                        .iter_mut()
                        .filter(|w| w.retained.is_none() && !w.in_cluster)
                    {
                        let (phi, nw) = env.walls.distance_and_normal(w.x);
                        let glide = rolling::glide_plan(env, &b, w, &nbrs[w.i], phi, nw, h - t);
                        w.gliding = glide.is_some();
                        step = step.min(glide.unwrap_or_else(|| {
                            stepsize::lock_step(env, &b, w, &nbrs[w.i], (phi, nw))
                        }));
                    }
                    for members in touching {
                        let due = members.iter().all(|&m| items[m].next_cluster_try <= t);
                        let plan = if due && step >= CLUSTER_MIN_STEPS * env.dt {
                            let lists: Vec<&[u32]> = members
                                .iter()
                                .map(|&m| nbrs[items[m].i].as_slice())
                                .collect();
                            cluster_glide::plan(env, &b, items, &members, &lists, h - t)
                        } else {
                            None
                        };
                        match plan {
                            Some(plan) => {
                                for &m in &plan.members {
                                    items[m].gliding = true;
                                }
                                step = step.min(plan.h);
                                clusters.push(plan);
                            }
                            None => {
                                for &m in &members {
                                    let w = &mut items[m];
                                    w.in_cluster = false;
                                    if due {
                                        w.next_cluster_try =
                                            t + cluster_glide::RETRY_STEPS * env.dt;
                                    }
                                    let wall = env.walls.distance_and_normal(w.x);
                                    step =
                                        step.min(stepsize::lock_step(env, &b, w, &nbrs[w.i], wall));
                                }
                            }
                        }
                    }
                    step
                }
            };
            if !step.is_finite() {
                break; // every member retained
            }
            // the last steps share what is left evenly rather than ending on a sliver
            let left = h - t;
            let n_left = (left / step).ceil().max(1.0);
            let hs = left / n_left;
            let refresh = !first && t >= next_refresh;
            if refresh {
                next_refresh += h / 8.0;
            }
            first = false;
            let t_local = t;
            for phase in 0..2 {
                {
                    let b = Bodies::of(set, frozen, slow);
                    let kernel = |w: &mut Work| {
                        if w.retained.is_some() {
                            return;
                        }
                        match (phase, w.gliding) {
                            (0, true) if w.in_cluster => {}
                            (0, false) => {
                                integrate::lock_kick_drift(env, &b, w, &nbrs[w.i], hs, refresh)
                            }
                            (0, true) => integrate::lock_glide(env, &b, w, hs),
                            (_, false) => {
                                integrate::lock_force_kick(env, &b, w, &nbrs[w.i], hs, t_local)
                            }
                            (_, true) => {
                                integrate::lock_glide_finish(env, &b, w, &nbrs[w.i], hs, t_local)
                            }
                        }
                    };
                    if items.len() >= LOCK_PARALLEL_MIN {
                        items.par_iter_mut().with_min_len(16).for_each(kernel);
                    } else {
                        items.iter_mut().for_each(kernel);
                    }
                    if phase == 0 {
                        for plan in &clusters {
                            cluster_glide::advance(env, &b, items, plan, hs);
                        }
                    }
                }
                for (w, &sh) in items.iter().zip(&shared) {
                    if sh {
                        set.position[w.i] = w.x;
                        set.velocity[w.i] = w.v;
                        set.omega[w.i] = w.om;
                    }
                }
            }
            t += hs;
            st.lock_substeps += 1;
            let mut cut = false;
            for w in items.iter() {
                slow[w.i] = w.arrest.is_slow() || w.retained.is_some();
                if w.retained.is_some() {
                    frozen[w.i] = true;
                }
                cut |= w.violated;
            }
            if cut && t < h * (1.0 - 1e-12) {
                return t;
            }
        }
        h
    }
}

/// Item indices of the clusters of a lock group: members (not retained) that touch each other
/// now, joined into connected groups, and members that touch a resting particle; members that
/// touch nothing or only the wall are left out (`rolling.rs` handles the latter).
fn touching_clusters(
    items: &[Work],
    nbrs: &[Vec<u32>],
    b: &Bodies,
    slot: &std::collections::HashMap<usize, usize>,
) -> Vec<Vec<usize>> {
    let mut parent: Vec<usize> = (0..items.len()).collect();
    let mut wanted = vec![false; items.len()];
    for (k, w) in items.iter().enumerate() {
        if w.retained.is_some() {
            continue;
        }
        let a = b.radius[w.i];
        for &j in &nbrs[w.i] {
            let j = j as usize;
            let partner = slot
                .get(&j)
                .copied()
                .filter(|&l| items[l].retained.is_none());
            let xj = match partner {
                Some(l) => items[l].x,
                None => b.pos[j],
            };
            if norm(sub(w.x, xj)) >= a + b.radius[j] {
                continue;
            }
            wanted[k] = true;
            if let Some(l) = partner {
                join(&mut parent, k, l);
            }
        }
    }
    let mut by_root: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for k in 0..items.len() {
        if wanted[k] {
            let r = root(&mut parent, k);
            by_root.entry(r).or_default().push(k);
        }
    }
    by_root.into_values().collect()
}

/// Union–find root of `k`, with path halving.
fn root(parent: &mut [usize], mut k: usize) -> usize {
    while parent[k] != k {
        parent[k] = parent[parent[k]];
        k = parent[k];
    }
    k
}

/// Joins the sets of `k` and `l` under the smaller root (so ids follow first appearance).
fn join(parent: &mut [usize], k: usize, l: usize) {
    let (a, b) = (root(parent, k), root(parent, l));
    if a != b {
        parent[a.max(b)] = a.min(b);
    }
}
