//! A mutation fuzzer for the manifest parser, the image readers and the checkpoint reader, on
//! stable Rust.
//!
//! ```text
//! cargo run --release --example fuzz -- <target> [--seconds S | --iterations N] [--seed K]
//!     [--corpus DIR] [--save DIR] [--timeout-ms T]
//! cargo run --release --example fuzz -- --write-seeds fuzz/corpus
//! cargo run --release --example fuzz -- --replay <target> <file> <layout seed>
//! ```
//!
//! Targets: `manifest`, `raw` (plain and gzip), `mhd` (header + data file), `mha`, `tiff`,
//! `zip`, `vtk`, `vti`, `checkpoint` (see [`checkpoint_scene`]: seven inputs in eight get a
//! valid SHA-256 trailer after mutation, so the decoder behind the checksum is what is fuzzed,
//! and an accepted checkpoint is run on to the end of its schedule). Each input is a seed from `fuzz/corpus/<target>/` after one to eight
//! mutations (bit flips, byte sets, inserts, deletions, truncation, duplicated chunks, splices
//! with another seed, and tokens the format knows). An input whose outcome (the error message
//! with its digits removed) has not been seen yet joins the working corpus, a cheap stand-in
//! for coverage. Readers run on a worker thread inside `catch_unwind`; a panic is a crash, no
//! answer within the time limit (2 s) a hang, and both are saved to the save folder
//! (`/tmp/poretrap-fuzz/<target>/`). The end of a run prints executions, crashes, hangs and the
//! peak resident memory (`VmHWM` of /proc/self/status).
//!
//! `tests/fuzz_readers.rs` runs a short pass of every target through [`run`].

use std::collections::HashSet;
use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use poretrap::image::raw::{ByteOrder, SampleType};
use poretrap::image::read::{read_image, write_image, ReadOptions};
use poretrap::image::voxel::{Samples, VoxelImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The readers under test.
pub const TARGETS: [&str; 9] = [
    "manifest",
    "raw",
    "mhd",
    "mha",
    "tiff",
    "zip",
    "vtk",
    "vti",
    "checkpoint",
];

/// How long and how hard to fuzz one target.
#[derive(Clone, Debug)]
pub struct Config {
    pub target: String,
    /// Stop after this long...
    pub duration: Duration,
    /// ...or after this many executions, whichever comes first.
    pub iterations: u64,
    pub seed: u64,
    /// The folder holding `<target>/` seed files.
    pub corpus: PathBuf,
    /// Crashing and hanging inputs are written here.
    pub save: PathBuf,
    /// An input whose reader has not answered after this long is a hang.
    pub timeout: Duration,
}

/// What a run found.
#[derive(Clone, Debug, Default)]
pub struct Report {
    pub executions: u64,
    pub crashes: u64,
    pub hangs: u64,
    /// Distinct outcomes (messages without their digits) seen.
    pub outcomes: usize,
    /// Peak resident memory of the process at the end, bytes.
    pub max_rss: u64,
    pub elapsed: Duration,
    /// One line per crash or hang: the saved file and the panic message.
    pub findings: Vec<String>,
}

/// The outcome of one input: `Ok` with a short description, or the panic message.
type Outcome = Result<String, String>;

/// Runs one target; see the module doc.
pub fn run(cfg: &Config) -> Result<Report, String> {
    if !TARGETS.contains(&cfg.target.as_str()) {
        return Err(format!(
            "unknown target '{}' (targets: {})",
            cfg.target,
            TARGETS.join(", ")
        ));
    }
    let mut corpus = load_corpus(&cfg.corpus.join(&cfg.target))?;
    let seeds = corpus.len();
    let dictionary = dictionary(&cfg.target);
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut seen: HashSet<String> = HashSet::new();
    let mut report = Report::default();
    let mut worker = Worker::start(&cfg.target)?;
    let start = Instant::now();
    while report.executions < cfg.iterations && start.elapsed() < cfg.duration {
        let parent = &corpus[rng.gen_range(0..corpus.len())];
        let other = &corpus[rng.gen_range(0..corpus.len())];
        let input = mutate(parent, other, &dictionary, &mut rng);
        let layout_seed: u64 = rng.gen();
        report.executions += 1;
        match worker.run(input.clone(), layout_seed, cfg.timeout) {
            Some(Ok(outcome)) => {
                let shape: String = outcome.chars().filter(|c| !c.is_ascii_digit()).collect();
                if seen.insert(shape) && input.len() <= 64 << 10 && corpus.len() < seeds + 512 {
                    corpus.push(input);
                }
            }
            Some(Err(panic)) => {
                report.crashes += 1;
                let saved = save(&cfg.save, &cfg.target, "crash", &input, layout_seed);
                report.findings.push(format!(
                    "crash: {saved} (layout seed {layout_seed}): {panic}"
                ));
            }
            None => {
                report.hangs += 1;
                let saved = save(&cfg.save, &cfg.target, "hang", &input, layout_seed);
                report.findings.push(format!(
                    "hang: {saved} (layout seed {layout_seed}): no answer in {:?}",
                    cfg.timeout
                ));
                // the stuck thread is left behind; a fresh worker takes over
                worker = Worker::start(&cfg.target)?;
                if report.hangs >= 10 {
                    break;
                }
            }
        }
    }
    report.elapsed = start.elapsed();
    report.outcomes = seen.len();
    report.max_rss = peak_rss();
    Ok(report)
}

fn load_corpus(dir: &Path) -> Result<Vec<Vec<u8>>, String> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: cannot read the seed folder: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    let corpus: Vec<Vec<u8>> = files
        .iter()
        .map(|p| std::fs::read(p).map_err(|e| format!("{}: {e}", p.display())))
        .collect::<Result<_, _>>()?;
    if corpus.is_empty() {
        return Err(format!("{}: no seed files", dir.display()));
    }
    Ok(corpus)
}

