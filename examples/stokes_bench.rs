//! Benchmarks and large checks of the native voxel Stokes solver (release mode):
//!
//!     cargo run --release --example stokes_bench -- [stream] [sc] [conv] [berea PATH] [warm PATH] [sampler]
//!
//! - stream: memory bandwidth (STREAM-like triad a = b + s c on 3 x 256 MB, all threads)
//! - sc: SC sphere array, c = 0.216, one sphere per cell, 40³ and 80³ (median of 3)
//! - conv: grid convergence against Zick & Homsy at 20, 30, 40, 60 voxels per cell
//! - berea PATH: k along x, y, z of a 200³ gzip raw u8 crop (0 = pore), voxel 5.345 µm
//! - warm PATH: warm start after painting retained particles into the Berea pore space
//! - sampler: cost per velocity query

use std::io::Read;
use std::time::Instant;

use poretrap::geom::{linear, Axis};
use poretrap::image::voxel::PoreMask;
use poretrap::native::stokes::{solve, Drive, FluidField, Sides, StokesParams, WallClosure};
use rayon::prelude::*;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn peak_rss_mb() -> f64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    for l in s.lines() {
        if let Some(r) = l.strip_prefix("VmHWM:") {
            let kb: f64 = r
                .trim()
                .trim_end_matches("kB")
                .trim()
                .parse()
                .unwrap_or(0.0);
            return kb / 1024.0;
        }
    }
    0.0
}

fn stream() -> f64 {
    let n = 32 << 20;
    let mut a = vec![0.0f64; n];
    let b = vec![1.0f64; n];
    let c = vec![2.0f64; n];
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        a.par_chunks_mut(1 << 16)
            .zip(b.par_chunks(1 << 16))
            .zip(c.par_chunks(1 << 16))
            .for_each(|((a, b), c)| {
                for i in 0..a.len() {
                    a[i] = b[i] + 3.0 * c[i];
                }
            });
        best = best.min(t.elapsed().as_secs_f64());
    }
    assert!(a[7] == 7.0);
    let gbs = 24.0 * n as f64 / best / 1e9;
    println!(
        "stream triad: {gbs:.2} GB/s (3 x {} MB arrays, best of 5, {} threads)",
        (n * 8) >> 20,
        rayon::current_num_threads()
    );
    gbs
}

fn sc_cell(n: usize, c: f64) -> (PoreMask, f64) {
    let a = (3.0 * c / (4.0 * std::f64::consts::PI)).cbrt() * n as f64;
    let m = n as f64 * 0.5;
    let mut pore = vec![false; n * n * n];
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let d2 = (i as f64 + 0.5 - m).powi(2)
                    + (j as f64 + 0.5 - m).powi(2)
                    + (k as f64 + 0.5 - m).powi(2);
                pore[linear([n, n, n], i, j, k)] = d2 > a * a;
            }
        }
    }
    (PoreMask::new([n, n, n], 1.0, pore), a)
}

fn params(axis: Axis, drive: Drive, sides: Sides) -> StokesParams {
    StokesParams {
        axis,
        drive,
        sides,
        viscosity: 1e-3,
        tolerance: 1e-6,
        max_iterations: 20000,
        buffer_slices: 0,
        wall_closure: WallClosure::default(),
    }
}

fn run3(mask: &PoreMask, p: &StokesParams) -> (FluidField, f64) {
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..3 {
        let f = solve(mask, p, None, &mut |_| {}).expect("solve");
        times.push(f.time_s);
        last = Some(f);
    }
    (last.unwrap(), median(times))
}

fn report(name: &str, f: &FluidField, t: f64, gbs: Option<f64>) {
    let ups = f.fluid_voxels as f64 * f.iterations as f64 / f.solve_s;
    print!(
        "{name}: fluid {} it {} conv {} time {:.3}s (setup {:.3}s, solve {:.3}s) res {:.1e} levels {} mem {:.0} B/fluid voxel, {:.2e} voxel-iterations/s",
        f.fluid_voxels, f.iterations, f.converged, t, f.setup_s, f.solve_s, f.final_residual, f.multigrid_levels, f.bytes_per_fluid_voxel, ups
    );
    if let Some(g) = gbs {
        // bytes streamed per fluid voxel and iteration, estimated: see mod.rs docs
        let per_it = 1100.0;
        print!(
            ", ~{:.0}% of triad bandwidth at ~{per_it} B/voxel-iteration",
            100.0 * ups * per_it / (g * 1e9)
        );
    }
    println!();
}

