//! The scripts of an exported case: `run.sh` (the poretrap commands, runnable by hand from
//! wherever the folder is), `job.sbatch` (one SLURM job around it) and, for sweeps,
//! `sweep.sbatch` (a job array mapping SLURM_ARRAY_TASK_ID to the variant folders).
//! Pure text; every value says where it came from.

use super::{JobResources, JobSpec};

/// Seconds before the time limit at which SLURM sends SIGTERM (poretrap then checkpoints at
/// the next coupling interval and stops; SLURM's own SIGTERM at the limit leaves only KillWait,
/// 30 s by default, before SIGKILL).
pub const SIGNAL_LEAD_S: u32 = 120;

fn describe(v: &JobSpec) -> String {
    match &v.variant {
        None => String::new(),
        Some((folder, values)) => {
            let set: Vec<String> = values.iter().map(|(k, x)| format!("{k}={x}")).collect();
            format!(" (variant {folder}: {})", set.join(", "))
        }
    }
}

/// run.sh of one case folder.
pub fn run_script(v: &JobSpec) -> String {
    let r = &v.resources;
    let mut s = String::new();
    s += "#!/bin/bash\n";
    s += &format!("# poretrap run of \"{}\"{}.\n", v.name, describe(v));
    s += &format!(
        "# Written by poretrap {} (`poretrap export`). Everything is relative to this folder, so it\n",
        env!("CARGO_PKG_VERSION")
    );
    s += "# runs wherever the folder is copied: ./run.sh by hand, or through job.sbatch.\n";
    s += "# Results: run/ (results.json, events.csv, tables/, vtk/); checkpoints: run/checkpoints/.\n";
    s += "set -uo pipefail\ncd \"$(dirname \"${BASH_SOURCE[0]}\")\" || exit 1\n\n";
    if !r.modules.is_empty() || !r.env.is_empty() {
        s += "# Environment: the manifest's hpc.modules and hpc.env.\n";
        for m in &r.modules {
            s += &format!("module load {m}\n");
        }
        for line in &r.env {
            s += &format!("{line}\n");
        }
        s += "\n";
    }
    s += "# The poretrap binary: $PORETRAP when set, else the one on PATH.\n";
    s += "PORETRAP=${PORETRAP:-poretrap}\n";
    s += &format!(
        "# Threads of the native solvers (hpc.cpus_per_task = {0}); the native path gives the same\n\
         # numbers for the same thread count, so a resumed or repeated run keeps it.\n\
         export RAYON_NUM_THREADS=${{RAYON_NUM_THREADS:-{0}}}\n\n",
        r.cpus_per_task
    );
    if !v.openfoam_cases.is_empty() {
        s += "# OpenFOAM (flow.solver: openfoam): poretrap writes the case into run/cases/ and runs\n";
        s += "# blockMesh, subsetMesh and simpleFoam itself";
        if v.processes > 1 {
            s += &format!(
                ", decomposed: decomposePar, then\n# `mpirun -np {} simpleFoam -parallel` (flow.processes) inside this job's allocation\n# (Open MPI takes the hosts from SLURM), and reconstructPar",
                v.processes
            );
        }
        s += &format!(
            ".\n# The same case, ready to rerun by hand (./Allrun), is in {}.\n",
            v.openfoam_cases.join(" ")
        );
        s += "# Debian's OpenFOAM v1912 needs only WM_PROJECT_DIR.\n";
        s += "export WM_PROJECT_DIR=${WM_PROJECT_DIR:-/usr/share/openfoam}\n\n";
    }
    s += &format!(
        "# SLURM sends SIGTERM {SIGNAL_LEAD_S} s before the time limit (job.sbatch: --signal); pass it on to\n\
         # poretrap, which writes a checkpoint at the next coupling interval and exits with status 75.\n"
    );
    s += "child=\n";
    s += "trap '[ -n \"$child\" ] && kill -TERM \"$child\" 2>/dev/null' TERM\n";
    s += "run_poretrap() {\n";
    s += "  \"$PORETRAP\" \"$@\" &\n  child=$!\n  wait \"$child\"\n  local status=$?\n";
    s += "  # wait returns early when the trap fired: wait for poretrap's own exit status\n";
    s += "  while kill -0 \"$child\" 2>/dev/null; do\n    wait \"$child\"\n    status=$?\n  done\n";
    s += "  child=\n  return \"$status\"\n}\n\n";
    s += "if [ -d run/checkpoints ]; then\n";
    s += "  # an earlier job stopped at its time limit or was killed: continue from its checkpoint\n";
    s += "  run_poretrap run --resume run\nelse\n";
    s += "  # a first job, or one that failed before its first checkpoint: this job owns run/\n";
    s += "  run_poretrap run plan.yaml --out run --force\nfi\nstatus=$?\n";
    s += "if [ \"$status\" = 75 ]; then\n";
    s += "  echo \"poretrap stopped at a checkpoint; submit again (sbatch job.sbatch) to continue\" >&2\nfi\n";
    s += "exit \"$status\"\n";
    s
}

