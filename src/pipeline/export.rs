//! `poretrap export`: self-contained case folders (plan.yaml, the image copied in, OpenFOAM
//! cases where OpenFOAM runs, run.sh, job.sbatch), a job array for sweeps; and
//! `poretrap collect`, which gathers their results into one table. Scripts come from `hpc`.

use super::flow_stage::{case_spec, openfoam_case_dir};
use super::load::load_pore_mask;
use super::output::{write_atomic, write_json};
use super::plan::{FlowDrive, FlowSolverKind, Plan};
use crate::foam::case::{write_case, DEBIAN_WM_PROJECT_DIR};
use crate::hpc::collect::{self, Row, Table};
use crate::hpc::{slurm, variant_folder, JobSpec};
use crate::image::mhd::{parse_mhd_header, MhdDataFile};
use crate::image::pore_space::PoreSpace;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One run of an export: the swept values, its checked plan, and its plan.yaml text.
#[derive(Clone, Debug)]
pub struct Variant {
    pub index: usize,
    /// (dotted key, value as written) per swept key; empty for a single export.
    pub values: Vec<(String, String)>,
    /// Paths resolve to the original files (what export copies).
    pub plan: Plan,
    /// The variant's plan.yaml: the image named `image/<file>` inside the variant folder.
    pub plan_yaml: String,
}

/// variant.json in each folder of a sweep (read back by collect).
#[derive(Serialize, Deserialize)]
struct VariantFile {
    index: usize,
    folder: String,
    /// [key, value] pairs in --set order.
    set: Vec<(String, String)>,
}

/// Write the folders of `variants` into `to`: `to` itself for a single run, `to/v000`, ... and
/// `to/sweep.sbatch` + `to/variants.tsv` for a sweep. Returns the folders written.
pub fn export(
    variants: &[Variant],
    sets: &[(String, Vec<String>)],
    to: &Path,
) -> Result<Vec<PathBuf>> {
    let sweep = !sets.is_empty();
    let mut folders = Vec::new();
    let mut jobs = Vec::new();
    for v in variants {
        let dir = if sweep {
            to.join(variant_folder(v.index))
        } else {
            to.to_path_buf()
        };
        let job = write_case_folder(&dir, v, sweep)
            .with_context(|| format!("export: writing {}", dir.display()))?;
        jobs.push(job);
        folders.push(dir);
    }
    if sweep {
        let name = &variants[0].plan.name;
        write_script(
            &to.join("sweep.sbatch"),
            &slurm::array_script(name, &jobs, sets),
        )?;
        write_atomic(
            &to.join("variants.tsv"),
            slurm::variants_table(&jobs, sets).as_bytes(),
        )?;
    }
    Ok(folders)
}

fn write_script(path: &Path, text: &str) -> Result<()> {
    use std::os::unix::fs::PermissionsExt;
    write_atomic(path, text.as_bytes())?;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755))
        .with_context(|| format!("making {} executable", path.display()))
}

fn write_case_folder(dir: &Path, v: &Variant, sweep: bool) -> Result<JobSpec> {
    let plan = &v.plan;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    write_atomic(&dir.join("plan.yaml"), v.plan_yaml.as_bytes())?;
    copy_image(&plan.image.path, &dir.join("image"))?;
    let mut openfoam_cases = Vec::new();
    if plan.flow.solver == FlowSolverKind::OpenFoam {
        let FlowDrive::PressureDrop(dp) = plan.flow.drive else {
            bail!("flow.body_force: the OpenFOAM route is driven by a pressure drop");
        };
        let mask = load_pore_mask(&plan.image)?.mask;
        for &axis in &plan.flow.axes {
            let space = PoreSpace::analyse(&mask, axis).context("flow.axis")?;
            let spec = case_spec(&plan.flow, axis, dp, PathBuf::from(DEBIAN_WM_PROJECT_DIR))?;
            // the same folder name as in a run's cases/ (openfoam_<axis>, openfoam_gmsh_<axis>)
            let case = openfoam_case_dir(Path::new("cases"), plan.flow.mesh, axis);
            write_case(&dir.join(&case), &space.fluid, &spec)
                .with_context(|| format!("writing the OpenFOAM case {}", case.display()))?;
            openfoam_cases.push(format!("{}/", case.display()));
        }
    }
    let job = JobSpec {
        name: plan.name.clone(),
        variant: sweep.then(|| (variant_folder(v.index), v.values.clone())),
        resources: plan.hpc.clone(),
        processes: plan.flow.processes,
        openfoam_cases,
    };
    write_script(&dir.join("run.sh"), &slurm::run_script(&job))?;
    write_script(&dir.join("job.sbatch"), &slurm::job_script(&job))?;
    if sweep {
        write_json(
            &dir.join("variant.json"),
            &VariantFile {
                index: v.index,
                folder: variant_folder(v.index),
                set: v.values.clone(),
            },
        )?;
    }
    Ok(job)
}