fn sc(gbs: Option<f64>) {
    for n in [40, 80] {
        let (mask, a) = sc_cell(n, 0.216);
        let mut mask = mask;
        mask.voxel_size = 1e-6;
        let p = params(Axis::X, Drive::PressureDrop { pa: 1.0 }, Sides::Symmetry);
        let (f, t) = run3(&mask, &p);
        // Zick & Homsy do not tabulate 0.216; report k in voxel units
        let k = f.permeability_m2 / 1e-12;
        report(
            &format!("SC c=0.216 {n}^3 (k = {:.5e} voxel^2, a = {:.2})", k, a),
            &f,
            t,
            gbs,
        );
    }
}

fn conv() {
    println!(
        "grid convergence, SC arrays, pressure drop + symmetry sides, tol 1e-6 (k_ZH = 2a²/(9cK)):"
    );
    println!("| c | N | k/k_ZH - 1 | iterations | time (s) | body force k/k_ZH - 1 |");
    println!("|---|---|---|---|---|---|");
    for (c, kk) in [(0.027, 2.008), (0.125, 4.292), (0.343, 15.4)] {
        for n in [20, 30, 40, 60] {
            let (mask, a) = sc_cell(n, c);
            let kzh = 2.0 * a * a / (9.0 * c * kk);
            let p = params(Axis::X, Drive::PressureDrop { pa: 1.0 }, Sides::Symmetry);
            let (f, t) = run3(&mask, &p);
            let pb = params(Axis::X, Drive::BodyForce { pa_per_m: 1.0 }, Sides::Periodic);
            let fb = solve(&mask, &pb, None, &mut |_| {}).unwrap();
            println!(
                "| {c} | {n} | {:+.4} | {} | {:.3} | {:+.4} |",
                f.permeability_m2 / kzh - 1.0,
                f.iterations,
                t,
                fb.permeability_m2 / kzh - 1.0
            );
        }
    }
}

fn load_berea(path: &str) -> PoreMask {
    let mut raw = Vec::new();
    flate2::read::GzDecoder::new(std::fs::File::open(path).expect("open berea"))
        .read_to_end(&mut raw)
        .expect("gunzip");
    assert_eq!(raw.len(), 200 * 200 * 200);
    PoreMask::new(
        [200, 200, 200],
        5.345e-6,
        raw.iter().map(|&v| v == 0).collect(),
    )
}

const MD: f64 = 9.869233e-16;

fn crop(m: &PoreMask, n: usize) -> PoreMask {
    let mut pore = vec![false; n * n * n];
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                pore[linear([n, n, n], i, j, k)] = m.pore[linear(m.dims, i, j, k)];
            }
        }
    }
    PoreMask::new([n, n, n], m.voxel_size, pore)
}

fn berea(path: &str, gbs: Option<f64>) {
    let mut mask = load_berea(path);
    if let Ok(c) = std::env::var("STOKES_CROP") {
        mask = crop(&mask, c.parse().unwrap());
    }
    let axes: Vec<Axis> = match std::env::var("STOKES_AXES") {
        Ok(a) => a
            .chars()
            .map(|c| match c {
                'x' => Axis::X,
                'y' => Axis::Y,
                _ => Axis::Z,
            })
            .collect(),
        Err(_) => Axis::ALL.to_vec(),
    };
    println!("berea {:?}: porosity {:.4}", mask.dims, mask.porosity());
    for axis in axes {
        let p = params(axis, Drive::PressureDrop { pa: 1.0 }, Sides::Wall);
        let mut last = 0usize;
        let t = Instant::now();
        let f = solve(&mask, &p, None, &mut |pr| {
            if pr.iteration >= last + 200 {
                last = pr.iteration;
                eprintln!(
                    "  it {} Q {:.6e} change {:.2e} res {:.2e} ({:.1}s)",
                    pr.iteration,
                    pr.flow_rate_m3_s,
                    pr.relative_change,
                    pr.residual,
                    t.elapsed().as_secs_f64()
                );
            }
        })
        .expect("solve");
        println!(
            "  k_{axis} = {:.1} mD (dropped {} non-percolating pore voxels, qin/qout - 1 = {:.1e})",
            f.permeability_m2 / MD,
            f.dropped_voxels,
            f.inlet_flow_m3_s / f.outlet_flow_m3_s - 1.0
        );
        report(&format!("  berea {axis}"), &f, f.time_s, gbs);
    }
    println!("  peak RSS {:.0} MB", peak_rss_mb());
}