/// Writes a crashing or hanging input; returns its path (or why it could not be written).
fn save(dir: &Path, target: &str, kind: &str, input: &[u8], layout_seed: u64) -> String {
    let dir = dir.join(target);
    let hash = input.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
    });
    let path = dir.join(format!("{kind}-{hash:016x}-layout{layout_seed}"));
    match std::fs::create_dir_all(&dir).and_then(|_| std::fs::write(&path, input)) {
        Ok(()) => path.display().to_string(),
        Err(e) => format!("(not saved: {e})"),
    }
}

/// Peak resident memory of this process, bytes (0 where /proc is absent).
pub fn peak_rss() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            let line = s.lines().find(|l| l.starts_with("VmHWM:"))?.to_owned();
            line.split_whitespace().nth(1)?.parse::<u64>().ok()
        })
        .map_or(0, |kb| kb * 1024)
}

/// A thread that reads inputs of one target, each inside `catch_unwind`.
struct Worker {
    jobs: mpsc::Sender<(Vec<u8>, u64)>,
    results: mpsc::Receiver<Outcome>,
}

impl Worker {
    fn start(target: &str) -> Result<Worker, String> {
        let dir = tempfile::Builder::new()
            .prefix("poretrap-fuzz-")
            .tempdir()
            .map_err(|e| format!("cannot make a temporary folder: {e}"))?;
        let target = target.to_string();
        let (jobs, job_rx) = mpsc::channel::<(Vec<u8>, u64)>();
        let (result_tx, results) = mpsc::channel();
        std::thread::Builder::new()
            .name(format!("fuzz-{target}"))
            .spawn(move || {
                let dir = dir;
                for (input, layout_seed) in job_rx {
                    LAST_PANIC.with(|l| l.borrow_mut().clear());
                    let outcome = std::panic::catch_unwind(|| {
                        read_one(&target, dir.path(), &input, layout_seed)
                    })
                    .map_err(|p| {
                        let where_ = LAST_PANIC.with(|l| l.borrow().clone());
                        if where_.is_empty() {
                            panic_text(p.as_ref())
                        } else {
                            where_
                        }
                    });
                    if result_tx.send(outcome).is_err() {
                        break;
                    }
                }
            })
            .map_err(|e| format!("cannot start the worker thread: {e}"))?;
        Ok(Worker { jobs, results })
    }