/// Copy (hard-link when possible) the image file and, for a MetaImage header, its data file
/// into `dest` (a folder).
fn copy_image(path: &Path, dest: &Path) -> Result<()> {
    std::fs::create_dir_all(dest).with_context(|| format!("creating {}", dest.display()))?;
    let mut files = vec![path.to_path_buf()];
    let lower = path.to_string_lossy().to_ascii_lowercase();
    if lower.ends_with(".mhd") || lower.ends_with(".mha") {
        let mut head = vec![0u8; 1 << 16];
        let n = {
            use std::io::Read;
            let mut f =
                std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
            f.read(&mut head)
                .with_context(|| format!("reading {}", path.display()))?
        };
        let text = String::from_utf8_lossy(&head[..n]);
        let header = parse_mhd_header(&text, &path.display().to_string())?;
        if let MhdDataFile::File(name) = header.data_file {
            if Path::new(&name).is_absolute() {
                bail!(
                    "{}: ElementDataFile '{name}' is an absolute path: the exported folder could not be moved; make it relative to the header",
                    path.display()
                );
            }
            files.push(path.parent().unwrap_or(Path::new(".")).join(name));
        }
    }
    for f in files {
        let name = f.file_name().context("image file name")?;
        let target = dest.join(name);
        if target.exists() {
            std::fs::remove_file(&target)
                .with_context(|| format!("replacing {}", target.display()))?;
        }
        if std::fs::hard_link(&f, &target).is_err() {
            std::fs::copy(&f, &target)
                .with_context(|| format!("copying {} to {}", f.display(), target.display()))?;
        }
    }
    Ok(())
}

/// Gather `<variant>/run/results.json` of an export into `dir/collected.csv` and
/// `dir/collected.json`; returns the table.
pub fn collect(dir: &Path) -> Result<Table> {
    let mut rows = Vec::new();
    if dir.join("variants.tsv").exists() {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
            .with_context(|| format!("reading {}", dir.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.join("variant.json").is_file())
            .collect();
        entries.sort();
        for folder in entries {
            let file = folder.join("variant.json");
            let text = std::fs::read_to_string(&file)
                .with_context(|| format!("reading {}", file.display()))?;
            let v: VariantFile = serde_json::from_str(&text)
                .with_context(|| format!("{}: not a variant description", file.display()))?;
            rows.push(Row {
                folder: v.folder,
                values: v.set,
                results: read_results(&folder)?,
            });
        }
    } else if dir.join("plan.yaml").exists() {
        rows.push(Row {
            folder: ".".into(),
            values: Vec::new(),
            results: read_results(dir)?,
        });
    } else {
        bail!(
            "{}: not an exported folder (no variants.tsv or plan.yaml); collect reads what `poretrap export` wrote",
            dir.display()
        );
    }
    if rows.is_empty() {
        bail!("{}: variants.tsv lists no variant folders", dir.display());
    }
    let table = collect::table(&rows);
    write_atomic(
        &dir.join("collected.csv"),
        collect::to_csv(&table).as_bytes(),
    )?;
    write_json(&dir.join("collected.json"), &collect::to_json(&rows))?;
    Ok(table)
}

fn read_results(folder: &Path) -> Result<Option<serde_json::Value>> {
    let file = folder.join("run/results.json");
    if !file.exists() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(&file).with_context(|| format!("reading {}", file.display()))?;
    let v = serde_json::from_str(&text).with_context(|| format!("{}: not JSON", file.display()))?;
    Ok(Some(v))
}