fn warm(path: &str) {
    let mask = load_berea(path);
    let p = params(Axis::X, Drive::PressureDrop { pa: 1.0 }, Sides::Wall);
    let f0 = solve(&mask, &p, None, &mut |_| {}).unwrap();
    // "retained particles": solid balls of radius 2 voxels at pseudo-random pore voxels
    let mut clogged = mask.clone();
    let d = mask.dims;
    let mut seed = 12345u64;
    let mut placed = 0;
    let mut painted = 0;
    while placed < 200 {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let l = (seed >> 33) as usize % mask.pore.len();
        if !mask.pore[l] {
            continue;
        }
        placed += 1;
        let [ci, cj, ck] = poretrap::geom::unlinear(d, l);
        for k in ck.saturating_sub(2)..(ck + 3).min(d[2]) {
            for j in cj.saturating_sub(2)..(cj + 3).min(d[1]) {
                for i in ci.saturating_sub(2)..(ci + 3).min(d[0]) {
                    let r2 = (i as i64 - ci as i64).pow(2)
                        + (j as i64 - cj as i64).pow(2)
                        + (k as i64 - ck as i64).pow(2);
                    let q = linear(d, i, j, k);
                    if r2 <= 4 && clogged.pore[q] {
                        clogged.pore[q] = false;
                        painted += 1;
                    }
                }
            }
        }
    }
    let cold = solve(&clogged, &p, None, &mut |_| {}).unwrap();
    let warm = solve(&clogged, &p, Some(&f0), &mut |_| {}).unwrap();
    println!(
        "warm start (berea x, {painted} pore voxels made solid in 200 balls): k {:.2} -> {:.2} mD; cold {} it {:.2}s, warm {} it {:.2}s (saving {:.0}% iterations, {:.0}% time), k warm/cold - 1 = {:.1e}",
        f0.permeability_m2 / MD,
        cold.permeability_m2 / MD,
        cold.iterations,
        cold.solve_s,
        warm.iterations,
        warm.solve_s,
        100.0 * (1.0 - warm.iterations as f64 / cold.iterations as f64),
        100.0 * (1.0 - warm.solve_s / cold.solve_s),
        warm.permeability_m2 / cold.permeability_m2 - 1.0
    );
}

fn sampler() {
    let (mask, _) = sc_cell(40, 0.216);
    let p = params(Axis::X, Drive::PressureDrop { pa: 1.0 }, Sides::Symmetry);
    let f = solve(&mask, &p, None, &mut |_| {}).unwrap();
    let s = f.sampler();
    let mut seed = 1u64;
    let pts: Vec<[f64; 3]> = (0..1_000_000)
        .map(|_| {
            let mut q = [0.0; 3];
            for v in q.iter_mut() {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                *v = (seed >> 11) as f64 / (1u64 << 53) as f64 * 40.0;
            }
            q
        })
        .collect();
    let t = Instant::now();
    let mut acc = 0.0;
    for q in &pts {
        acc += s.velocity(*q)[0];
    }
    let ns = t.elapsed().as_secs_f64() / pts.len() as f64 * 1e9;
    println!("sampler: {ns:.0} ns per query (single thread, random points in a 40^3 SC cell; checksum {acc:.3e})");
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut gbs = None;
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            "stream" => gbs = Some(stream()),
            "sc" => sc(gbs),
            "conv" => conv(),
            "berea" => {
                i += 1;
                berea(&args[i], gbs)
            }
            "warm" => {
                i += 1;
                warm(&args[i])
            }
            "sampler" => sampler(),
            a => eprintln!("unknown section {a}"),
        }
        i += 1;
    }
}