    /// The outcome, or `None` when the worker has not answered within `timeout`.
    fn run(&self, input: Vec<u8>, layout_seed: u64, timeout: Duration) -> Option<Outcome> {
        self.jobs.send((input, layout_seed)).ok()?;
        self.results.recv_timeout(timeout).ok()
    }
}

thread_local! {
    /// The last panic of this thread, with its location, as the quiet hook saw it.
    static LAST_PANIC: std::cell::RefCell<String> = const { std::cell::RefCell::new(String::new()) };
}

/// Replaces the panic hook by one that keeps the report (message and location) for the
/// worker instead of printing it: panics are counted and saved, not shown one by one.
pub fn quiet_panics() {
    std::panic::set_hook(Box::new(|info| {
        let text = info.to_string().replace('\n', " ");
        LAST_PANIC.with(|l| *l.borrow_mut() = text);
    }));
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "(a panic without a message)".to_string()
    }
}

/// Raw files say nothing of their layout: each input gets one drawn from `seed`, mostly
/// plausible, sometimes absurd (dims whose product overflows, headers past the end).
fn raw_options(seed: u64) -> ReadOptions {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    const SIZES: [usize; 10] = [1, 2, 3, 4, 5, 8, 16, 1000, 1 << 21, 1 << 33];
    let mut dim = || {
        if rng.gen_bool(0.8) {
            SIZES[rng.gen_range(0..6)]
        } else {
            SIZES[rng.gen_range(0..SIZES.len())]
        }
    };
    let dims = [dim(), dim(), dim()];
    let sample = [SampleType::U8, SampleType::U16, SampleType::F32][rng.gen_range(0..3)];
    let byte_order = if rng.gen_bool(0.5) {
        ByteOrder::Little
    } else {
        ByteOrder::Big
    };
    let header_bytes = [0, 0, 0, 1, 7, 64, 1 << 40][rng.gen_range(0..7)];
    ReadOptions {
        dims: Some(dims),
        sample: Some(sample),
        byte_order,
        header_bytes,
        voxel_size: None,
    }
}

/// Reads one input as `target`, from a file in `dir` when the reader needs a path.
fn read_one(target: &str, dir: &Path, input: &[u8], layout_seed: u64) -> String {
    let describe = |r: Result<VoxelImage, poretrap::image::error::ImageError>| match r {
        Ok(img) => format!("read {:?} {}", img.dims, img.samples.type_name()),
        Err(e) => e.to_string(),
    };
    match target {
        "manifest" => {
            match poretrap::manifest::from_reader(Cursor::new(input), Path::new("f.yaml")) {
                Ok(_) => "accepted".to_string(),
                Err(e) => e.to_string(),
            }
        }
        "checkpoint" => {
            let mut bytes = input.to_vec();
            if layout_seed % 8 != 0 && bytes.len() >= 32 {
                let n = bytes.len() - 32;
                let digest = poretrap::coupling::checkpoint::sha256(&bytes[..n]);
                bytes[n..].copy_from_slice(&digest);
            }
            match resume_checkpoint(&bytes, dir) {
                Ok(s) => s,
                Err(e) => format!("{e:#}"),
            }
        }
        _ => {
            let (file, opts) = match target {
                "raw" => ("in.raw", raw_options(layout_seed)),
                "mhd" => ("in.mhd", ReadOptions::default()),
                "mha" => ("in.mha", ReadOptions::default()),
                "tiff" => ("in.tif", ReadOptions::default()),
                "zip" => ("in.zip", ReadOptions::default()),
                "vtk" => ("in.vtk", ReadOptions::default()),
                _ => ("in.vti", ReadOptions::default()),
            };
            if target == "mhd" {
                // the header names d.raw or d.zraw (or whatever a mutation made of it): the
                // seed's data files sit beside it
                write_mhd_data(dir);
            }
            let path = dir.join(file);
            if let Err(e) = std::fs::write(&path, input) {
                return format!("cannot write the input: {e}");
            }
            describe(read_image(&path, &opts))
        }
    }
}

