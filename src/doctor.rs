//! `poretrap doctor`: which external solvers are installed, where, and which versions.

use crate::proc::probe::{find_on_path, first_version, run_probe};
use serde::Serialize;
use std::path::PathBuf;
use std::time::Duration;

/// One external tool as found on this machine.
#[derive(Debug, Clone, Serialize)]
pub struct ToolReport {
    /// What poretrap uses it for.
    pub role: &'static str,
    pub program: &'static str,
    pub path: Option<PathBuf>,
    pub version: Option<String>,
    /// Debian package that provides it (../shared/SOLVERS.md).
    pub debian_package: &'static str,
}

struct ToolSpec {
    role: &'static str,
    program: &'static str,
    args: &'static [&'static str],
    debian_package: &'static str,
}

const TOOLS: &[ToolSpec] = &[
    ToolSpec {
        role: "OpenFOAM flow solver",
        program: "simpleFoam",
        args: &["-help"],
        debian_package: "openfoam",
    },
    ToolSpec {
        role: "OpenFOAM block mesher",
        program: "blockMesh",
        args: &["-help"],
        debian_package: "openfoam",
    },
    ToolSpec {
        role: "tetrahedral mesher",
        program: "gmsh",
        args: &["--version"],
        debian_package: "gmsh",
    },
    ToolSpec {
        role: "DEM particle solver",
        program: "liggghts",
        // LIGGGHTS opens log.liggghts in the working directory before it reads `-h`, unless
        // told otherwise first.
        args: &["-log", "none", "-h"],
        debian_package: "liggghts",
    },
    ToolSpec {
        role: "MPI launcher",
        program: "mpirun",
        args: &["--version"],
        debian_package: "openmpi-bin",
    },
    ToolSpec {
        role: "SLURM job submission",
        program: "sbatch",
        args: &["--version"],
        debian_package: "slurm-client",
    },
];

/// Probe every external tool poretrap can drive.
pub fn survey() -> Vec<ToolReport> {
    let foam_env = [("WM_PROJECT_DIR", "/usr/share/openfoam")];
    TOOLS
        .iter()
        .map(|spec| {
            let path = find_on_path(spec.program, None);
            let version = path.as_ref().and_then(|p| {
                let out = run_probe(p, spec.args, &foam_env, Duration::from_secs(10)).ok()?;
                version_from_banner(spec.program, &format!("{}\n{}", out.stdout, out.stderr))
            });
            ToolReport {
                role: spec.role,
                program: spec.program,
                path,
                version,
                debian_package: spec.debian_package,
            }
        })
        .chain(std::iter::once(liggghts_library()))
        .collect()
}

fn version_from_banner(program: &str, banner: &str) -> Option<String> {
    if program.ends_with("Foam") || program == "blockMesh" {
        // OpenFOAM prints "Build  : _abcdef-1912 OPENFOAM=1912" or "Version: v1912".
        if let Some(pos) = banner.find("OPENFOAM=") {
            let digits: String = banner[pos + 9..]
                .chars()
                .take_while(|c| c.is_ascii_digit())
                .collect();
            if !digits.is_empty() {
                return Some(format!("v{digits}"));
            }
        }
        for line in banner.lines() {
            if line.trim_start().starts_with("Version") || line.contains("Build") {
                if let Some(v) = first_version(line) {
                    return Some(v);
                }
            }
        }
        return None;
    }
    first_version(banner)
}

/// libliggghts.so.3, which the LIGGGHTS worker loads at run time (`liggghts::api`); the version
/// is the one in the library's file name (libliggghts.so.3.8.0 on Debian 12).
fn liggghts_library() -> ToolReport {
    let path = crate::liggghts::api::library_path();
    let version = path.as_ref().and_then(|p| {
        let real = std::fs::canonicalize(p).ok()?;
        let name = real.file_name()?.to_string_lossy().into_owned();
        name.strip_prefix("libliggghts.so.").map(String::from)
    });
    ToolReport {
        role: "LIGGGHTS library (particles: liggghts)",
        program: crate::liggghts::api::SONAME,
        version,
        path,
        debian_package: "libliggghts-dev",
    }
}

/// A table for the terminal.
pub fn render(reports: &[ToolReport]) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "{:<42} {:<18} {:<10} {}\n",
        "role", "program", "version", "where"
    ));
    for r in reports {
        let place = match &r.path {
            Some(p) => p.display().to_string(),
            None => format!("not found (apt-get install {})", r.debian_package),
        };
        s.push_str(&format!(
            "{:<42} {:<18} {:<10} {}\n",
            r.role,
            r.program,
            r.version.as_deref().unwrap_or("-"),
            place
        ));
    }
    s.push_str(
        "The native path (voxel Stokes solver + DEM) is built in and needs none of these.\n",
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The LIGGGHTS probe leaves nothing in the working directory (it used to write
    /// log.liggghts wherever `poretrap doctor` or the suite ran).
    #[test]
    fn the_liggghts_probe_writes_no_log_file() {
        let Some(path) = find_on_path("liggghts", None) else {
            return;
        };
        let spec = TOOLS.iter().find(|t| t.program == "liggghts").unwrap();
        let dir = tempfile::tempdir().unwrap();
        let out = std::process::Command::new(path)
            .args(spec.args)
            .current_dir(dir.path())
            .stdin(std::process::Stdio::null())
            .output()
            .unwrap();
        let banner = String::from_utf8_lossy(&out.stdout);
        assert!(
            version_from_banner("liggghts", &banner).is_some(),
            "{banner}"
        );
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert!(left.is_empty(), "{left:?}");
    }
}
