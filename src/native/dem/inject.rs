//! Injection at the inlet face (min face of an axis) with a volume concentration c: the number
//! injected over [t0, t1] is c · Q · (t1 − t0) / V̄ (V̄ mean particle volume), the fractional
//! remainder carried so the long-run count is exact. Positions are weighted by the local inflow
//! flux u·ê over the pore voxels of the inlet layer; velocities are the fluid's plus v_t ĝ.

use super::error::DemError;
use super::integrate::drift;
use super::params::{DemParams, SizeDistribution};
use super::state::{EventKind, ParticleEvent, ParticleSet};
use super::walls::WallField;
use super::FluidVelocity;
use crate::geom::Axis;
use crate::image::voxel::PoreMask;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Placement attempts per particle before it is deferred to the next call.
const TRIES: usize = 24;

/// What an injector changes as it injects: enough, with the flow it was built from, to
/// continue bit-identically after a restart (checkpoints).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InjectorProgress {
    /// Fractional particle count carried to the next call.
    pub carry: f64,
    /// Particles due but not yet placed.
    pub pending: u64,
    /// Position of the ChaCha8 stream (32-bit words consumed since seeding with the seed).
    pub rng_word_pos: u128,
}

/// Particle source on the inlet face.
#[derive(Clone, Debug)]
pub struct Injector {
    pub axis: Axis,
    /// Particle volume concentration c of the injected suspension, dimensionless.
    pub concentration: f64,
    /// Volumetric inflow Q through the inlet face, m³/s.
    pub flux: f64,
    /// Darcy velocity Q / face area, m/s.
    pub darcy_velocity: f64,
    /// Largest inflow speed on the face, m/s.
    pub max_inflow_speed: f64,
    /// Particles due but not yet placed (no room found), carried to the next call.
    pub pending: u64,
    diameters: SizeDistribution,
    mean_volume: f64,
    carry: f64,
    /// Voxel centres of the face (transverse coordinates, m), inflow speed, cumulative weight.
    face: Vec<([f64; 2], f64)>,
    cdf: Vec<f64>,
    voxel: f64,
    params: DemParams,
    rng: ChaCha8Rng,
}

impl Injector {
    /// Samples the fluid at the centres of the inlet layer's pore voxels (index 0 along `axis`).
    pub fn new(
        mask: &PoreMask,
        fluid: &dyn FluidVelocity,
        axis: Axis,
        concentration: f64,
        params: &DemParams,
    ) -> Result<Injector, DemError> {
        if !(0.0..1.0).contains(&concentration) {
            return Err(DemError::InvalidParam {
                name: "concentration",
                value: concentration,
                why: "must be in [0, 1)",
            });
        }
        let d = mask.dims;
        if d.contains(&0) {
            return Err(DemError::EmptyMask { dims: d });
        }
        let h = mask.voxel_size;
        let ax = axis.index();
        let (o1, o2) = ((ax + 1) % 3, (ax + 2) % 3);
        let mut face = Vec::new();
        let mut cdf = Vec::new();
        let (mut q, mut vmax) = (0.0, 0.0f64);
        for b in 0..d[o2] {
            for a in 0..d[o1] {
                let mut ijk = [0usize; 3];
                ijk[o1] = a;
                ijk[o2] = b;
                if !mask.is_pore(ijk[0], ijk[1], ijk[2]) {
                    continue;
                }
                let mut x = [0.0; 3];
                x[o1] = (a as f64 + 0.5) * h;
                x[o2] = (b as f64 + 0.5) * h;
                x[ax] = 0.5 * h;
                let un = fluid.velocity(x)[ax];
                if un <= 0.0 {
                    continue;
                }
                q += un * h * h;
                vmax = vmax.max(un);
                face.push(([x[o1], x[o2]], un));
                cdf.push(q);
            }
        }
        if q <= 0.0 {
            return Err(DemError::NoInflow {
                face: format!("{}-min", axis),
                flux: q,
            });
        }
        let area = (d[o1] * d[o2]) as f64 * h * h;
        Ok(Injector {
            axis,
            concentration,
            flux: q,
            darcy_velocity: q / area,
            max_inflow_speed: vmax,
            pending: 0,
            diameters: params.diameter.clone(),
            mean_volume: params.diameter.mean_volume(),
            carry: 0.0,
            face,
            cdf,
            voxel: h,
            params: params.clone(),
            rng: ChaCha8Rng::seed_from_u64(params.seed),
        })
    }