/// The checkpoint target's scene: a square duct 8 voxels across and 16 long (5 µm voxels),
/// 12 µm particles at 5 % carried at 1 mm/s, re-solves after 0.1 % of the pore volume is
/// retained, four coupling intervals of 0.1 pore volume.
struct CheckpointScene {
    fluid: poretrap::image::voxel::PoreMask,
    walls: poretrap::native::dem::WallField,
    schedule: poretrap::coupling::run::Schedule,
    dem: poretrap::native::dem::DemParams,
    darcy_velocity: f64,
    concentration: f64,
}

fn checkpoint_scene() -> CheckpointScene {
    use poretrap::geom::Axis;
    let fluid = poretrap::image::synthetic::square_duct(8, 16, 5e-6).expect("duct");
    let walls = poretrap::native::dem::WallField::from_mask_closed(&fluid, Axis::X).expect("walls");
    let darcy_velocity = 1e-3;
    let length = 16.0 * 5e-6;
    let pore_volume_time = fluid.porosity() * length / darcy_velocity;
    CheckpointScene {
        fluid,
        walls,
        schedule: poretrap::coupling::run::Schedule {
            axis: Axis::X,
            interval: 0.1 * pore_volume_time,
            duration: 0.4 * pore_volume_time,
            flow_update: 1e-3,
            pore_volume_time,
            wall_refine: 1,
        },
        dem: poretrap::native::dem::DemParams {
            diameter: poretrap::native::dem::SizeDistribution::Constant(12e-6),
            ..poretrap::native::dem::DemParams::default()
        },
        darcy_velocity,
        concentration: 0.05,
    }
}

/// The solvers of [`checkpoint_scene`] as a run builds them before it restores: the clean flow
/// solved, the particles' injector set up from it, the frame writer writing into `dir`.
fn scene_solvers(
    scene: &CheckpointScene,
) -> Result<
    (
        poretrap::coupling::native::NativeFlow,
        poretrap::coupling::native::NativeParticles,
        Box<dyn poretrap::coupling::SolvedFlow>,
    ),
    String,
> {
    use poretrap::coupling::FlowSolver;
    let mut flow = poretrap::coupling::native::NativeFlow::new(
        poretrap::native::stokes::StokesParams::default(),
        scene.darcy_velocity,
    );
    let clean = flow.solve(&scene.fluid).map_err(|e| format!("{e:#}"))?;
    let particles = poretrap::coupling::native::NativeParticles::new(
        scene.dem.clone(),
        &scene.fluid,
        clean.as_ref(),
        scene.schedule.axis,
        scene.concentration,
    )
    .map_err(|e| format!("{e:#}"))?;
    Ok((flow, particles, clean))
}

/// Restores `bytes` into fresh solvers of the scene and runs the loop on to the end of the
/// schedule, as `poretrap run --resume` does.
fn resume_checkpoint(bytes: &[u8], dir: &Path) -> anyhow::Result<String> {
    let scene = checkpoint_scene();
    let (mut flow, mut particles, _) = scene_solvers(&scene).map_err(anyhow::Error::msg)?;
    let mut frames =
        poretrap::pipeline::particle_frames::FrameWriter::new(&mut particles, dir.to_path_buf());
    let (header, state, current) =
        poretrap::coupling::checkpoint::restore(bytes, &mut flow, &mut frames)?;
    let step = state.step;
    let run = poretrap::coupling::run::run_loop_from(
        &scene.fluid,
        &scene.walls,
        &scene.schedule,
        &mut flow,
        current,
        &mut frames,
        state,
        |_| {},
        &mut |_, _, _| Ok(()),
    )?;
    Ok(format!(
        "restored {} at interval {step}, ran on to {} intervals, {} events",
        header.axis,
        run.intervals.len(),
        run.events.len()
    ))
}

