//! `poretrap run MANIFEST --out DIR`, and `poretrap run --resume DIR` after an interruption.

use anyhow::{bail, Context};
use poretrap::pipeline::checkpoint::{
    finished_without_checkpoint, request_stop, stop_signal, Interrupted,
};
use poretrap::pipeline::plan::{FlowSolverKind, ParticleSolverKind, Plan};
use poretrap::pipeline::run_folder::{record_terminated, unix_now};
use std::path::PathBuf;
use std::process::ExitCode;

/// Exit status of a run stopped by SIGTERM or SIGINT after writing its checkpoint (EX_TEMPFAIL
/// of sysexits.h: "try again later", i.e. resume).
pub const EXIT_INTERRUPTED: u8 = 75;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The manifest (YAML).
    #[arg(required_unless_present = "resume", conflicts_with = "resume")]
    manifest: Option<PathBuf>,
    /// Output folder: created, or an existing empty one (see --force).
    #[arg(long, required_unless_present = "resume", conflicts_with = "resume")]
    out: Option<PathBuf>,
    /// Run into an output folder that holds files: poretrap's own outputs in it (plan.yaml,
    /// results.json, tables/, vtk/, checkpoints/, ...) are removed first; other files stay.
    #[arg(long, conflicts_with = "resume")]
    force: bool,
    /// Continue the run in this output folder from its last checkpoint (checkpoints/), with
    /// the plan.yaml stored there; without a checkpoint the run starts from the beginning.
    #[arg(long, value_name = "DIR")]
    resume: Option<PathBuf>,
    /// Wall-clock seconds between checkpoints of a coupled run; 0 writes one after every
    /// coupling interval. SIGTERM or SIGINT (Ctrl-C) always writes one at the next interval
    /// boundary and stops.
    #[arg(long, value_name = "SECONDS", default_value_t = 300.0)]
    checkpoint_every: f64,
    /// Override a manifest key for this run, checked as if it were in the file (repeatable):
    /// `--set coupling.pore_volumes=0.2 --set particles.diameter="8 um"`. plan.yaml holds the
    /// result.
    #[arg(long = "set", value_name = "KEY=VALUE", conflicts_with = "resume")]
    set: Vec<String>,
}

/// Runs that write checkpoints (and so stop at an interval boundary on SIGTERM or SIGINT).
fn checkpointable(plan: &Plan) -> bool {
    plan.particles.as_ref().is_some_and(|p| {
        p.solver == ParticleSolverKind::Native && plan.flow.solver == FlowSolverKind::Native
    })
}

extern "C" fn on_stop_signal(signal: libc::c_int) {
    request_stop(signal);
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    poretrap::fault::arm_from_env().map_err(anyhow::Error::msg)?;
    let (loaded, plan_yaml, out) = match &args.resume {
        Some(dir) => {
            if finished_without_checkpoint(dir) {
                bail!(
                    "{}: nothing to resume: the run finished (results.json is there and no checkpoints/ are left)",
                    dir.display()
                );
            }
            let plan = dir.join("plan.yaml");
            let text = std::fs::read_to_string(&plan).with_context(|| {
                format!(
                    "{}: cannot resume: no plan.yaml (is this the --out folder of a run?)",
                    dir.display()
                )
            })?;
            let loaded = poretrap::manifest::from_str(&text, &plan)?;
            (loaded, text, dir.clone())
        }
        None => {
            let manifest = args.manifest.as_ref().context("a manifest is required")?;
            let out = args.out.clone().context("--out is required")?;
            let mut loaded = poretrap::manifest::from_path(manifest)?;
            if !args.set.is_empty() {
                let mut m = loaded.manifest.clone();
                for arg in &args.set {
                    let Some((key, value)) = arg.split_once('=') else {
                        bail!("--set {arg}: expected KEY=VALUE such as coupling.pore_volumes=0.2");
                    };
                    m = poretrap::manifest::overrides::apply(&m, key.trim(), value, manifest)?;
                }
                let plan = poretrap::manifest::validate::validate(&m, manifest)?;
                loaded = poretrap::manifest::Loaded { manifest: m, plan };
            }
            let (loaded, yaml) = poretrap::manifest::for_run(loaded);
            (loaded, yaml, out)
        }
    };
    if args.checkpoint_every.is_nan() || args.checkpoint_every < 0.0 {
        bail!(
            "--checkpoint-every: expected seconds ≥ 0, got {}",
            args.checkpoint_every
        );
    }
    // SIGTERM (a scheduler's time limit, `scancel`) or SIGINT (Ctrl-C): a native coupled run
    // checkpoints at the next coupling interval, then stops (exit 75). Any other run cannot
    // checkpoint: a watcher records the end in status.json and exits 128 + the signal's number
    // at once, after forwarding the signal to the process group of every external solver
    // running (proc::orphan::terminate_all); the kernel's parent-death signal covers a
    // poretrap that is killed outright.
    // SAFETY: the handler does one atomic store, which is async-signal-safe.
    for signal in [libc::SIGTERM, libc::SIGINT] {
        unsafe {
            libc::signal(
                signal,
                on_stop_signal as extern "C" fn(libc::c_int) as libc::sighandler_t,
            );
        }
    }
    if !checkpointable(&loaded.plan) {
        let dir = out.clone();
        let command: Vec<String> = std::env::args().collect();
        let started = unix_now();
        std::thread::spawn(move || loop {
            std::thread::sleep(std::time::Duration::from_millis(50));
            if let Some(signal) = stop_signal() {
                let message = format!("terminated by {signal}; this run cannot checkpoint (only native flow + native particle runs do): start it again");
                if let Err(e) = record_terminated(&dir, &command, started, &message) {
                    eprintln!("note: {e:#}");
                }
                eprintln!("error: {}: {message}", dir.display());
                let (code, sig) = if signal == "SIGINT" {
                    (130, libc::SIGINT)
                } else {
                    (143, libc::SIGTERM)
                };
                // the solvers' whole process groups, not only the direct children that the
                // parent-death signal reaches
                poretrap::proc::orphan::terminate_all(sig);
                std::process::exit(code);
            }
        });
    }
    let options = poretrap::pipeline::run::RunOptions {
        out: out.clone(),
        plan_yaml,
        command: std::env::args().collect(),
        checkpoint_every_s: args.checkpoint_every,
        resume: args.resume.is_some(),
        force: args.force,
    };
    let results = match poretrap::pipeline::run::run(&loaded.plan, &options) {
        Ok(r) => r,
        Err(e) if e.chain().any(|c| c.is::<Interrupted>()) => {
            eprintln!("{e:#}");
            return Ok(ExitCode::from(EXIT_INTERRUPTED));
        }
        Err(e) => return Err(e),
    };
    if let Some(t) = results.segmentation_threshold {
        println!(
            "segmented at grey threshold {t}: porosity {:.5} (connected {:.5})",
            results.porosity, results.connected_porosity
        );
    }
    for k in &results.permeability_by_axis {
        println!("k_{} = {:.6e} m2 = {:.2} mD", k.axis, k.k_m2, k.k_md);
    }
    if let Some(f) = &results.filtration {
        let m = &f.mechanisms;
        println!(
            "particles: injected {}, exited {}, retained {} (straining {}, bridging {}, deposition {}), in flight {}",
            f.injected, f.exited, f.retained, m.straining, m.bridging, m.deposition, f.in_flight
        );
    }
    for line in results.checks.iter().flat_map(|c| c.lines()) {
        println!("{line}");
    }
    println!("results in {}", out.join("results.json").display());
    Ok(ExitCode::SUCCESS)
}
