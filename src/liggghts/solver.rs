//! LIGGGHTS behind the coupling loop's `ParticleSolver` trait.
//!
//! poretrap keeps a mirror of LIGGGHTS' atoms in the native `ParticleSet`, so injection
//! (`Injector`), exits (`ParticleSet::remove_outside`), capture (`capture::assess`), release
//! (`Dem::release_check`), the mass balance and the event record are the native code, unchanged.
//! LIGGGHTS integrates contacts (Hertz–Mindlin with the STL pore walls), gravity and drag.
//!
//! One coupling interval is advanced in exchanges. Before each, poretrap sets per particle the
//! Stokes drag coefficient Ksl = 3πμd and the fluid velocity uf (sampled from the loop's flow at
//! the particle's predicted midpoint x + v h/2), LIGGGHTS runs N steps applying
//! F = Ksl (uf − v) at every step (`couple/cfd/force/implicit`), then poretrap reads x, v, ω
//! back, deletes particles that left, runs the capture test, freezes the retained and creates the
//! particles its injector placed. An exchange is at most as long as the native macro step's rule
//! allows (the fastest particle moves `macro_cfl` · min(voxel, smallest radius)) and a quarter
//! of the shortest hold time of the capture test (`hold_diameters` · d / U), so uf stays local
//! and the arrest clock is sampled at least four times before a capture.
//!
//! Contact in the capture test: a particle touches when its surface is within `probe_tol` · a
//! of the wall (signed distance φ of the pore walls) or of another particle (LIGGGHTS' own
//! overlaps are ~1e-4 a under drag-sized forces, and the STL and φ agree on flat faces).

use super::client::{Worker, WorkerError};
use super::deck::{write_deck, Deck, DeckError, DeckSpec, WallMesh};
use super::journal::{write_atomic, Journal, FINAL_STATE};
use super::stl::WallReport;
use super::wire::{Request, State};
use crate::coupling::{Balance, ParticleSolver, SolvedFlow};
use crate::geom::Axis;
use crate::image::voxel::PoreMask;
use crate::native::dem::{
    approach_flow, assess, drag_coefficient, CaptureProbe, CellList, Dem, DemParams, EventKind,
    FluidVelocity, Injector, ParticleEvent, ParticleSet, ParticleState, WallField,
};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

/// Where and how LIGGGHTS runs.
#[derive(Clone, Debug)]
pub struct LiggghtsSetup {
    /// Run name (deck comments).
    pub name: String,
    /// The poretrap executable that serves `liggghts-worker`.
    pub worker_exe: PathBuf,
    /// The case folder (deck, walls, logs, journal); kept after the run.
    pub case_dir: PathBuf,
    /// Box faces that are walls, per axis.
    pub closed: [bool; 3],
    /// Solid voxels are walls (false: a box of fluid).
    pub grain_walls: bool,
    /// Which wall mesh LIGGGHTS gets.
    pub wall_mesh: WallMesh,
    /// Library file to load instead of libliggghts.so.3 (`PORETRAP_LIBLIGGGHTS` for the worker).
    pub library: Option<PathBuf>,
    /// Wall-clock limit of every request to LIGGGHTS (`None`: 10 × its estimate, at least
    /// 10 min; `client`).
    pub step_time_limit: Option<std::time::Duration>,
}

