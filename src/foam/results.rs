//! Reading a finished case back: the outlet flow rate (surfaceFieldValue output or the solver
//! log), the ASCII `U` field mapped onto the voxel grid, and the Darcy permeability.

use std::path::{Path, PathBuf};

use crate::geom::{volume, Dims, Vec3};

#[derive(Debug, thiserror::Error)]
pub enum ResultsError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Parse { path: PathBuf, message: String },
}

fn parse_err(path: &Path, message: impl Into<String>) -> ResultsError {
    ResultsError::Parse {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

fn read(path: &Path) -> Result<String, ResultsError> {
    std::fs::read_to_string(path).map_err(|source| ResultsError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Darcy permeability k = ν Q L / (A Δp_kin), m² (PHYSICS.md §2), with ν in m²/s, Q in m³/s,
/// L the sample length and A its bulk cross-section (pore and grain), Δp_kin = Δp/ρ in m²/s².
pub fn permeability(nu: f64, flow_rate: f64, length: f64, bulk_area: f64, dp_kin: f64) -> f64 {
    nu * flow_rate * length / (bulk_area * dp_kin)
}

/// (time or iteration, value) rows of a surfaceFieldValue.dat; '#' lines are comments.
pub fn parse_field_value_dat(path: &Path, text: &str) -> Result<Vec<(f64, f64)>, ResultsError> {
    let mut rows = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut it = line.split_whitespace();
        let parse = |t: Option<&str>| t.and_then(|t| t.parse::<f64>().ok());
        match (parse(it.next()), parse(it.next())) {
            (Some(t), Some(v)) => rows.push((t, v)),
            _ => return Err(parse_err(path, format!("line {}: not `time value`", n + 1))),
        }
    }
    Ok(rows)
}

/// The outlet flow rate Q (m³/s) in the case: the last row of the newest
/// `postProcessing/flowRatePatch(name=outlet)/<time>/surfaceFieldValue.dat` (written by the
/// postProcess step), else of the in-run `postProcessing/outletFlowRate/<time>/...`.
pub fn read_flow_rate(case_dir: &Path) -> Result<f64, ResultsError> {
    for fo in ["flowRatePatch(name=outlet)", "outletFlowRate"] {
        let dir = case_dir.join("postProcessing").join(fo);
        let Some(file) = newest_time_dir(&dir).map(|t| t.join("surfaceFieldValue.dat")) else {
            continue;
        };
        if !file.exists() {
            continue;
        }
        let rows = parse_field_value_dat(&file, &read(&file)?)?;
        if let Some(&(_, q)) = rows.last() {
            return Ok(q);
        }
    }
    Err(parse_err(
        &case_dir.join("postProcessing"),
        "no flow rate written (flowRatePatch(name=outlet) or outletFlowRate)",
    ))
}

/// The numerically largest time directory inside `dir`.
pub fn newest_time_dir(dir: &Path) -> Option<PathBuf> {
    std::fs::read_dir(dir)
        .ok()?
        .filter_map(Result::ok)
        .filter_map(|e| {
            let t: f64 = e.file_name().to_str()?.parse().ok()?;
            e.file_type().ok()?.is_dir().then(|| (t, e.path()))
        })
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, p)| p)
}

/// A flow rate printed by the outletFlowRate function object in the solver log
/// (`    sum(outlet) of phi = 3.3e-17`).
pub fn flow_rate_in_log_line(line: &str) -> Option<f64> {
    let rest = line.trim_start().strip_prefix("sum(outlet) of phi =")?;
    rest.trim().parse().ok()
}

/// The iteration a solver log line starts (`Time = 12`).
pub fn iteration_in_log_line(line: &str) -> Option<u64> {
    line.strip_prefix("Time = ")?.trim().parse().ok()
}

/// The last flow rate printed in a solver log.
pub fn flow_rate_from_log(text: &str) -> Option<f64> {
    text.lines().rev().find_map(flow_rate_in_log_line)
}

/// The internalField of an ASCII volVectorField file (`uniform (a b c)` needs `n_cells`).
pub fn parse_vector_field(
    path: &Path,
    text: &str,
    n_cells: usize,
) -> Result<Vec<Vec3>, ResultsError> {
    let start = text
        .find("internalField")
        .ok_or_else(|| parse_err(path, "no internalField"))?;
    let rest = text[start + "internalField".len()..].trim_start();
    if let Some(u) = rest.strip_prefix("uniform") {
        let v = parse_vectors(path, u, 1)?;
        return Ok(vec![v[0]; n_cells]);
    }
    let rest = rest
        .strip_prefix("nonuniform")
        .ok_or_else(|| parse_err(path, "internalField is neither uniform nor nonuniform"))?
        .trim_start();
    let rest = rest
        .strip_prefix("List<vector>")
        .ok_or_else(|| parse_err(path, "internalField is not a List<vector> (binary format?)"))?
        .trim_start();
    let digits = rest
        .find(|c: char| !c.is_ascii_digit())
        .unwrap_or(rest.len());
    let n: usize = rest[..digits]
        .parse()
        .map_err(|_| parse_err(path, "no list size after List<vector>"))?;
    if n != n_cells {
        return Err(parse_err(
            path,
            format!("{n} cell values, but the mesh of this case has {n_cells} cells"),
        ));
    }
    let body = rest[digits..].trim_start();
    let body = body
        .strip_prefix('(')
        .ok_or_else(|| parse_err(path, "no '(' after the list size"))?;
    parse_vectors(path, body, n)
}

/// The internalField of an ASCII volScalarField file (`uniform a` needs `n_cells`).
pub fn parse_scalar_field(
    path: &Path,
    text: &str,
    n_cells: usize,
) -> Result<Vec<f64>, ResultsError> {
    let start = text
        .find("internalField")
        .ok_or_else(|| parse_err(path, "no internalField"))?;
    let rest = text[start + "internalField".len()..].trim_start();
    if let Some(u) = rest.strip_prefix("uniform") {
        let v: f64 = u
            .trim_start()
            .split(|c: char| c == ';' || c.is_whitespace())
            .next()
            .and_then(|t| t.parse().ok())
            .ok_or_else(|| parse_err(path, "bad uniform value"))?;
        return Ok(vec![v; n_cells]);
    }
    let rest = rest
        .strip_prefix("nonuniform")
        .and_then(|r| r.trim_start().strip_prefix("List<scalar>"))
        .ok_or_else(|| parse_err(path, "internalField is not a nonuniform List<scalar>"))?
        .trim_start();
    let open = rest
        .find('(')
        .ok_or_else(|| parse_err(path, "no '(' after List<scalar>"))?;
    let n: usize = rest[..open]
        .trim()
        .parse()
        .map_err(|_| parse_err(path, "no list size after List<scalar>"))?;
    if n != n_cells {
        return Err(parse_err(
            path,
            format!("{n} cell values, but the mesh of this case has {n_cells} cells"),
        ));
    }
    let close = rest[open..]
        .find(')')
        .map(|c| c + open)
        .ok_or_else(|| parse_err(path, "unclosed list"))?;
    let values: Result<Vec<f64>, _> = rest[open + 1..close]
        .split_whitespace()
        .map(str::parse)
        .collect();
    let values = values.map_err(|_| parse_err(path, "bad number in the list"))?;
    if values.len() != n {
        return Err(parse_err(path, format!("{} of {n} values", values.len())));
    }
    Ok(values)
}

/// Read `<case>/<time>/p` (or any volScalarField) for a mesh of `n_cells` cells.
pub fn read_scalar_field(path: &Path, n_cells: usize) -> Result<Vec<f64>, ResultsError> {
    parse_scalar_field(path, &read(path)?, n_cells)
}

/// `n` vectors `(x y z)` from the start of `text`.
fn parse_vectors(path: &Path, text: &str, n: usize) -> Result<Vec<Vec3>, ResultsError> {
    let mut out = Vec::with_capacity(n);
    let mut rest = text;
    while out.len() < n {
        let open = rest.find('(').ok_or_else(|| {
            parse_err(
                path,
                format!("list ends after {} of {n} vectors", out.len()),
            )
        })?;
        let close = rest[open..]
            .find(')')
            .map(|c| c + open)
            .ok_or_else(|| parse_err(path, "unclosed vector"))?;
        let mut v = [0.0; 3];
        let mut parts = rest[open + 1..close].split_whitespace();
        for c in &mut v {
            *c = parts
                .next()
                .and_then(|t| t.parse().ok())
                .ok_or_else(|| parse_err(path, format!("bad vector {}", &rest[open..=close])))?;
        }
        out.push(v);
        rest = &rest[close + 1..];
    }
    Ok(out)
}

/// Read `<case>/<time>/U` for a mesh of `n_cells` cells.
pub fn read_vector_field(path: &Path, n_cells: usize) -> Result<Vec<Vec3>, ResultsError> {
    parse_vector_field(path, &read(path)?, n_cells)
}

/// Cell values onto the voxel grid: cell c is voxel `cells[c]`; voxels that are not cells get
/// zero (grain, or pore that carries no flow).
pub fn to_voxels(dims: Dims, cells: &[usize], values: &[Vec3]) -> Vec<Vec3> {
    let mut grid = vec![[0.0; 3]; volume(dims)];
    for (&voxel, v) in cells.iter().zip(values) {
        grid[voxel] = *v;
    }
    grid
}

/// Cell values onto the voxel grid by cell centre (unstructured meshes): each voxel gets the
/// mean of the cells whose centre (m, origin at the image corner) lies in it; voxels holding no
/// centre get zero (grain, or pore the smoothed surface left outside the mesh). Also returns,
/// per voxel, whether it holds a centre (what [`fill_empty_pore_voxels`] starts from).
pub fn to_voxels_by_centre(
    dims: Dims,
    voxel_size: f64,
    centres: &[Vec3],
    values: &[Vec3],
) -> (Vec<Vec3>, Vec<bool>) {
    let mut grid = vec![[0.0; 3]; volume(dims)];
    let mut count = vec![0u32; volume(dims)];
    for (c, v) in centres.iter().zip(values) {
        let ijk: [usize; 3] = std::array::from_fn(|d| {
            ((c[d] / voxel_size).floor().max(0.0) as usize).min(dims[d] - 1)
        });
        let n = ijk[0] + dims[0] * (ijk[1] + dims[1] * ijk[2]);
        for d in 0..3 {
            grid[n][d] += v[d];
        }
        count[n] += 1;
    }
    for (g, &c) in grid.iter_mut().zip(&count) {
        if c > 1 {
            *g = g.map(|x| x / c as f64);
        }
    }
    (grid, count.iter().map(|&c| c > 0).collect())
}

/// Fills the pore voxels that hold no cell centre (`to_voxels_by_centre` left them zero) with
/// the mean of their filled face neighbours, pass after pass (at most `passes`); grain voxels
/// are left as they are. Why: the dual polyhedra of gmsh's tetrahedra are about one voxel
/// each, so many pore voxels hold no centre (SC cell 16³: the mapped mean u_x was 20 % below
/// Q/A without this); tetrahedra of at most a voxel put several centres in nearly every one.
pub fn fill_empty_pore_voxels(
    dims: Dims,
    grid: &mut [Vec3],
    filled: &mut [bool],
    pore: &[bool],
    passes: usize,
) {
    let [nx, ny, nz] = dims;
    for _ in 0..passes {
        let before = filled.to_vec();
        let mut changed = false;
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let n = i + nx * (j + ny * k);
                    if before[n] || !pore[n] {
                        continue;
                    }
                    let mut sum = [0.0; 3];
                    let mut m = 0.0;
                    let mut visit = |q: usize| {
                        if before[q] {
                            (0..3).for_each(|d| sum[d] += grid[q][d]);
                            m += 1.0;
                        }
                    };
                    if i > 0 {
                        visit(n - 1);
                    }
                    if i + 1 < nx {
                        visit(n + 1);
                    }
                    if j > 0 {
                        visit(n - nx);
                    }
                    if j + 1 < ny {
                        visit(n + nx);
                    }
                    if k > 0 {
                        visit(n - nx * ny);
                    }
                    if k + 1 < nz {
                        visit(n + nx * ny);
                    }
                    if m > 0.0 {
                        grid[n] = sum.map(|x| x / m);
                        filled[n] = true;
                        changed = true;
                    }
                }
            }
        }
        if !changed {
            break;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vector_fields_in_both_list_layouts() {
        let p = Path::new("U");
        let multi = "FoamFile{}\ndimensions [0 1 -1 0 0 0 0];\n\ninternalField   nonuniform List<vector> \n3\n(\n(1 2 3)\n(4e-07 -5 6)\n(0 0 0)\n)\n;\nboundaryField { inlet { value uniform (9 9 9); } }";
        let v = parse_vector_field(p, multi, 3).unwrap();
        assert_eq!(v, vec![[1.0, 2.0, 3.0], [4e-7, -5.0, 6.0], [0.0; 3]]);
        let compact = "internalField   nonuniform List<vector> 2((1 2 3) (4 5 6));";
        assert_eq!(
            parse_vector_field(p, compact, 2).unwrap()[1],
            [4.0, 5.0, 6.0]
        );
        let uniform = "internalField   uniform (0 0 1);";
        assert_eq!(
            parse_vector_field(p, uniform, 2).unwrap(),
            vec![[0.0, 0.0, 1.0]; 2]
        );
        assert!(parse_vector_field(p, multi, 4).is_err());
        let scalars = "internalField   nonuniform List<scalar> \n3\n(\n1\n-2.5e-3\n0\n)\n;\nboundaryField { inlet { value uniform 1; } }";
        assert_eq!(
            parse_scalar_field(p, scalars, 3).unwrap(),
            vec![1.0, -2.5e-3, 0.0]
        );
        assert_eq!(
            parse_scalar_field(p, "internalField   uniform 0.001;", 2).unwrap(),
            vec![0.001; 2]
        );
        assert!(parse_scalar_field(p, scalars, 2).is_err());
    }

    #[test]
    fn flow_rates_from_dat_and_log() {
        let dat = "# Region type : patch outlet\n# Time            \tsum(phi)\n1                 \t3.00e-17\n2                 \t3.32e-17\n";
        let rows = parse_field_value_dat(Path::new("x"), dat).unwrap();
        assert_eq!(rows, vec![(1.0, 3.0e-17), (2.0, 3.32e-17)]);
        let log = "Time = 6\nsurfaceFieldValue outletFlowRate write:\n    sum(outlet) of phi = 3.324325847e-17\n\nEnd\n";
        assert_eq!(flow_rate_from_log(log), Some(3.324325847e-17));
        assert_eq!(iteration_in_log_line("Time = 6"), Some(6));
        let grid = to_voxels([2, 2, 1], &[1, 3], &[[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]);
        assert_eq!(grid[3], [2.0, 0.0, 0.0]);
        assert_eq!(grid[0], [0.0; 3]);
        // Two tets in voxel (1, 0, 0) of a 2 um grid, one in (0, 1, 0).
        let (grid, _) = to_voxels_by_centre(
            [2, 2, 1],
            2e-6,
            &[
                [2.5e-6, 1e-6, 1e-6],
                [3.9e-6, 0.1e-6, 1.9e-6],
                [1e-6, 3e-6, 1e-6],
            ],
            &[[1.0, 0.0, 0.0], [3.0, 2.0, 0.0], [5.0, 0.0, 0.0]],
        );
        assert_eq!(
            grid,
            vec![[0.0; 3], [2.0, 1.0, 0.0], [5.0, 0.0, 0.0], [0.0; 3]]
        );
        // Voxel (1, 1, 0) is pore with no centre: it takes the mean of its two filled face
        // neighbours; the grain voxel (0, 0, 0) stays zero.
        let centres = [[2.5e-6, 1e-6, 1e-6], [1e-6, 3e-6, 1e-6]];
        let (mut g, mut filled) = to_voxels_by_centre(
            [2, 2, 1],
            2e-6,
            &centres,
            &[[1.0, 0.0, 0.0], [5.0, 0.0, 0.0]],
        );
        assert_eq!(filled, vec![false, true, true, false]);
        fill_empty_pore_voxels(
            [2, 2, 1],
            &mut g,
            &mut filled,
            &[false, true, true, true],
            3,
        );
        assert_eq!(
            g,
            vec![[0.0; 3], [1.0, 0.0, 0.0], [5.0, 0.0, 0.0], [3.0, 0.0, 0.0]]
        );
        // Plane channel check of the formula: k = nu Q L / (A dp_kin).
        assert!((permeability(1e-6, 2.0, 3.0, 4.0, 5.0) - 3e-7).abs() < 1e-20);
    }
}
