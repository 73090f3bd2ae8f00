//! Particle state as a structure of arrays, capture mechanisms and the event record.

use serde::{Deserialize, Serialize};

/// How a retained particle is held (definitions in `capture.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Mechanism {
    /// Held at a constriction narrower than itself: wall contacts with opposed normals.
    Straining,
    /// Held through contacts with other slow or retained particles, as a member of an arch.
    Bridging,
    /// Resting on one grain surface (or on deposits) with no opposed pair of contacts.
    Deposition,
}

/// Dynamic state of one particle. Particles that leave the box are removed from the set
/// (and counted in `ParticleSet::exited`), so there is no `Exited` state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum ParticleState {
    Free,
    /// Retained at `time` (s) by `mechanism`; frozen (no integration), still an obstacle.
    Retained {
        mechanism: Mechanism,
        time: f64,
    },
}

/// What happened to a particle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum EventKind {
    Injected,
    Exited,
    Retained(Mechanism),
    Released,
}

/// One entry of the event record.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParticleEvent {
    pub id: u64,
    pub kind: EventKind,
    /// s
    pub time: f64,
    /// m
    pub position: [f64; 3],
    /// m
    pub diameter: f64,
}

/// Tangential spring of one contact (Mindlin / Cundall–Strack history), m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spring {
    /// Partner particle id, or [`WALL`] for the pore surface.
    pub partner: u64,
    /// Accumulated tangential displacement, m.
    pub xi: [f64; 3],
}

/// Partner id of a wall contact.
pub const WALL: u64 = u64::MAX;

/// All particles in the domain (free and retained), one array per quantity.
#[derive(Clone, Debug, Default)]
pub struct ParticleSet {
    /// Unique id, assigned in injection order.
    pub id: Vec<u64>,
    /// Centre, m.
    pub position: Vec<[f64; 3]>,
    /// m/s
    pub velocity: Vec<[f64; 3]>,
    /// Angular velocity, rad/s.
    pub omega: Vec<[f64; 3]>,
    /// m
    pub radius: Vec<f64>,
    pub state: Vec<ParticleState>,
    /// s
    pub injected_at: Vec<f64>,
    /// Time spent slow and in contact so far, s (capture criterion).
    pub arrest: Vec<super::capture::Arrest>,
    /// Approach flow when retained (mean fluid velocity on a shell of radius 2a), m/s, for
    /// `release_check`.
    pub capture_fluid: Vec<[f64; 3]>,
    /// Tangential springs of current contacts.
    pub springs: Vec<Vec<Spring>>,
    /// Current simulated time, s.
    pub time: f64,
    /// Next id to hand out.
    pub next_id: u64,
    /// Particles injected so far.
    pub injected: u64,
    /// Particles that left the box so far (effluent and any other face).
    pub exited: u64,
    /// Of `exited`, those that left through a face other than the outlet (max face of the
    /// injector axis when known; with no injector every face counts as outlet).
    pub exited_other: u64,
}

impl ParticleSet {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn len(&self) -> usize {
        self.id.len()
    }

    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Adds a free particle, returns its id.
    pub fn push(&mut self, position: [f64; 3], velocity: [f64; 3], radius: f64) -> u64 {
        let id = self.next_id;
        self.next_id += 1;
        self.injected += 1;
        self.id.push(id);
        self.position.push(position);
        self.velocity.push(velocity);
        self.omega.push([0.0; 3]);
        self.radius.push(radius);
        self.state.push(ParticleState::Free);
        self.injected_at.push(self.time);
        self.arrest.push(super::capture::Arrest::STOPPED);
        self.capture_fluid.push([0.0; 3]);
        self.springs.push(Vec::new());
        id
    }

    /// Removes particle `i` (swap-remove: the last particle takes index `i`).
    pub fn remove(&mut self, i: usize) {
        self.id.swap_remove(i);
        self.position.swap_remove(i);
        self.velocity.swap_remove(i);
        self.omega.swap_remove(i);
        self.radius.swap_remove(i);
        self.state.swap_remove(i);
        self.injected_at.swap_remove(i);
        self.arrest.swap_remove(i);
        self.capture_fluid.swap_remove(i);
        self.springs.swap_remove(i);
    }