/// Checkpoints of [`checkpoint_scene`] after intervals 1 and 3, as the run writes them.
fn checkpoint_seeds(dir: &Path) -> Result<Vec<(String, Vec<u8>)>, String> {
    let scene = checkpoint_scene();
    let (mut flow, mut particles, clean) = scene_solvers(&scene)?;
    let mut frames =
        poretrap::pipeline::particle_frames::FrameWriter::new(&mut particles, dir.to_path_buf());
    let header = poretrap::coupling::checkpoint::Header {
        plan_sha256: "fuzz".into(),
        axis: scene.schedule.axis,
        threads: 1,
    };
    let mut seeds = Vec::new();
    poretrap::coupling::run::run_loop_from(
        &scene.fluid,
        &scene.walls,
        &scene.schedule,
        &mut flow,
        clean,
        &mut frames,
        poretrap::coupling::run::LoopState::start(),
        |_| {},
        &mut |state, flow, particles| {
            if state.step == 1 || state.step == 3 {
                let bytes =
                    poretrap::coupling::checkpoint::encode(&header, state, flow, particles)?;
                seeds.push((format!("after{}.bin", state.step), bytes));
            }
            Ok(())
        },
    )
    .map_err(|e| format!("{e:#}"))?;
    Ok(seeds)
}

/// The data files the `.mhd` seeds name: 64 bytes plain (`d.raw`) and zlib (`d.zraw`).
fn write_mhd_data(dir: &Path) {
    let raw = dir.join("d.raw");
    if raw.exists() {
        return;
    }
    let data: Vec<u8> = (0..64u32).map(|i| (i * 37 % 256) as u8).collect();
    let _ = std::fs::write(&raw, &data);
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    let _ = std::io::Write::write_all(&mut z, &data);
    if let Ok(zdata) = z.finish() {
        let _ = std::fs::write(dir.join("d.zraw"), zdata);
    }
}

/// Tokens worth inserting whole, per target.
fn dictionary(target: &str) -> Vec<Vec<u8>> {
    let common: &[&str] = &[
        "0",
        "-1",
        "1",
        "255",
        "65535",
        "4294967295",
        "4294967296",
        "18446744073709551615",
        "1e308",
        "-1e308",
        "nan",
        "inf",
        "\n",
        " ",
        "\0",
    ];
    let specific: &[&str] = match target {
        "manifest" => &[
            "[",
            "]",
            "{",
            "}",
            ": ",
            "- ",
            "&a ",
            "*a",
            "!!binary ",
            "<<: ",
            "? ",
            "|\n",
            ">\n",
            "'",
            "\"",
            "#",
            "---\n",
            "...\n",
            "\u{feff}",
            "version: 1\n",
            " m",
            " um",
            " Pa",
            " GPa",
            " Gm",
            ".inf",
            "1e-300",
            "~",
        ],
        "mhd" | "mha" => &[
            "NDims = 3\n",
            "DimSize = ",
            "HeaderSize = -1\n",
            "CompressedData = True\n",
            "ElementType = MET_SHORT\n",
            "ElementType = MET_FLOAT\n",
            "ElementDataFile = LOCAL\n",
            "ElementDataFile = d.zraw\n",
            "ElementSpacing = ",
            "ElementByteOrderMSB = True\n",
            " = ",
        ],
        "vtk" => &[
            "DIMENSIONS ",
            "POINT_DATA ",
            "CELL_DATA ",
            "SCALARS v unsigned_char 1\n",
            "SCALARS v float 1\n",
            "LOOKUP_TABLE default\n",
            "BINARY\n",
            "ASCII\n",
            "SPACING ",
            "FIELD f 1\n",
        ],
        "vti" => &[
            "<",
            ">",
            "/>",
            "\"",
            "WholeExtent=\"",
            "Spacing=\"",
            "NumberOfComponents=\"",
            "format=\"binary\"",
            "format=\"appended\"",
            "type=\"UInt8\"",
            "type=\"Float64\"",
            "<AppendedData encoding=\"raw\">_",
        ],
        "tiff" | "zip" => &["\x01\x00", "\x00\x01", "\x00\x00\x00\x00", "II*\0", "PK"],
        _ => &[],
    };
    let binary: &[&[u8]] = &[b"\xff\xff", b"\xff\xff\xff\x7f", b"\x1f\x8b", b"\x78\x9c"];
    common
        .iter()
        .chain(specific)
        .map(|s| s.as_bytes())
        .chain(binary.iter().copied())
        .map(<[u8]>::to_vec)
        .collect()
}