fn resource_lines(r: &JobResources, tasks_note: &str) -> String {
    let mut s = String::new();
    let pad = |line: String, note: &str| format!("{line:<34}# {note}\n");
    s += &pad(
        format!("#SBATCH --nodes={}", r.nodes),
        "hpc.nodes (default 1)",
    );
    s += &pad(format!("#SBATCH --ntasks={}", r.tasks), tasks_note);
    s += &pad(
        format!("#SBATCH --cpus-per-task={}", r.cpus_per_task),
        "hpc.cpus_per_task: threads of the native solvers (default 1)",
    );
    s += &pad(
        format!("#SBATCH --time={}", r.time),
        "hpc.time (default 01:00:00)",
    );
    match &r.partition {
        Some(p) => s += &pad(format!("#SBATCH --partition={p}"), "hpc.partition"),
        None => s += "# (no --partition: hpc.partition unset, the cluster's default partition)\n",
    }
    match &r.account {
        Some(a) => s += &pad(format!("#SBATCH --account={a}"), "hpc.account"),
        None => s += "# (no --account: hpc.account unset, the user's default account)\n",
    }
    s += &pad(
        format!("#SBATCH --signal=B:TERM@{SIGNAL_LEAD_S}"),
        "SIGTERM to run.sh before the limit: checkpoint + stop",
    );
    s
}

fn tasks_note(processes: usize) -> String {
    format!("hpc.tasks (default flow.processes = {processes}: MPI ranks)")
}

fn job_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// job.sbatch of one case folder.
pub fn job_script(v: &JobSpec) -> String {
    let mut s = String::new();
    s += "#!/bin/bash\n";
    s += &format!(
        "# SLURM job: poretrap run of \"{}\"{}.\n",
        v.name,
        describe(v)
    );
    s += "# Submit from this folder: `sbatch job.sbatch` (the job starts in the submit folder).\n";
    s += &format!(
        "# Written by poretrap {}; resources from the manifest's hpc section (see plan.yaml).\n",
        env!("CARGO_PKG_VERSION")
    );
    let name = match &v.variant {
        None => job_name(&v.name),
        Some((folder, _)) => format!("{}-{folder}", job_name(&v.name)),
    };
    s += &format!(
        "{:<34}# the manifest's name\n",
        format!("#SBATCH --job-name={name}")
    );
    s += &resource_lines(&v.resources, &tasks_note(v.processes));
    s += &format!("{:<34}# in this folder\n", "#SBATCH --output=slurm-%j.out");
    s += "\nexec bash ./run.sh\n";
    s
}