#[derive(Debug, thiserror::Error)]
pub enum LiggghtsError {
    #[error("writing the LIGGGHTS case: {0}")]
    Deck(#[from] DeckError),
    #[error(transparent)]
    Worker(#[from] WorkerError),
    #[error("LIGGGHTS particles: {0}")]
    Dem(#[from] crate::native::dem::DemError),
    #[error("LIGGGHTS and poretrap disagree on the particles after an exchange: {0}")]
    OutOfStep(String),
    #[error("LIGGGHTS particles: non-finite particle state at t = {0:e} s")]
    NonFinite(f64),
    #[error("writing the LIGGGHTS journal {path}: {source}")]
    Journal {
        path: String,
        source: std::io::Error,
    },
}

/// What the exchanges cost.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct ExchangeStats {
    pub exchanges: u64,
    pub dem_steps: u64,
    /// Σ over exchanges of particles × steps.
    pub particle_steps: u64,
    /// Σ over exchanges of the particles exchanged.
    pub particles_exchanged: u64,
    /// Inside LIGGGHTS' `run`, s.
    pub run_seconds: f64,
    /// Whole `advance` calls, s.
    pub total_seconds: f64,
    /// The wall mesh LIGGGHTS was given and its deviation from the native wall.
    pub walls: Option<WallReport>,
}

impl ExchangeStats {
    /// Everything but LIGGGHTS' own stepping (pipes, lookups, capture test, injection), s.
    pub fn overhead_seconds(&self) -> f64 {
        (self.total_seconds - self.run_seconds).max(0.0)
    }
    /// Overhead per exchange per 1000 particles exchanged, ms.
    pub fn overhead_ms_per_1000(&self) -> f64 {
        if self.particles_exchanged == 0 {
            return 0.0;
        }
        let per_exchange = self.overhead_seconds() / self.exchanges as f64;
        let particles = self.particles_exchanged as f64 / self.exchanges as f64;
        1e3 * per_exchange * 1000.0 / particles.max(1.0)
    }
}

/// The LIGGGHTS particle solver.
pub struct LiggghtsParticles {
    params: DemParams,
    dem: Dem,
    set: ParticleSet,
    injector: Option<Injector>,
    outlet_axis: Option<usize>,
    worker: Worker,
    pub deck: Deck,
    tag_of: HashMap<u64, i32>,
    id_of: HashMap<i32, u64>,
    steps_done: u64,
    setup_needed: bool,
    cells: CellList,
    /// Commands of the current coupling interval, for the by-hand rerun (see [`Journal`]).
    journal: Journal,
    pub stats: ExchangeStats,
}

fn e(x: f64) -> String {
    format!("{x:e}")
}

impl LiggghtsParticles {
    /// Writes the case for `mask` and starts LIGGGHTS. `injection`: the axis whose min face is
    /// the inlet and the concentration (None: particles only from [`Self::add_particle`]).
    pub fn new(
        params: DemParams,
        mask: &PoreMask,
        flow: &dyn SolvedFlow,
        injection: Option<(Axis, f64)>,
        setup: &LiggghtsSetup,
    ) -> Result<Self, LiggghtsError> {
        let dem = Dem::new(params.clone())?;
        let injector = match injection {
            Some((axis, c)) => Some(Injector::new(mask, flow, axis, c, &params)?),
            None => None,
        };
        let max_fluid_speed = injector.as_ref().map(|j| j.max_inflow_speed).unwrap_or(0.0);
        let spec = DeckSpec {
            name: setup.name.clone(),
            params: params.clone(),
            closed: setup.closed,
            grain_walls: setup.grain_walls,
            wall_mesh: setup.wall_mesh,
            max_fluid_speed,
            thermo_every: 0,
            dump_every: 1000,
        };
        let deck = write_deck(&setup.case_dir, mask, &spec)?;
        let walls = deck.walls.clone();
        let mut worker = Worker::start(
            &setup.worker_exe,
            &setup.case_dir,
            "screen.liggghts",
            "log.liggghts",
            setup.library.as_deref(),
            setup.step_time_limit,
        )?;
        worker.ok(&Request::File {
            path: "in.liggghts".into(),
        })?;
        Ok(LiggghtsParticles {
            outlet_axis: injection.map(|(a, _)| a.index()),
            params,
            dem,
            set: ParticleSet::new(),
            injector,
            worker,
            deck,
            tag_of: HashMap::new(),
            id_of: HashMap::new(),
            steps_done: 0,
            setup_needed: true,
            cells: CellList::default(),
            journal: Journal::new(setup.case_dir.clone()),
            stats: ExchangeStats {
                walls,
                ..ExchangeStats::default()
            },
        })
    }

    /// The mirrored particles (positions and velocities as of the last exchange).
    pub fn set(&self) -> &ParticleSet {
        &self.set
    }

    /// DEM time step, s.
    pub fn dt(&self) -> f64 {
        self.deck.dt
    }

    /// Sends one LIGGGHTS input line (journalled).
    pub fn command(&mut self, line: &str) -> Result<(), LiggghtsError> {
        self.send(line)
    }

    fn send(&mut self, line: &str) -> Result<(), LiggghtsError> {
        self.journal.line(line);
        self.worker.command(line)?;
        Ok(())
    }

    fn next_tag(&self) -> i32 {
        self.id_of.keys().copied().max().unwrap_or(0) + 1
    }

    /// Creates the atom for mirror particle `i` (LIGGGHTS gives it max tag + 1).
    fn create(&mut self, i: usize) -> Result<(), LiggghtsError> {
        let tag = self.next_tag();
        let x = self.set.position[i];
        let v = self.set.velocity[i];
        let d = 2.0 * self.set.radius[i];
        self.send(&format!(
            "create_atoms 1 single {} {} {} units box",
            e(x[0]),
            e(x[1]),
            e(x[2])
        ))?;
        self.send(&format!(
            "set atom {tag} diameter {} density {} vx {} vy {} vz {}",
            e(d),
            self.params.density,
            e(v[0]),
            e(v[1]),
            e(v[2])
        ))?;
        let id = self.set.id[i];
        self.tag_of.insert(id, tag);
        self.id_of.insert(tag, id);
        self.setup_needed = true;
        Ok(())
    }

    /// Adds one free particle (centre m, velocity m/s, diameter m) at the current time.
    pub fn add_particle(&mut self, x: [f64; 3], v: [f64; 3], d: f64) -> Result<u64, LiggghtsError> {
        let id = self.set.push(x, v, 0.5 * d);
        self.create(self.set.len() - 1)?;
        Ok(id)
    }

    fn delete(&mut self, ids: &[u64]) -> Result<(), LiggghtsError> {
        if ids.is_empty() {
            return Ok(());
        }
        let mut line = String::from("group gone id");
        for id in ids {
            let tag = self
                .tag_of
                .remove(id)
                .expect("every mirrored particle has a tag");
            self.id_of.remove(&tag);
            let _ = write!(line, " {tag}");
        }
        self.send(&line)?;
        self.send("delete_atoms group gone compress no")?;
        self.setup_needed = true;
        Ok(())
    }

    fn freeze(&mut self, ids: &[u64]) -> Result<(), LiggghtsError> {
        if ids.is_empty() {
            return Ok(());
        }
        let tags: Vec<i32> = ids.iter().map(|id| self.tag_of[id]).collect();
        let mut line = String::from("group frozen id");
        for t in &tags {
            let _ = write!(line, " {t}");
        }
        self.send(&line)?;
        let n = tags.len();
        self.journal.line("velocity frozen set 0 0 0");
        self.worker.ok(&Request::SetVelocity {
            tags,
            v: vec![0.0; 3 * n],
            omega: vec![0.0; 3 * n],
        })?;
        Ok(())
    }

    /// Reads LIGGGHTS' state into the mirror; every mirrored particle must be there, no other.
    fn absorb(&mut self, st: &State) -> Result<(), LiggghtsError> {
        if st.tags.len() != self.set.len() {
            return Err(LiggghtsError::OutOfStep(format!(
                "LIGGGHTS has {} atoms, poretrap {} particles",
                st.tags.len(),
                self.set.len()
            )));
        }
        let index: HashMap<u64, usize> = self
            .set
            .id
            .iter()
            .enumerate()
            .map(|(i, &id)| (id, i))
            .collect();
        for (k, tag) in st.tags.iter().enumerate() {
            let Some(i) = self.id_of.get(tag).and_then(|id| index.get(id)).copied() else {
                return Err(LiggghtsError::OutOfStep(format!(
                    "LIGGGHTS atom {tag} is not one of poretrap's particles"
                )));
            };
            if self.set.is_retained(i) {
                continue;
            }
            self.set.position[i] = [st.x[3 * k], st.x[3 * k + 1], st.x[3 * k + 2]];
            self.set.velocity[i] = [st.v[3 * k], st.v[3 * k + 1], st.v[3 * k + 2]];
            self.set.omega[i] = [st.omega[3 * k], st.omega[3 * k + 1], st.omega[3 * k + 2]];
        }
        Ok(())
    }

    /// Steps of the next exchange: the native macro-step rule and a quarter hold time.
    fn exchange_steps(&self, u: &[[f64; 3]], remaining: u64, voxel: f64) -> u64 {
        let p = &self.params;
        let norm = |a: [f64; 3]| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        let (dmin, _) = p.diameter.range();
        let mut smax = self
            .injector
            .as_ref()
            .map(|j| j.max_inflow_speed)
            .unwrap_or(0.0);
        for i in 0..self.set.len() {
            if self.set.is_retained(i) {
                continue;
            }
            let d = 2.0 * self.set.radius[i];
            let vt = crate::native::dem::settling_velocity(
                p.density,
                p.fluid_density,
                p.gravity,
                d,
                p.fluid_viscosity,
            );
            let w = [u[i][0] + vt[0], u[i][1] + vt[1], u[i][2] + vt[2]];
            smax = smax.max(norm(self.set.velocity[i])).max(norm(w));
        }
        let mut h = p.max_macro_step;
        if smax > 0.0 {
            h = h
                .min(p.macro_cfl * voxel.min(0.5 * dmin) / smax)
                .min(0.25 * p.capture.hold_diameters * dmin / smax.max(p.capture.speed_floor));
        }
        ((h / self.deck.dt).floor() as u64).clamp(1, remaining.max(1))
    }

    /// Capture test on every free particle after an exchange of `h` s; returns the newly
    /// retained ids.
    fn captures(
        &mut self,
        flow: &dyn FluidVelocity,
        walls: &WallField,
        h: f64,
        events: &mut Vec<ParticleEvent>,
    ) -> Vec<u64> {
        let p = &self.params;
        let n = self.set.len();
        let tol = p.capture.probe_tol;
        let amax = self.set.radius.iter().copied().fold(0.0, f64::max);
        self.cells
            .rebuild(&self.set.position, 2.0 * amax * (1.0 + tol));
        let slow: Vec<bool> = (0..n)
            .map(|i| self.set.is_retained(i) || self.set.arrest[i].is_slow())
            .collect();
        let mut caught = Vec::new();
        for i in 0..n {
            if self.set.is_retained(i) {
                continue;
            }
            let x = self.set.position[i];
            let a = self.set.radius[i];
            let mut touching = walls.distance_and_normal(x).0 - a < tol * a;
            let mut partners = Vec::new();
            let set = &self.set;
            self.cells.for_each_near(x, |j| {
                if j == i {
                    return;
                }
                let y = set.position[j];
                let d = [x[0] - y[0], x[1] - y[1], x[2] - y[2]];
                let gap = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() - a - set.radius[j];
                if gap < tol * a {
                    touching = true;
                    if slow[j] {
                        partners.push((y, set.radius[j]));
                    }
                }
            });
            let u = flow.velocity(x);
            let probe = CaptureProbe {
                x,
                v: self.set.velocity[i],
                u,
                a,
                touching,
                h,
            };
            let found = assess(
                p,
                walls,
                &probe,
                &mut self.set.arrest[i],
                partners.into_iter(),
            );
            if let Some(mechanism) = found {
                let time = self.set.time;
                self.set.state[i] = ParticleState::Retained { mechanism, time };
                self.set.capture_fluid[i] = approach_flow(flow, x, a);
                self.set.velocity[i] = [0.0; 3];
                self.set.omega[i] = [0.0; 3];
                events.push(ParticleEvent {
                    id: self.set.id[i],
                    kind: EventKind::Retained(mechanism),
                    time,
                    position: x,
                    diameter: 2.0 * a,
                });
                caught.push(self.set.id[i]);
            }
        }
        caught
    }

    /// One exchange of `steps` DEM steps.
    fn exchange(
        &mut self,
        flow: &dyn SolvedFlow,
        walls: &WallField,
        steps: u64,
        u: &[[f64; 3]],
        events: &mut Vec<ParticleEvent>,
    ) -> Result<(), LiggghtsError> {
        let dt = self.deck.dt;
        let h = steps as f64 * dt;
        let n = self.set.len();
        let mut tags = Vec::with_capacity(n);
        let mut ksl = Vec::with_capacity(n);
        let mut uf = Vec::with_capacity(3 * n);
        for i in 0..n {
            tags.push(self.tag_of[&self.set.id[i]]);
            if self.set.is_retained(i) {
                ksl.push(0.0);
                uf.extend_from_slice(&[0.0; 3]);
                continue;
            }
            let x = self.set.position[i];
            let v = self.set.velocity[i];
            let mid = [
                x[0] + 0.5 * h * v[0],
                x[1] + 0.5 * h * v[1],
                x[2] + 0.5 * h * v[2],
            ];
            let um = if v == [0.0; 3] {
                u[i]
            } else {
                flow.velocity(mid)
            };
            ksl.push(drag_coefficient(
                2.0 * self.set.radius[i],
                self.params.fluid_viscosity,
            ));
            uf.extend_from_slice(&um);
        }
        self.journal
            .exchange(self.setup_needed, steps, &tags, &ksl, &uf);
        let st = self.worker.state(&Request::Exchange {
            steps,
            setup: self.setup_needed,
            tags,
            ksl,
            uf,
        })?;
        self.setup_needed = false;
        self.stats.exchanges += 1;
        self.stats.dem_steps += steps;
        self.stats.particle_steps += steps * n as u64;
        self.stats.particles_exchanged += n as u64;
        self.stats.run_seconds += st.run_seconds;
        self.steps_done += steps;
        self.set.time = self.steps_done as f64 * dt;
        self.absorb(&st)?;
        if self
            .set
            .position
            .iter()
            .chain(&self.set.velocity)
            .any(|v| !v.iter().all(|c| c.is_finite()))
        {
            return Err(LiggghtsError::NonFinite(self.set.time));
        }
        let gone = self
            .set
            .remove_outside(walls.extent(), self.outlet_axis, events);
        self.delete(&gone)?;
        let caught = self.captures(flow, walls, h, events);
        self.freeze(&caught)?;
        if let Some(mut inj) = self.injector.take() {
            let before = self.set.len();
            let t1 = self.set.time;
            inj.inject(&mut self.set, flow, walls, t1 - h, t1, events);
            self.injector = Some(inj);
            for i in before..self.set.len() {
                self.create(i)?;
            }
        }
        Ok(())
    }

    /// poretrap's view of the particles now, one line per atom by id, for the by-hand rerun to be
    /// compared with (`final.poretrap` against its `dump/final.liggghts`).
    fn write_final_state(&self) -> Result<(), LiggghtsError> {
        let mut rows: Vec<(i32, usize)> = (0..self.set.len())
            .map(|i| (self.tag_of[&self.set.id[i]], i))
            .collect();
        rows.sort_unstable();
        let mut text = format!(
            "# poretrap's particles at t = {:e} s (step {}): id x y z vx vy vz (SI)\n",
            self.set.time, self.steps_done
        );
        for (tag, i) in rows {
            let (x, v) = (self.set.position[i], self.set.velocity[i]);
            let _ = writeln!(
                text,
                "{tag} {:e} {:e} {:e} {:e} {:e} {:e}",
                x[0], x[1], x[2], v[0], v[1], v[2]
            );
        }
        write_atomic(&self.deck.dir.join(FINAL_STATE), &text)
    }

    /// Advances `duration` s (rounded to whole DEM steps, the clock kept in steps).
    pub fn advance_by(
        &mut self,
        flow: &dyn SolvedFlow,
        walls: &WallField,
        duration: f64,
        events: &mut Vec<ParticleEvent>,
    ) -> Result<(), LiggghtsError> {
        let start = Instant::now();
        let dt = self.deck.dt;
        let end = ((self.set.time + duration) / dt).round() as u64;
        while self.steps_done < end {
            let u: Vec<[f64; 3]> = (0..self.set.len())
                .map(|i| {
                    if self.set.is_retained(i) {
                        [0.0; 3]
                    } else {
                        flow.velocity(self.set.position[i])
                    }
                })
                .collect();
            let steps = self.exchange_steps(&u, end - self.steps_done, walls.voxel_size);
            self.exchange(flow, walls, steps, &u, events)?;
        }
        self.journal.end_interval(self.set.time, self.steps_done)?;
        self.stats.total_seconds += start.elapsed().as_secs_f64();
        Ok(())
    }

    /// Closes LIGGGHTS (the journal and the final state are written).
    pub fn close(mut self) -> Result<ExchangeStats, LiggghtsError> {
        self.journal.end_interval(self.set.time, self.steps_done)?;
        self.write_final_state()?;
        self.worker.shutdown()?;
        Ok(self.stats.clone())
    }
}

impl Drop for LiggghtsParticles {
    fn drop(&mut self) {
        let _ = self.journal.end_interval(self.set.time, self.steps_done);
        let _ = self.write_final_state();
    }
}

impl ParticleSolver for LiggghtsParticles {
    fn snapshot(&self) -> Vec<crate::coupling::ParticleSnapshot> {
        crate::coupling::snapshot_of(&self.set)
    }

    fn advance(
        &mut self,
        flow: &dyn SolvedFlow,
        walls: &WallField,
        duration: f64,
        events: &mut Vec<ParticleEvent>,
    ) -> anyhow::Result<()> {
        self.advance_by(flow, walls, duration, events)
            .map_err(anyhow::Error::from)
    }

    fn flow_changed(&mut self, flow: &dyn SolvedFlow, events: &mut Vec<ParticleEvent>) {
        let before = events.len();
        self.dem.release_check(&mut self.set, flow, events);
        let released: Vec<u64> = events[before..]
            .iter()
            .filter(|e| e.kind == EventKind::Released)
            .map(|e| e.id)
            .collect();
        if released.is_empty() {
            return;
        }
        // A frozen atom cannot leave group frozen: delete it and create it again, free.
        if self.delete(&released).is_ok() {
            let index: HashMap<u64, usize> = self
                .set
                .id
                .iter()
                .enumerate()
                .map(|(i, &id)| (id, i))
                .collect();
            for id in released {
                if self.create(index[&id]).is_err() {
                    break;
                }
            }
        }
    }

    fn retained(&self) -> Vec<([f64; 3], f64)> {
        self.set.retained_spheres()
    }

    fn balance(&self) -> Balance {
        Balance::of(&self.set)
    }
}