/// One to eight mutations of `parent`; `other` is the splice partner.
fn mutate(parent: &[u8], other: &[u8], dict: &[Vec<u8>], rng: &mut ChaCha8Rng) -> Vec<u8> {
    let mut v = parent.to_vec();
    let rounds = 1 + rng.gen_range(0..8);
    for _ in 0..rounds {
        let len = v.len();
        match rng.gen_range(0..10) {
            // flip one bit
            0 if len > 0 => {
                let i = rng.gen_range(0..len);
                v[i] ^= 1 << rng.gen_range(0..8);
            }
            // set a byte to an edge value or a random one
            1 if len > 0 => {
                let i = rng.gen_range(0..len);
                v[i] = [0u8, 0xff, 0x7f, 0x80, b'0', b'9', rng.gen()][rng.gen_range(0..7)];
            }
            // insert random bytes
            2 => {
                let i = rng.gen_range(0..=len);
                let n = rng.gen_range(1..=16);
                let bytes: Vec<u8> = (0..n).map(|_| rng.gen()).collect();
                v.splice(i..i, bytes);
            }
            // delete a range
            3 if len > 0 => {
                let i = rng.gen_range(0..len);
                let n = rng.gen_range(1..=(len - i).min(64));
                v.drain(i..i + n);
            }
            // truncate
            4 if len > 0 => v.truncate(rng.gen_range(0..len)),
            // duplicate a chunk in place (repeats nest brackets, pages, keys)
            5 if len > 0 => {
                let i = rng.gen_range(0..len);
                let n = rng.gen_range(1..=(len - i).min(256));
                let chunk = v[i..i + n].to_vec();
                let times = rng.gen_range(1..=8);
                for _ in 0..times {
                    v.splice(i..i, chunk.iter().copied());
                }
            }
            // splice: our head, the other's tail
            6 if !other.is_empty() => {
                let i = rng.gen_range(0..=len);
                let j = rng.gen_range(0..other.len());
                v.truncate(i);
                v.extend_from_slice(&other[j..]);
            }
            // insert or overwrite with a dictionary token
            7 | 8 if !dict.is_empty() => {
                let token = &dict[rng.gen_range(0..dict.len())];
                let i = rng.gen_range(0..=len);
                if rng.gen_bool(0.5) || i + token.len() > len {
                    v.splice(i..i, token.iter().copied());
                } else {
                    v[i..i + token.len()].copy_from_slice(token);
                }
            }
            // rewrite a little-endian u32 (sizes and offsets of binary formats)
            _ if len >= 4 => {
                let i = rng.gen_range(0..=len - 4);
                let x: u32 = [
                    0,
                    1,
                    0x7fff_ffff,
                    0xffff_ffff,
                    rng.gen(),
                    rng.gen_range(0..4096),
                ][rng.gen_range(0..6)];
                v[i..i + 4].copy_from_slice(&x.to_le_bytes());
            }
            _ => {}
        }
        // inputs stay small: the point is odd structure, not volume
        v.truncate(256 << 10);
    }
    v
}

