//! Reader of LIGGGHTS' `dump custom` snapshots (the by-hand run's `dump/particles.*.liggghts`):
//! the timestep, the atom count and the columns named on the `ITEM: ATOMS` line.

use std::io::BufRead;
use std::path::Path;

/// One snapshot.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    pub step: u64,
    /// Column names as in the file (`id`, `x`, `vx`, `radius`, ...).
    pub columns: Vec<String>,
    /// One row per atom, values in column order.
    pub rows: Vec<Vec<f64>>,
}

impl Snapshot {
    /// The values of column `name`, if present.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }
}

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum DumpError {
    #[error("{file}: line {line}: expected {expected}")]
    Format {
        file: String,
        line: usize,
        expected: String,
    },
    #[error("{file}: {message}")]
    Io { file: String, message: String },
}

/// Reads the first snapshot of a dump file.
pub fn read_dump(path: &Path) -> Result<Snapshot, DumpError> {
    let file = path.display().to_string();
    let f = std::fs::File::open(path).map_err(|e| DumpError::Io {
        file: file.clone(),
        message: e.to_string(),
    })?;
    from_reader(std::io::BufReader::new(f), &file)
}

/// Parses the first snapshot from `r` (`name` for messages).
pub fn from_reader(r: impl BufRead, name: &str) -> Result<Snapshot, DumpError> {
    let mut lines = r.lines().enumerate().map(|(i, l)| (i + 1, l));
    let mut next = |expected: &str| -> Result<(usize, String), DumpError> {
        match lines.next() {
            Some((n, Ok(l))) => Ok((n, l)),
            Some((n, Err(e))) => Err(DumpError::Io {
                file: name.to_string(),
                message: format!("line {n}: {e}"),
            }),
            None => Err(DumpError::Format {
                file: name.to_string(),
                line: 0,
                expected: format!("{expected} (file ended)"),
            }),
        }
    };
    let bad = |line: usize, expected: &str| DumpError::Format {
        file: name.to_string(),
        line,
        expected: expected.to_string(),
    };
    let (n, l) = next("ITEM: TIMESTEP")?;
    if l.trim() != "ITEM: TIMESTEP" {
        return Err(bad(n, "ITEM: TIMESTEP"));
    }
    let (n, l) = next("the timestep")?;
    let step = l.trim().parse().map_err(|_| bad(n, "the timestep"))?;
    let (n, l) = next("ITEM: NUMBER OF ATOMS")?;
    if l.trim() != "ITEM: NUMBER OF ATOMS" {
        return Err(bad(n, "ITEM: NUMBER OF ATOMS"));
    }
    let (n, l) = next("the atom count")?;
    let count: usize = l.trim().parse().map_err(|_| bad(n, "the atom count"))?;
    let (n, l) = next("ITEM: BOX BOUNDS")?;
    if !l.starts_with("ITEM: BOX BOUNDS") {
        return Err(bad(n, "ITEM: BOX BOUNDS"));
    }
    for _ in 0..3 {
        next("a box bound line")?;
    }
    let (n, l) = next("ITEM: ATOMS <columns>")?;
    let Some(cols) = l.strip_prefix("ITEM: ATOMS") else {
        return Err(bad(n, "ITEM: ATOMS <columns>"));
    };
    let columns: Vec<String> = cols.split_whitespace().map(String::from).collect();
    let mut rows = Vec::with_capacity(count);
    for _ in 0..count {
        let (n, l) = next("an atom row")?;
        let row: Vec<f64> = l
            .split_whitespace()
            .map(|t| t.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| bad(n, &format!("{} numbers", columns.len())))?;
        if row.len() != columns.len() {
            return Err(bad(n, &format!("{} numbers", columns.len())));
        }
        rows.push(row);
    }
    Ok(Snapshot {
        step,
        columns,
        rows,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SNAP: &str = "ITEM: TIMESTEP\n1000\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\nITEM: ATOMS id x radius\n1 0.5 5e-06\n3 0.25 5e-06\n";

    #[test]
    fn reads_columns_and_reports_bad_rows() {
        let s = from_reader(SNAP.as_bytes(), "d").unwrap();
        assert_eq!(s.step, 1000);
        assert_eq!(s.column("id"), Some(vec![1.0, 3.0]));
        assert_eq!(s.column("x"), Some(vec![0.5, 0.25]));
        assert_eq!(s.column("vx"), None);
        let cut = SNAP.replace("3 0.25 5e-06\n", "3 0.25\n");
        assert_eq!(
            from_reader(cut.as_bytes(), "d").unwrap_err().to_string(),
            "d: line 11: expected 3 numbers"
        );
    }
}
