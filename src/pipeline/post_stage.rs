//! Post-processing of a run folder from its records (sample.json, events.csv,
//! tables/intervals.csv): tables, plots, captures VTK, report.md, and the `filtration` section
//! of results.json. `poretrap run` ends with this and `poretrap post RUN_DIR` calls it alone.

use super::output::{write_atomic, write_json};
use crate::post::analysis::{analyse, Analysis, Filtration, PostSettings};
use crate::post::charts::run_charts;
use crate::post::plots::{render_png, render_svg};
use crate::post::records::{
    self, events_from_reader, intervals_from_reader, EventRow, FateRecord, IntervalRow,
};
use crate::post::report::report_markdown;
use crate::post::sample::SampleInfo;
use crate::post::vtk_polydata::{points, to_vtp_bytes, PointArray};
use anyhow::{bail, Context, Result};
use std::path::Path;

/// sample.json of a run folder.
pub const SAMPLE_FILE: &str = "sample.json";

/// `poretrap post`: post-process the run in `dir`, write its outputs and put the filtration
/// section into results.json.
pub fn post_process(dir: &Path, settings: &PostSettings) -> Result<Filtration> {
    let filtration = post_outputs(dir, settings)?;
    merge_results(dir, &filtration)?;
    Ok(filtration)
}

/// Post-process the run in `dir` and write tables, plots, vtk/captures.vtp and report.md;
/// returns the filtration section of results.json (`poretrap run` writes it itself).
pub fn post_outputs(dir: &Path, settings: &PostSettings) -> Result<Filtration> {
    let (sample, events, intervals) = read_records(dir)?;
    let analysis = analyse(&events, &intervals, &sample, settings);
    write_tables(dir, &analysis)?;
    let charts = run_charts(&analysis, &sample);
    let mut drawn = Vec::new();
    let mut skipped: Vec<(&str, String)> = charts
        .skipped
        .iter()
        .map(|(n, w)| (*n, w.clone()))
        .collect();
    for (name, chart) in &charts.charts {
        match (render_svg(chart), render_png(chart)) {
            (Ok(svg), Ok(png)) => {
                write_atomic(
                    &dir.join("plots").join(format!("{name}.svg")),
                    svg.as_bytes(),
                )?;
                write_atomic(&dir.join("plots").join(format!("{name}.png")), &png)?;
                drawn.push(*name);
            }
            (Err(e), _) | (_, Err(e)) => skipped.push((name, e.to_string())),
        }
    }
    write_captures(dir, &events)?;
    let report = report_markdown(&analysis, &sample, &drawn, &skipped);
    write_atomic(&dir.join("report.md"), report.as_bytes())?;
    Ok(analysis.filtration)
}

/// The records of the run in `dir`: sample.json, events.csv (cut back to the interval table's
/// last time when an interrupted run left it one interval ahead) and tables/intervals.csv,
/// checked against each other.
pub fn read_records(dir: &Path) -> Result<(SampleInfo, Vec<EventRow>, Vec<IntervalRow>)> {
    let shown = |name: &str| dir.join(name).display().to_string();
    let sample_path = dir.join(SAMPLE_FILE);
    let file = std::fs::File::open(&sample_path).with_context(|| {
        format!(
            "{}: cannot read the sample description of the run (written when particles start; is this a run folder of a run with particles?)",
            sample_path.display()
        )
    })?;
    let sample = SampleInfo::from_reader(file, &shown(SAMPLE_FILE)).map_err(anyhow::Error::msg)?;
    check_same_plan(dir, &sample)?;
    let events = records::from_path(&dir.join("events.csv"), &shown("events.csv"), |f, s| {
        events_from_reader(f, s)
    })?;
    let intervals_name = "tables/intervals.csv";
    let intervals =
        records::from_path(&dir.join(intervals_name), &shown(intervals_name), |f, s| {
            intervals_from_reader(f, s)
        })?;
    let last = *intervals.last().expect("at least one row");
    // An interrupted run may have stopped between rewriting events.csv and the interval table:
    // events.csv is then one interval ahead, and is cut back to the table's last time.
    let events = if events.len() as u64 > last.injected {
        records::up_to(events, last.time_s)
    } else {
        events
    };
    if events.len() as u64 != last.injected {
        bail!(
            "{}: {} particle rows, but the last row of {} counts {} injected: one of the two files is incomplete",
            shown("events.csv"),
            events.len(),
            shown(intervals_name),
            last.injected
        );
    }
    Ok((sample, events, intervals))
}

/// The records must be those of the plan.yaml beside them (a folder that mixes two runs is
/// refused, not merged).
fn check_same_plan(dir: &Path, sample: &SampleInfo) -> Result<()> {
    let plan = dir.join("plan.yaml");
    let (Some(recorded), Ok(bytes)) = (&sample.plan_sha256, std::fs::read(&plan)) else {
        return Ok(());
    };
    let here = super::checkpoint::sha256_hex(&bytes);
    if *recorded != here {
        bail!(
            "{}: the records (sample.json, events.csv, tables/intervals.csv) were written by a run of another plan.yaml (sha256 {recorded}; {} has sha256 {here}): the folder mixes two runs; run again into a new folder or with --force",
            dir.display(),
            plan.display()
        );
    }
    Ok(())
}

