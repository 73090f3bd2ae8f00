//! Native DEM benchmark: particle-steps per second per core (fixed global contact step, as a
//! LIGGGHTS run would take) and time to solution of the activity scheme against it.
//!
//! Scene: a simple-cubic array of grains (radius 22 µm, lattice 64 µm, 4 µm voxels), 10 µm
//! particles at ~5 % of the pore volume, a flow along x that skirts the grains and vanishes at
//! their surfaces, gravity on. Rates are given per wall-clock second and per CPU second (the
//! machine may be shared: CPU time is the per-core figure).
//! Run: `cargo run --release --example dem_bench [n_particles] [duration_s]`.

use poretrap::image::voxel::PoreMask;
use poretrap::native::dem::{
    Dem, DemParams, FluidVelocity, ParticleSet, Scheme, StepStats, WallField,
};
use std::time::Instant;

/// A bench field that skirts the grains: u = U s [x̂ − (1 − s)(x̂·n) n], s = min(1, φ/12 µm),
/// n the wall normal: plug flow far from grains, tangential and vanishing at their surfaces
/// (not a Stokes solution; a stand-in with the right near-wall behaviour).
struct Skirting<'a> {
    walls: &'a WallField,
    u: f64,
}
impl FluidVelocity for Skirting<'_> {
    fn velocity(&self, x: [f64; 3]) -> [f64; 3] {
        let (phi, n) = self.walls.distance_and_normal(x);
        let s = (phi / 12e-6).clamp(0.0, 1.0);
        let c = (1.0 - s) * n[0];
        [
            self.u * s * (1.0 - c * n[0]),
            -self.u * s * c * n[1],
            -self.u * s * c * n[2],
        ]
    }
}

/// Process CPU time (user + system), s, from /proc/self/stat (bench only).
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    let t = |k: usize| f.get(k).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (t(11) + t(12)) / 100.0
}

fn sphere_array(dims: [usize; 3], h: f64, lattice: f64, r: f64) -> PoreMask {
    let mut pore = Vec::with_capacity(dims[0] * dims[1] * dims[2]);
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let c = [i, j, k].map(|n| {
                    let x = (n as f64 + 0.5) * h;
                    x - lattice * ((x / lattice).floor() + 0.5)
                });
                pore.push(c[0] * c[0] + c[1] * c[1] + c[2] * c[2] > r * r);
            }
        }
    }
    PoreMask::new(dims, h, pore)
}

fn seed_particles(walls: &WallField, n: usize, a: f64, flow: &dyn FluidVelocity) -> ParticleSet {
    let ext = walls.extent();
    let mut set = ParticleSet::new();
    let mut s: u64 = 0x9E3779B97F4A7C15;
    let mut rnd = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut tries = 0;
    while set.len() < n && tries < 100 * n {
        tries += 1;
        let x = [
            a + rnd() * (ext[0] - 2.0 * a),
            a + rnd() * (ext[1] - 2.0 * a),
            a + rnd() * (ext[2] - 2.0 * a),
        ];
        if walls.distance_and_normal(x).0 < 1.2 * a {
            continue;
        }
        if set.position.iter().any(|y| {
            let d = [x[0] - y[0], x[1] - y[1], x[2] - y[2]];
            d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < (2.2 * a) * (2.2 * a)
        }) {
            continue;
        }
        set.push(x, flow.velocity(x), a);
    }
    set
}

fn run(
    scheme: Scheme,
    threads: usize,
    walls: &WallField,
    flow: &dyn FluidVelocity,
    n: usize,
    duration: f64,
) -> (StepStats, f64, f64, usize) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
        let d = DemParams::default();
        let p = DemParams {
            scheme,
            max_substeps: env("DEM_MAX_SUBSTEPS").unwrap_or(d.max_substeps),
            skin_fraction: env("DEM_SKIN").unwrap_or(d.skin_fraction),
            ..d
        };
        let mut set = seed_particles(walls, n, 5e-6, flow);
        let n0 = set.len();
        let mut dem = Dem::new(p).unwrap();
        let mut ev = Vec::new();
        let t = Instant::now();
        let c0 = cpu_seconds();
        let s = dem.advance(&mut set, flow, walls, duration, &mut ev);
        (s, t.elapsed().as_secs_f64(), cpu_seconds() - c0, n0)
    })
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(3000);
    let duration: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(2e-3);
    let h = 4e-6;
    let mask = sphere_array([128, 64, 64], h, 64e-6, 22e-6);
    let walls = WallField::from_mask(&mask).unwrap();
    let u: f64 = std::env::var("DEM_U")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(5e-4);
    let flow = Skirting { walls: &walls, u };
    println!(
        "scene: {:?} voxels of {} µm, porosity {:.3}, {} particles of 10 µm, U = {u:e} m/s, duration {duration:e} s",
        mask.dims,
        h * 1e6,
        mask.porosity(),
        n
    );
    let mut fixed_time = [0.0; 2];
    let long_only = std::env::var("DEM_LONG_ONLY").is_ok();
    for (ti, threads) in [1usize, 2].into_iter().enumerate() {
        if long_only {
            break;
        }
        let (s, secs, cpu, n0) = run(Scheme::FixedStep, threads, &walls, &flow, n, duration);
        fixed_time[ti] = secs;
        println!(
            "fixed step, {threads} thread(s): {n0} particles, {} particle-steps in {secs:.2} s wall ({cpu:.2} s CPU) = {:.2} M particle-steps/s wall, {:.2} M per CPU-second; δt {:.2e} s, max overlap/a {:.1e}",
            s.particle_steps,
            s.particle_steps as f64 / secs / 1e6,
            s.particle_steps as f64 / cpu.max(1e-9) / 1e6,
            s.contact_step,
            s.max_overlap_ratio
        );
    }
    for threads in [1usize, 2] {
        if long_only {
            break;
        }
        let (s, secs, _, _) = run(Scheme::Adaptive, threads, &walls, &flow, n, duration);
        println!(
            "adaptive, {threads} thread(s): {} particle-steps ({} at δt) in {secs:.3} s wall = {:.2} M particle-steps/s; mean H {:.2e} s, active {:.3}, lock {:.3}, retained {}; time to solution {:.1}x faster than fixed step",
            s.particle_steps,
            s.contact_particle_steps,
            s.particle_steps as f64 / secs / 1e6,
            s.mean_macro_step,
            s.active_fraction,
            s.lock_fraction,
            s.retained,
            fixed_time[threads - 1] / secs
        );
    }
    let long = 50.0 * duration;
    let (s, secs, _, _) = run(Scheme::Adaptive, 1, &walls, &flow, n, long);
    println!(
        "adaptive, 1 thread, {long:e} s: {} particle-steps ({} at δt, {} touching) in {secs:.2} s, retained {}, exited {}, active {:.3}, lock {:.3}, mean H {:.2e} s; fixed step would need ≈ {:.0} s",
        s.particle_steps,
        s.contact_particle_steps,
        s.touching_particle_steps,
        s.retained,
        s.exited,
        s.active_fraction,
        s.lock_fraction,
        s.mean_macro_step,
        fixed_time[0] * 50.0
    );
}