    /// The state that changes while injecting (see [`InjectorProgress`]).
    pub fn progress(&self) -> InjectorProgress {
        InjectorProgress {
            carry: self.carry,
            pending: self.pending,
            rng_word_pos: self.rng.get_word_pos(),
        }
    }

    /// Continue from `progress` (taken from an injector built the same way).
    pub fn restore_progress(&mut self, progress: InjectorProgress) {
        self.carry = progress.carry;
        self.pending = progress.pending;
        self.rng = ChaCha8Rng::seed_from_u64(self.params.seed);
        self.rng.set_word_pos(progress.rng_word_pos);
    }

    /// Expected number of particles over a duration, c Q Δt / V̄.
    pub fn expected_count(&self, duration: f64) -> f64 {
        self.concentration * self.flux * duration / self.mean_volume
    }

    /// Injects the particles due over [t0, t1], placed where they are at t1: a particle entering
    /// at t ∈ [t0, t1] (uniform) sits at depth a + u_n (t1 − t); rejected (retried, then
    /// deferred) when it would overlap a wall or another particle. Returns the number placed.
    pub fn inject(
        &mut self,
        set: &mut ParticleSet,
        fluid: &dyn FluidVelocity,
        walls: &WallField,
        t0: f64,
        t1: f64,
        events: &mut Vec<ParticleEvent>,
    ) -> u64 {
        let due = self.carry + self.expected_count((t1 - t0).max(0.0));
        let whole = due.floor();
        self.carry = due - whole;
        self.pending += whole as u64;
        if self.pending == 0 {
            return 0;
        }
        let ax = self.axis.index();
        let (o1, o2) = ((ax + 1) % 3, (ax + 2) % 3);
        let (_, dmax) = self.diameters.range();
        let slab = 0.5 * dmax + self.max_inflow_speed * (t1 - t0) + dmax;
        // Nearby particles that could overlap new ones.
        let mut near: Vec<([f64; 3], f64)> = (0..set.len())
            .filter(|&i| set.position[i][ax] < slab + dmax)
            .map(|i| (set.position[i], set.radius[i]))
            .collect();
        let mut placed = 0;
        let todo = self.pending;
        for _ in 0..todo {
            let d = self.diameters.sample(self.rng.gen(), self.rng.gen());
            let a = 0.5 * d;
            let mut ok = None;
            for _ in 0..TRIES {
                let r: f64 = self.rng.gen::<f64>() * self.flux;
                let k = self
                    .cdf
                    .partition_point(|&c| c <= r)
                    .min(self.face.len() - 1);
                let (c, un) = self.face[k];
                let mut x = [0.0; 3];
                x[o1] = c[0] + (self.rng.gen::<f64>() - 0.5) * self.voxel;
                x[o2] = c[1] + (self.rng.gen::<f64>() - 0.5) * self.voxel;
                let age = self.rng.gen::<f64>() * (t1 - t0);
                x[ax] = a * (1.0 + 1e-6) + un * age;
                if walls.distance_and_normal(x).0 < a {
                    continue;
                }
                let clash = near.iter().any(|(y, b)| {
                    let dd = [x[0] - y[0], x[1] - y[1], x[2] - y[2]];
                    dd[0] * dd[0] + dd[1] * dd[1] + dd[2] * dd[2] < (a + b) * (a + b)
                });
                if !clash {
                    ok = Some(x);
                    break;
                }
            }
            let Some(x) = ok else { continue };
            let v = drift(&self.params, a, fluid.velocity(x), 1.0);
            let t_save = set.time;
            set.time = t1;
            let id = set.push(x, v, a);
            set.time = t_save;
            near.push((x, a));
            events.push(ParticleEvent {
                id,
                kind: EventKind::Injected,
                time: t1,
                position: x,
                diameter: d,
            });
            placed += 1;
        }
        self.pending -= placed;
        placed
    }
}