/// Writes the image seeds of every target to `dir/<target>/` (the manifest seeds are copied
/// by hand from `cases/` and `tests/manifests/`).
fn write_seeds(dir: &Path) -> Result<(), String> {
    let images = [
        VoxelImage::new(
            [4, 3, 2],
            Some(5e-6),
            Samples::U8((0..24).map(|i| (i * 11) as u8).collect()),
        ),
        VoxelImage::new(
            [3, 2, 2],
            None,
            Samples::U16((0..12).map(|i| i as u16 * 5000).collect()),
        ),
        VoxelImage::new(
            [2, 2, 3],
            Some(1e-3),
            Samples::F32((0..12).map(|i| i as f32 * 0.5 - 2.0).collect()),
        ),
    ];
    for (k, img) in images.iter().enumerate() {
        for (target, file) in [
            ("raw", "a.raw"),
            ("raw", "a.raw.gz"),
            ("mha", "a.mha"),
            ("tiff", "a.tif"),
            ("vtk", "a.vtk"),
            ("vti", "a.vti"),
        ] {
            let folder = dir.join(target);
            std::fs::create_dir_all(&folder).map_err(|e| e.to_string())?;
            let out = folder.join(format!("seed{k}-{file}"));
            write_image(&out, img).map_err(|e| e.to_string())?;
        }
        let tif = dir.join("tiff").join(format!("seed{k}-a.tif"));
        let bytes = std::fs::read(&tif).map_err(|e| e.to_string())?;
        let folder = dir.join("zip");
        std::fs::create_dir_all(&folder).map_err(|e| e.to_string())?;
        for (name, method) in [
            ("deflated", zip::CompressionMethod::Deflated),
            ("stored", zip::CompressionMethod::Stored),
        ] {
            let mut z = zip::ZipWriter::new(Cursor::new(Vec::new()));
            let opts = zip::write::SimpleFileOptions::default().compression_method(method);
            z.start_file("stack.tif", opts).map_err(|e| e.to_string())?;
            std::io::Write::write_all(&mut z, &bytes).map_err(|e| e.to_string())?;
            let zipped = z.finish().map_err(|e| e.to_string())?.into_inner();
            std::fs::write(folder.join(format!("seed{k}-{name}.zip")), zipped)
                .map_err(|e| e.to_string())?;
        }
    }
    // compressed TIFF pages
    {
        use tiff::encoder::{colortype, compression, TiffEncoder};
        let data: Vec<u8> = (0..64u32).map(|i| (i * 5 % 256) as u8).collect();
        let mut buf = Cursor::new(Vec::new());
        {
            let mut enc = TiffEncoder::new(&mut buf).map_err(|e| e.to_string())?;
            for _ in 0..2 {
                enc.write_image_with_compression::<colortype::Gray8, _>(
                    8,
                    8,
                    compression::Lzw,
                    &data,
                )
                .map_err(|e| e.to_string())?;
                enc.write_image_with_compression::<colortype::Gray8, _>(
                    8,
                    8,
                    compression::Deflate::default(),
                    &data,
                )
                .map_err(|e| e.to_string())?;
                enc.write_image_with_compression::<colortype::Gray8, _>(
                    8,
                    8,
                    compression::Packbits,
                    &data,
                )
                .map_err(|e| e.to_string())?;
            }
        }
        std::fs::write(dir.join("tiff").join("compressed.tif"), buf.into_inner())
            .map_err(|e| e.to_string())?;
    }
    let mhd = dir.join("mhd");
    std::fs::create_dir_all(&mhd).map_err(|e| e.to_string())?;
    for (name, text) in [
        (
            "plain.mhd",
            "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n\
             ElementSpacing = 0.005 0.005 0.005\nDimSize = 4 4 4\nElementType = MET_UCHAR\n\
             ElementDataFile = d.raw\n",
        ),
        (
            "short.mhd",
            "NDims = 2\nDimSize = 4 8\nElementType = MET_SHORT\nElementByteOrderMSB = True\n\
             ElementDataFile = d.raw\n",
        ),
        (
            "at_end.mhd",
            "NDims = 3\nDimSize = 2 2 4\nElementType = MET_FLOAT\nHeaderSize = -1\n\
             ElementDataFile = d.raw\n",
        ),
        (
            "zlib.mhd",
            "NDims = 3\nDimSize = 4 4 4\nElementType = MET_CHAR\nCompressedData = True\n\
             ElementNumberOfChannels = 1\nElementDataFile = d.zraw\n",
        ),
        (
            "skip.mhd",
            "NDims = 3\nDimSize = 2 2 2\nElementType = MET_USHORT\nHeaderSize = 48\n\
             ElementDataFile = d.raw\n",
        ),
    ] {
        std::fs::write(mhd.join(name), text).map_err(|e| e.to_string())?;
    }
    let folder = dir.join("checkpoint");
    std::fs::create_dir_all(&folder).map_err(|e| e.to_string())?;
    let scratch = tempfile::tempdir().map_err(|e| e.to_string())?;
    for (name, bytes) in checkpoint_seeds(scratch.path())? {
        std::fs::write(folder.join(name), bytes).map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn usage() -> String {
    format!(
        "usage: fuzz <target> [--seconds S | --iterations N] [--seed K] [--corpus DIR] \
         [--save DIR] [--timeout-ms T]\n       fuzz --write-seeds DIR\n       fuzz --replay TARGET FILE LAYOUT_SEED\ntargets: {}",
        TARGETS.join(", ")
    )
}

fn parse_args(args: &[String]) -> Result<Config, String> {
    let target = args.first().ok_or_else(usage)?.clone();
    let mut cfg = Config {
        save: PathBuf::from("/tmp/poretrap-fuzz"),
        corpus: Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus"),
        target,
        duration: Duration::from_secs(60),
        iterations: u64::MAX,
        seed: 1,
        timeout: Duration::from_secs(2),
    };
    let mut rest = args[1..].iter();
    while let Some(flag) = rest.next() {
        let value = rest
            .next()
            .ok_or_else(|| format!("{flag} needs a value\n{}", usage()))?;
        let number = || {
            value
                .parse::<u64>()
                .map_err(|_| format!("{flag}: expected a whole number, got '{value}'"))
        };
        match flag.as_str() {
            "--seconds" => cfg.duration = Duration::from_secs(number()?),
            "--iterations" => {
                cfg.iterations = number()?;
                cfg.duration = Duration::MAX;
            }
            "--seed" => cfg.seed = number()?,
            "--timeout-ms" => cfg.timeout = Duration::from_millis(number()?),
            "--corpus" => cfg.corpus = PathBuf::from(value),
            "--save" => cfg.save = PathBuf::from(value),
            _ => return Err(format!("unknown option {flag}\n{}", usage())),
        }
    }
    Ok(cfg)
}

/// One saved input (`crash-…-layout<seed>`, `hang-…`) read again, with its outcome and time.
fn replay(args: &[String]) -> Result<String, String> {
    let [target, file, seed] = args else {
        return Err(usage());
    };
    let input = std::fs::read(file).map_err(|e| format!("{file}: {e}"))?;
    let seed: u64 = seed
        .parse()
        .map_err(|_| format!("layout seed: expected a whole number, got '{seed}'"))?;
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    let start = Instant::now();
    let outcome = read_one(target, dir.path(), &input, seed);
    Ok(format!(
        "{outcome} ({:.3} s)",
        start.elapsed().as_secs_f64()
    ))
}

fn main() -> std::process::ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--replay") {
        return match replay(&args[1..]) {
            Ok(line) => {
                println!("{line}");
                std::process::ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                std::process::ExitCode::from(2)
            }
        };
    }
    if args.first().map(String::as_str) == Some("--write-seeds") {
        let Some(dir) = args.get(1) else {
            eprintln!("{}", usage());
            return std::process::ExitCode::from(2);
        };
        return match write_seeds(Path::new(dir)) {
            Ok(()) => std::process::ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                std::process::ExitCode::FAILURE
            }
        };
    }
    let cfg = match parse_args(&args) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("{e}");
            return std::process::ExitCode::from(2);
        }
    };
    quiet_panics();
    match run(&cfg) {
        Ok(r) => {
            for f in &r.findings {
                println!("{f}");
            }
            println!(
                "target {}: {} executions in {:.1} s ({:.0}/s), {} crashes, {} hangs, max RSS \
                 {:.1} MiB, {} distinct outcomes",
                cfg.target,
                r.executions,
                r.elapsed.as_secs_f64(),
                r.executions as f64 / r.elapsed.as_secs_f64().max(1e-9),
                r.crashes,
                r.hangs,
                r.max_rss as f64 / (1 << 20) as f64,
                r.outcomes
            );
            if r.crashes + r.hangs > 0 {
                std::process::ExitCode::FAILURE
            } else {
                std::process::ExitCode::SUCCESS
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::from(2)
        }
    }
}