/// sweep.sbatch: the job array over every variant folder.
pub fn array_script(name: &str, variants: &[JobSpec], sets: &[(String, Vec<String>)]) -> String {
    let mut s = String::new();
    let n = variants.len();
    s += "#!/bin/bash\n";
    s += &format!(
        "# SLURM job array over the {n} variants of the poretrap sweep \"{name}\": one task per variant\n"
    );
    s +=
        "# folder (task i runs v<i>/run.sh, i zero-padded to 3 digits; variants.tsv lists them).\n";
    s +=
        "# Submit from this folder: `sbatch sweep.sbatch`; then `poretrap collect .` gathers the\n";
    s += "# results (or chain it: sbatch --dependency=afterany:<job id> --wrap 'poretrap collect .').\n";
    s += &format!(
        "# Written by poretrap {}. Swept (--set):\n",
        env!("CARGO_PKG_VERSION")
    );
    for (k, vals) in sets {
        s += &format!("#   {k} = {}\n", vals.join(", "));
    }
    // Every task gets the largest request among the variants (a swept key may change them).
    let mut r = variants[0].resources.clone();
    let mut processes = variants[0].processes;
    for v in variants {
        r.nodes = r.nodes.max(v.resources.nodes);
        r.tasks = r.tasks.max(v.resources.tasks);
        r.cpus_per_task = r.cpus_per_task.max(v.resources.cpus_per_task);
        processes = processes.max(v.processes);
    }
    s += &format!(
        "{:<34}# the manifest's name\n",
        format!("#SBATCH --job-name={}", job_name(name))
    );
    s += &format!(
        "{:<34}# one task per variant, v000 .. v{:03}\n",
        format!("#SBATCH --array=0-{}", n - 1),
        n - 1
    );
    s += &resource_lines(&r, &tasks_note(processes));
    s += &format!(
        "{:<34}# in this folder (%A job, %a task)\n",
        "#SBATCH --output=slurm-%A_%a.out"
    );
    s += "\nvariant=$(printf 'v%03d' \"${SLURM_ARRAY_TASK_ID:?submit with sbatch: a job array task}\")\n";
    s += "exec bash \"./$variant/run.sh\"\n";
    s
}

/// variants.tsv: index, folder and the swept values.
pub fn variants_table(variants: &[JobSpec], sets: &[(String, Vec<String>)]) -> String {
    let mut s = String::from("index\tfolder");
    for (k, _) in sets {
        s += &format!("\t{k}");
    }
    s += "\n";
    for (i, v) in variants.iter().enumerate() {
        if let Some((folder, values)) = &v.variant {
            s += &format!("{i}\t{folder}");
            for (_, x) in values {
                s += &format!("\t{x}");
            }
            s += "\n";
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(processes: usize) -> JobSpec {
        JobSpec {
            name: "berea crop".into(),
            variant: None,
            resources: JobResources {
                nodes: 1,
                tasks: processes as u32,
                cpus_per_task: 2,
                time: "02:00:00".into(),
                partition: None,
                account: Some("geo".into()),
                modules: vec!["openmpi/4.1".into()],
                env: vec![],
            },
            processes,
            openfoam_cases: if processes > 1 {
                vec!["openfoam_x/".into()]
            } else {
                vec![]
            },
        }
    }

    #[test]
    fn a_decomposed_openfoam_job_asks_for_its_ranks_and_says_how_they_run() {
        let job = job_script(&spec(4));
        for line in [
            "#SBATCH --job-name=berea_crop     # the manifest's name",
            "#SBATCH --ntasks=4                # hpc.tasks (default flow.processes = 4: MPI ranks)",
            "#SBATCH --cpus-per-task=2         # hpc.cpus_per_task: threads of the native solvers (default 1)",
            "#SBATCH --account=geo             # hpc.account",
            "# (no --partition: hpc.partition unset, the cluster's default partition)",
            "exec bash ./run.sh",
        ] {
            assert!(job.lines().any(|l| l == line), "no {line:?} in\n{job}");
        }
        let run = run_script(&spec(4));
        assert!(run.contains("\nmodule load openmpi/4.1\n"), "{run}");
        assert!(
            run.contains("# `mpirun -np 4 simpleFoam -parallel` (flow.processes)"),
            "{run}"
        );
        assert!(run.contains("is in openfoam_x/."), "{run}");
        assert!(run.contains("export RAYON_NUM_THREADS=${RAYON_NUM_THREADS:-2}\n"));
        let native = run_script(&spec(1));
        assert!(!native.contains("OpenFOAM"), "{native}");
    }
}
