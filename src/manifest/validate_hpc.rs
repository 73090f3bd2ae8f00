//! The `hpc` section into the job resources of [`crate::hpc::JobResources`].

use super::raw_hpc::HpcSection;
use crate::hpc::JobResources;

/// Check the section; `processes` (flow.processes) is the default task count.
pub fn validate_hpc(hpc: Option<&HpcSection>, processes: usize) -> Result<JobResources, String> {
    let default = HpcSection::default();
    let h = hpc.unwrap_or(&default);
    let positive = |key: &str, v: Option<u32>, d: u32| -> Result<u32, String> {
        match v {
            Some(0) => Err(format!("hpc.{key}: expected a positive count, got 0")),
            Some(n) => Ok(n),
            None => Ok(d),
        }
    };
    let nodes = positive("nodes", h.nodes, 1)?;
    let tasks = positive("tasks", h.tasks, processes.max(1) as u32)?;
    let cpus_per_task = positive("cpus_per_task", h.cpus_per_task, 1)?;
    if (tasks as usize) < processes {
        return Err(format!(
            "hpc.tasks: {tasks} tasks cannot run flow.processes = {processes} MPI ranks; set hpc.tasks to at least {processes}"
        ));
    }
    let time = h.time.clone().unwrap_or_else(|| "01:00:00".into());
    if !is_slurm_time(&time) {
        return Err(format!(
            "hpc.time: expected a SLURM time limit such as '30', '02:00:00' or '1-12:00:00', got '{time}'"
        ));
    }
    for (key, v) in [("partition", &h.partition), ("account", &h.account)] {
        if let Some(v) = v {
            if v.is_empty() || v.chars().any(|c| c.is_whitespace() || c == '#') {
                return Err(format!(
                    "hpc.{key}: expected a name without spaces, got '{v}'"
                ));
            }
        }
    }
    for (i, m) in h.modules.iter().enumerate() {
        if m.trim().is_empty() || m.contains(['\n', ';', '&', '|']) {
            return Err(format!(
                "hpc.modules[{i}]: expected a module name such as 'openmpi/4.1', got '{m}'"
            ));
        }
    }
    for (i, line) in h.env.iter().enumerate() {
        if line.contains('\n') {
            return Err(format!(
                "hpc.env[{i}]: expected one shell line, got several"
            ));
        }
    }
    Ok(JobResources {
        nodes,
        tasks,
        cpus_per_task,
        time,
        partition: h.partition.clone(),
        account: h.account.clone(),
        modules: h.modules.clone(),
        env: h.env.clone(),
    })
}

/// SLURM's time formats: M, M:S, H:M:S, D-H, D-H:M, D-H:M:S (digits only).
fn is_slurm_time(t: &str) -> bool {
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, t),
    };
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    if days.is_some_and(|d| !digits(d)) {
        return false;
    }
    let parts: Vec<&str> = rest.split(':').collect();
    parts.len() <= 3 && parts.iter().all(|p| digits(p))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_follow_flow_processes_and_bad_values_name_the_key() {
        let r = validate_hpc(None, 4).unwrap();
        assert_eq!((r.nodes, r.tasks, r.time.as_str()), (1, 4, "01:00:00"));
        let h = HpcSection {
            tasks: Some(2),
            ..Default::default()
        };
        assert_eq!(
            validate_hpc(Some(&h), 4).unwrap_err(),
            "hpc.tasks: 2 tasks cannot run flow.processes = 4 MPI ranks; set hpc.tasks to at least 4"
        );
        let h = HpcSection {
            time: Some("2 h".into()),
            ..Default::default()
        };
        assert_eq!(
            validate_hpc(Some(&h), 1).unwrap_err(),
            "hpc.time: expected a SLURM time limit such as '30', '02:00:00' or '1-12:00:00', got '2 h'"
        );
        for ok in ["30", "02:00:00", "1-12:00:00", "1-12", "10:00"] {
            assert!(is_slurm_time(ok), "{ok}");
        }
    }
}