    /// Removes the particles whose centre left the box [0, `extent`] (m), recording an `Exited`
    /// event at the current time for each; those leaving through another face than the max face
    /// of `outlet_axis` also count in `exited_other` (with `None` every face is an outlet).
    /// Returns the ids removed. Shared by the native DEM and the LIGGGHTS path.
    pub fn remove_outside(
        &mut self,
        extent: [f64; 3],
        outlet_axis: Option<usize>,
        events: &mut Vec<ParticleEvent>,
    ) -> Vec<u64> {
        let mut gone = Vec::new();
        let mut i = 0;
        while i < self.len() {
            let x = self.position[i];
            let Some(k) = (0..3).find(|&k| x[k] < 0.0 || x[k] > extent[k]) else {
                i += 1;
                continue;
            };
            if outlet_axis.is_some_and(|ax| !(ax == k && x[k] > extent[k])) {
                self.exited_other += 1;
            }
            events.push(ParticleEvent {
                id: self.id[i],
                kind: EventKind::Exited,
                time: self.time,
                position: x,
                diameter: 2.0 * self.radius[i],
            });
            gone.push(self.id[i]);
            self.exited += 1;
            self.remove(i);
        }
        gone
    }

    pub fn is_retained(&self, i: usize) -> bool {
        matches!(self.state[i], ParticleState::Retained { .. })
    }

    /// Number of retained particles.
    /// Centres (m) and radii (m) of the retained particles.
    pub fn retained_spheres(&self) -> Vec<([f64; 3], f64)> {
        (0..self.len())
            .filter(|&i| self.is_retained(i))
            .map(|i| (self.position[i], self.radius[i]))
            .collect()
    }

    pub fn retained(&self) -> u64 {
        self.state
            .iter()
            .filter(|s| matches!(s, ParticleState::Retained { .. }))
            .count() as u64
    }

    /// Number of free particles (in flight).
    pub fn in_flight(&self) -> u64 {
        self.len() as u64 - self.retained()
    }

    /// `injected == exited + retained + in flight`.
    pub fn mass_balance_holds(&self) -> bool {
        self.injected == self.exited + self.len() as u64
    }

    /// Translational + rotational kinetic energy of all particles, J (sequential sum).
    pub fn kinetic_energy(&self, density: f64) -> f64 {
        let mut e = 0.0;
        for i in 0..self.len() {
            let a = self.radius[i];
            let m = density * 4.0 / 3.0 * std::f64::consts::PI * a * a * a;
            let v = self.velocity[i];
            let w = self.omega[i];
            e += 0.5 * m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
                + 0.5 * 0.4 * m * a * a * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
        }
        e
    }

    /// Largest translational speed of one particle, m/s (0 without particles).
    pub fn max_speed(&self) -> f64 {
        self.velocity
            .iter()
            .map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt())
            .fold(0.0, f64::max)
    }

    /// FNV-1a hash of ids, positions, velocities, radii and states (bit patterns): pins determinism.
    pub fn state_hash(&self) -> u64 {
        let mut h: u64 = 0xcbf29ce484222325;
        let mut eat = |x: u64| {
            for b in x.to_le_bytes() {
                h ^= b as u64;
                h = h.wrapping_mul(0x100000001b3);
            }
        };
        for i in 0..self.len() {
            eat(self.id[i]);
            for k in 0..3 {
                eat(self.position[i][k].to_bits());
                eat(self.velocity[i][k].to_bits());
                eat(self.omega[i][k].to_bits());
            }
            eat(self.radius[i].to_bits());
            eat(match self.state[i] {
                ParticleState::Free => 0,
                ParticleState::Retained { mechanism, time } => {
                    1 + mechanism as u64 * 7 + time.to_bits().rotate_left(3)
                }
            });
        }
        eat(self.injected);
        eat(self.exited);
        h
    }
}