/// results.json gets (or replaces) its `filtration` section; a run folder without results.json
/// (an interrupted run) gets one holding the name and that section.
fn merge_results(dir: &Path, filtration: &Filtration) -> Result<()> {
    let path = dir.join("results.json");
    let mut value = match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str::<serde_json::Value>(&text)
            .with_context(|| format!("{}: not valid JSON", path.display()))?,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => serde_json::json!({
            "note": "written by `poretrap post` from the records of a run that did not finish"
        }),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    let Some(obj) = value.as_object_mut() else {
        bail!("{}: expected a JSON object", path.display());
    };
    let mut section = serde_json::to_value(filtration)?;
    // What the particle solver spent is not in the records: keep what the run wrote.
    for key in ["work", "particle_solver", "exchange", "checks"] {
        if let Some(v) = obj.get("filtration").and_then(|f| f.get(key)).cloned() {
            section[key] = v;
        }
    }
    obj.insert("filtration".into(), section);
    write_json(&path, &value)
}

fn csv<T>(header: &str, rows: &[T], row: impl Fn(&T) -> String) -> String {
    let mut s = format!("{header}\n");
    for r in rows {
        s.push_str(&row(r));
        s.push('\n');
    }
    s
}

fn opt(v: Option<f64>) -> String {
    v.map(|v| format!("{v:e}")).unwrap_or_default()
}

fn write_tables(dir: &Path, a: &Analysis) -> Result<()> {
    let t = dir.join("tables");
    let f = &a.filtration;
    let files = [
        (
            "effluent.csv",
            csv(
                "pv_from,pv_to,injected,exited_outlet,c_out_over_c_in",
                &a.effluent,
                |b| format!("{:.6},{:.6},{},{},{}", b.pv_from, b.pv_to, b.injected, b.exited, opt(b.ratio)),
            ),
        ),
        (
            "retention_profile.csv",
            csv(
                "x_from_m,x_to_m,retained,straining,bridging,deposition,sigma",
                &a.profile,
                |s| {
                    format!(
                        "{:e},{:e},{},{},{},{},{:e}",
                        s.x_from, s.x_to, s.retained, s.straining, s.bridging, s.deposition, s.sigma
                    )
                },
            ),
        ),
        (
            "lambda_windows.csv",
            csv(
                "pv_from,pv_to,decided,decided_fraction,exited_outlet,sigma,lambda_per_m,low,high,note",
                &f.lambda.lambda_of_sigma.table,
                |w| {
                    format!(
                        "{:.6},{:.6},{},{:.4},{},{:e},{},{},{},{}",
                        w.pv_from,
                        w.pv_to,
                        w.decided,
                        w.decided_fraction,
                        w.exited,
                        w.sigma,
                        opt(w.lambda_per_m),
                        opt(w.low),
                        opt(w.high),
                        w.note.as_deref().unwrap_or("").replace(',', ";")
                    )
                },
            ),
        ),
        (
            "rate_check.csv",
            csv(
                "time_s,pore_volumes,sigma,c_mean,particle_travel_m,measured_dsigma_dt,lambda_times_particle_flux",
                &a.rates,
                |r| {
                    format!(
                        "{:e},{:.6},{:e},{:e},{:e},{:e},{}",
                        r.time_s,
                        r.pore_volumes,
                        r.sigma,
                        r.c_mean,
                        r.particle_travel_m,
                        r.measured_dsigma_dt,
                        opt(r.predicted_dsigma_dt)
                    )
                },
            ),
        ),
        (
            "permeability.csv",
            csv(
                "time_s,pore_volumes,retained,sigma,sigma_painted,k_over_k0",
                &f.lambda.beta.table,
                |p| {
                    format!(
                        "{:e},{:.6},{},{:e},{:e},{:.8}",
                        p.time_s, p.pore_volumes, p.retained, p.sigma, p.sigma_painted, p.k_over_k0
                    )
                },
            ),
        ),
    ];
    for (name, text) in files {
        write_atomic(&t.join(name), text.as_bytes())?;
    }
    if let Some(r) = &a.core {
        let rows: Vec<usize> = (0..r.pore_volumes.len()).collect();
        let text = csv(
            "pore_volumes,c_out_over_c0,impedance,retained_per_area_m",
            &rows,
            |&i| {
                format!(
                    "{:.6},{:e},{:.8},{:e}",
                    r.pore_volumes[i], r.effluent_ratio[i], r.impedance[i], r.retained_history[i]
                )
            },
        );
        write_atomic(&t.join("core_prediction.csv"), text.as_bytes())?;
    }
    Ok(())
}

/// vtk/captures.vtp: where each particle that left or was retained ended, with its diameter,
/// fate (1 retained, 2 exited) and mechanism (1 straining, 2 bridging, 3 deposition, 0 none).
fn write_captures(dir: &Path, events: &[records::EventRow]) -> Result<()> {
    let mut pos = Vec::new();
    let (mut d, mut state, mut mech, mut time) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for e in events {
        let (p, t, s, m) = match e.fate {
            FateRecord::Retained {
                position,
                time,
                mechanism,
            } => (
                position,
                time,
                1.0,
                super::particle_frames::mechanism_code(mechanism),
            ),
            FateRecord::Exited { position, time } => (position, time, 2.0, 0.0),
            FateRecord::InFlight => continue,
        };
        pos.push(p);
        d.push(e.diameter as f32);
        state.push(s);
        mech.push(m);
        time.push(t as f32);
    }
    let arrays = vec![
        PointArray {
            name: "diameter".into(),
            components: 1,
            values: d,
        },
        PointArray {
            name: "state".into(),
            components: 1,
            values: state,
        },
        PointArray {
            name: "mechanism".into(),
            components: 1,
            values: mech,
        },
        PointArray {
            name: "time".into(),
            components: 1,
            values: time,
        },
    ];
    let vtk = points(
        "poretrap final fates: state 1 retained 2 exited; mechanism 1 straining 2 bridging 3 deposition; m, s",
        &pos,
        arrays,
    );
    let bytes = to_vtp_bytes(vtk).context("encoding vtk/captures.vtp")?;
    write_atomic(&dir.join("vtk").join("captures.vtp"), &bytes)
}
