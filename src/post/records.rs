//! A run's records as `post` reads them back: events.csv (one row per injected particle, its
//! final fate and where it was injected) and tables/intervals.csv (one row per coupling
//! interval). Parsing is pure (`*_from_reader`); every error names the file, the line and what
//! was expected, and a file whose last line has no line end is refused as truncated (the run
//! always ends rows with '\n'). events.csv files written before the injection position was
//! recorded ([`EVENTS_HEADER_V1`]) are still read, with no injection positions.

use crate::native::dem::Mechanism;
use std::io::Read;
use std::path::Path;

/// Header of events.csv, exactly as the run writes it: the injection position (m, where the
/// particle was placed at `injected_s`) follows the columns of [`EVENTS_HEADER_V1`].
pub const EVENTS_HEADER: &str = "id,diameter_m,injected_s,fate,fate_s,x_m,y_m,z_m,mechanism,injected_x_m,injected_y_m,injected_z_m";
/// Header of events.csv before the injection position was recorded; still read.
pub const EVENTS_HEADER_V1: &str = "id,diameter_m,injected_s,fate,fate_s,x_m,y_m,z_m,mechanism";
/// Header of tables/intervals.csv, exactly as the run writes it.
pub const INTERVALS_HEADER: &str = "time_s,pore_volumes,injected,exited,retained,in_flight,permeability_m2,pressure_drop_pa,painted_voxels";

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RecordError {
    #[error("{file}: cannot read: {message}")]
    Read { file: String, message: String },
    #[error("{file}: the file is empty; expected the header line '{header}'")]
    Empty { file: String, header: &'static str },
    #[error("{file}:1: expected the header '{expected}', got '{got}'")]
    Header {
        file: String,
        expected: &'static str,
        got: String,
    },
    #[error("{file}:{line}: the last line has no line end: the file is truncated")]
    Unterminated { file: String, line: usize },
    #[error("{file}:{line}: expected {expected} comma-separated fields, got {got}")]
    Fields {
        file: String,
        line: usize,
        expected: usize,
        got: usize,
    },
    #[error("{file}:{line}: column '{column}': expected {expected}, got '{text}'")]
    Value {
        file: String,
        line: usize,
        column: &'static str,
        expected: &'static str,
        text: String,
    },
    #[error("{file}: no rows after the header: {why}")]
    NoRows { file: String, why: &'static str },
}

/// Final fate of one particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FateRecord {
    InFlight,
    Exited {
        time: f64,
        position: [f64; 3],
    },
    Retained {
        time: f64,
        position: [f64; 3],
        mechanism: Mechanism,
    },
}

/// One row of events.csv.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EventRow {
    pub id: u64,
    /// m
    pub diameter: f64,
    /// s
    pub injected_s: f64,
    /// Centre when injected (at `injected_s`), m; `None` in files written before it was
    /// recorded.
    pub injected_position: Option<[f64; 3]>,
    pub fate: FateRecord,
}

impl EventRow {
    /// Particle volume π d³/6, m³.
    pub fn volume(&self) -> f64 {
        std::f64::consts::PI / 6.0 * self.diameter.powi(3)
    }
}

/// One row of tables/intervals.csv (counts at the end of the interval).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntervalRow {
    pub time_s: f64,
    pub pore_volumes: f64,
    pub injected: u64,
    pub exited: u64,
    pub retained: u64,
    pub in_flight: u64,
    /// 0 once the sample clogged.
    pub permeability_m2: f64,
    /// inf once the sample clogged.
    pub pressure_drop_pa: f64,
    pub painted_voxels: u64,
}

/// Data lines of a CSV text: (1-based line number, cells).
type DataLines<'a> = Vec<(usize, Vec<&'a str>)>;

/// The data lines of a newline-terminated CSV text whose header is one of `headers` (the first
/// is the current one, named in messages), with 1-based line numbers, and the header found.
fn data_lines<'a>(
    text: &'a str,
    file: &str,
    headers: &[&'static str],
) -> Result<(&'static str, DataLines<'a>), RecordError> {
    let current = headers[0];
    if text.is_empty() {
        return Err(RecordError::Empty {
            file: file.into(),
            header: current,
        });
    }
    let line_count = text.lines().count();
    if !text.ends_with('\n') {
        return Err(RecordError::Unterminated {
            file: file.into(),
            line: line_count,
        });
    }
    let mut lines = text.lines().enumerate();
    let (_, first) = lines.next().unwrap_or((0, ""));
    let first = first.trim_end_matches('\r');
    let Some(&header) = headers.iter().find(|&&h| h == first) else {
        return Err(RecordError::Header {
            file: file.into(),
            expected: current,
            got: first.to_string(),
        });
    };
    let fields = header.split(',').count();
    let mut rows = Vec::new();
    for (i, line) in lines {
        let line = line.trim_end_matches('\r');
        if line.is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != fields {
            return Err(RecordError::Fields {
                file: file.into(),
                line: i + 1,
                expected: fields,
                got: cells.len(),
            });
        }
        rows.push((i + 1, cells));
    }
    Ok((header, rows))
}

struct Row<'a> {
    file: &'a str,
    line: usize,
    cells: Vec<&'a str>,
    names: Vec<&'static str>,
}

impl Row<'_> {
    fn bad(&self, col: usize, expected: &'static str) -> RecordError {
        RecordError::Value {
            file: self.file.into(),
            line: self.line,
            column: self.names[col],
            expected,
            text: self.cells[col].to_string(),
        }
    }
    fn f64(&self, col: usize) -> Result<f64, RecordError> {
        self.cells[col]
            .parse::<f64>()
            .ok()
            .filter(|v| !v.is_nan())
            .ok_or_else(|| self.bad(col, "a number"))
    }
    fn finite(&self, col: usize) -> Result<f64, RecordError> {
        self.f64(col)
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| self.bad(col, "a finite number"))
    }
    fn u64(&self, col: usize) -> Result<u64, RecordError> {
        self.cells[col]
            .parse::<u64>()
            .map_err(|_| self.bad(col, "a whole number >= 0"))
    }
    /// The three finite numbers in columns `first`..`first + 3`.
    fn position(&self, first: usize) -> Result<[f64; 3], RecordError> {
        Ok([
            self.finite(first)?,
            self.finite(first + 1)?,
            self.finite(first + 2)?,
        ])
    }
}

fn read_text(mut reader: impl Read, file: &str) -> Result<String, RecordError> {
    let mut bytes = Vec::new();
    reader
        .read_to_end(&mut bytes)
        .map_err(|e| RecordError::Read {
            file: file.into(),
            message: e.to_string(),
        })?;
    String::from_utf8(bytes).map_err(|e| RecordError::Read {
        file: file.into(),
        message: format!("not UTF-8 text ({e})"),
    })
}

/// Parse events.csv (either header) from any reader; `file` names it in messages.
pub fn events_from_reader(reader: impl Read, file: &str) -> Result<Vec<EventRow>, RecordError> {
    let text = read_text(reader, file)?;
    let (header, lines) = data_lines(&text, file, &[EVENTS_HEADER, EVENTS_HEADER_V1])?;
    let names: Vec<&'static str> = header.split(',').collect();
    let with_injection = header == EVENTS_HEADER;
    let mut out = Vec::new();
    for (line, cells) in lines {
        let row = Row {
            file,
            line,
            cells,
            names: names.clone(),
        };
        let diameter = row.finite(1)?;
        if diameter <= 0.0 {
            return Err(row.bad(1, "a positive diameter in m"));
        }
        let fate = match row.cells[3] {
            "in_flight" => FateRecord::InFlight,
            "exited" => FateRecord::Exited {
                time: row.finite(4)?,
                position: row.position(5)?,
            },
            "retained" => FateRecord::Retained {
                time: row.finite(4)?,
                position: row.position(5)?,
                mechanism: match row.cells[8] {
                    "straining" => Mechanism::Straining,
                    "bridging" => Mechanism::Bridging,
                    "deposition" => Mechanism::Deposition,
                    _ => return Err(row.bad(8, "straining, bridging or deposition")),
                },
            },
            _ => return Err(row.bad(3, "exited, retained or in_flight")),
        };
        out.push(EventRow {
            id: row.u64(0)?,
            diameter,
            injected_s: row.finite(2)?,
            injected_position: if with_injection {
                Some(row.position(9)?)
            } else {
                None
            },
            fate,
        });
    }
    Ok(out)
}

/// Parse tables/intervals.csv from any reader; at least one row is required.
pub fn intervals_from_reader(
    reader: impl Read,
    file: &str,
) -> Result<Vec<IntervalRow>, RecordError> {
    let text = read_text(reader, file)?;
    let names: Vec<&'static str> = INTERVALS_HEADER.split(',').collect();
    let mut out = Vec::new();
    for (line, cells) in data_lines(&text, file, &[INTERVALS_HEADER])?.1 {
        let row = Row {
            file,
            line,
            cells,
            names: names.clone(),
        };
        let r = IntervalRow {
            time_s: row.finite(0)?,
            pore_volumes: row.finite(1)?,
            injected: row.u64(2)?,
            exited: row.u64(3)?,
            retained: row.u64(4)?,
            in_flight: row.u64(5)?,
            permeability_m2: row.finite(6)?,
            pressure_drop_pa: row.f64(7)?,
            painted_voxels: row.u64(8)?,
        };
        if r.injected != r.exited + r.retained + r.in_flight {
            return Err(RecordError::Value {
                file: file.into(),
                line,
                column: "injected",
                expected: "exited + retained + in_flight",
                text: row.cells[2].to_string(),
            });
        }
        out.push(r);
    }
    if out.is_empty() {
        return Err(RecordError::NoRows {
            file: file.into(),
            why: "the run recorded no coupling interval",
        });
    }
    Ok(out)
}

/// The record as it stood at time `t`: particles injected by then, fates decided after it in
/// flight.
pub fn up_to(events: Vec<EventRow>, t: f64) -> Vec<EventRow> {
    events
        .into_iter()
        .filter(|e| e.injected_s <= t)
        .map(|mut e| {
            if let FateRecord::Exited { time, .. } | FateRecord::Retained { time, .. } = e.fate {
                if time > t {
                    e.fate = FateRecord::InFlight;
                }
            }
            e
        })
        .collect()
}

/// Open `path` and parse it with `parse`, naming the file as `shown`.
pub fn from_path<T>(
    path: &Path,
    shown: &str,
    parse: impl Fn(std::fs::File, &str) -> Result<T, RecordError>,
) -> Result<T, RecordError> {
    let f = std::fs::File::open(path).map_err(|e| RecordError::Read {
        file: shown.into(),
        message: e.to_string(),
    })?;
    parse(f, shown)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn events(text: &str) -> Result<Vec<EventRow>, String> {
        events_from_reader(text.as_bytes(), "events.csv").map_err(|e| e.to_string())
    }
    fn intervals(text: &str) -> Result<Vec<IntervalRow>, String> {
        intervals_from_reader(text.as_bytes(), "tables/intervals.csv").map_err(|e| e.to_string())
    }

    const GOOD: &str = "id,diameter_m,injected_s,fate,fate_s,x_m,y_m,z_m,mechanism,injected_x_m,injected_y_m,injected_z_m
0,1e-5,1e-3,exited,4e-2,3.2e-4,2e-5,1.6e-4,,5e-6,2e-5,1.5e-4
1,1e-5,2e-3,retained,5e-2,1e-4,2e-5,1e-4,straining,6e-6,2e-5,1e-4
2,1e-5,3e-3,in_flight,,,,,,5.5e-6,3e-5,1e-4
";

    /// The same record as written before the injection position was kept.
    const GOOD_V1: &str = "id,diameter_m,injected_s,fate,fate_s,x_m,y_m,z_m,mechanism
0,1e-5,1e-3,exited,4e-2,3.2e-4,2e-5,1.6e-4,
1,1e-5,2e-3,retained,5e-2,1e-4,2e-5,1e-4,straining
2,1e-5,3e-3,in_flight,,,,,
";

    #[test]
    fn a_good_event_record_parses() {
        let e = events(GOOD).unwrap();
        assert_eq!(e.len(), 3);
        assert_eq!(
            e[1].fate,
            FateRecord::Retained {
                time: 5e-2,
                position: [1e-4, 2e-5, 1e-4],
                mechanism: Mechanism::Straining
            }
        );
        assert_eq!(e[1].injected_position, Some([6e-6, 2e-5, 1e-4]));
        assert_eq!(e[2].fate, FateRecord::InFlight);
        assert_eq!(e[2].injected_position, Some([5.5e-6, 3e-5, 1e-4]));
    }

    #[test]
    fn an_event_record_without_injection_positions_still_parses() {
        let old = events(GOOD_V1).unwrap();
        let new = events(GOOD).unwrap();
        assert_eq!(old.len(), 3);
        for (o, n) in old.iter().zip(&new) {
            assert_eq!(o.injected_position, None);
            assert_eq!(
                EventRow {
                    injected_position: n.injected_position,
                    ..*o
                },
                *n
            );
        }
        // Each header holds its own number of columns.
        assert_eq!(
            events(&format!("{GOOD_V1}3,1e-5,4e-3,in_flight,,,,,,5e-6,0,0\n")).unwrap_err(),
            "events.csv:5: expected 9 comma-separated fields, got 12"
        );
    }

    #[test]
    fn a_record_cut_back_to_a_time_keeps_what_was_known_then() {
        let e = up_to(events(GOOD).unwrap(), 4.5e-2);
        assert_eq!(e.len(), 3);
        assert!(matches!(e[0].fate, FateRecord::Exited { .. }));
        assert_eq!(e[1].fate, FateRecord::InFlight);
        assert_eq!(up_to(events(GOOD).unwrap(), 1.5e-3).len(), 1);
    }

    #[test]
    fn bad_event_records_give_exact_messages() {
        let cases = [
            ("", "events.csv: the file is empty; expected the header line 'id,diameter_m,injected_s,fate,fate_s,x_m,y_m,z_m,mechanism,injected_x_m,injected_y_m,injected_z_m'"),
            ("id,d\n", "events.csv:1: expected the header 'id,diameter_m,injected_s,fate,fate_s,x_m,y_m,z_m,mechanism,injected_x_m,injected_y_m,injected_z_m', got 'id,d'"),
            (&GOOD[..GOOD.len() - 10], "events.csv:4: the last line has no line end: the file is truncated"),
            (&format!("{GOOD}3,1e-5,4e-3,exi\n"), "events.csv:5: expected 12 comma-separated fields, got 4"),
            (&GOOD.replace("1e-3,exited", "1e-,exited"), "events.csv:2: column 'injected_s': expected a finite number, got '1e-'"),
            (&GOOD.replace("exited", "gone"), "events.csv:2: column 'fate': expected exited, retained or in_flight, got 'gone'"),
            (&GOOD.replace("straining", "glue"), "events.csv:3: column 'mechanism': expected straining, bridging or deposition, got 'glue'"),
            (&GOOD.replace("2,1e-5", "2,-1e-5"), "events.csv:4: column 'diameter_m': expected a positive diameter in m, got '-1e-5'"),
            (&GOOD.replace("5.5e-6", ""), "events.csv:4: column 'injected_x_m': expected a finite number, got ''"),
            (&GOOD_V1.replace("1e-3,exited", "1e-,exited"), "events.csv:2: column 'injected_s': expected a finite number, got '1e-'"),
        ];
        for (text, message) in cases {
            assert_eq!(events(text).unwrap_err(), message);
        }
    }

    #[test]
    fn bad_interval_tables_give_exact_messages() {
        let header = format!("{INTERVALS_HEADER}\n");
        let row = "2.2e-3,0.020000,8,1,2,5,6.2e-12,5.08e1,0\n";
        assert_eq!(
            intervals(&format!("{header}{row}")).unwrap()[0].in_flight,
            5
        );
        let cases = [
            (header.clone(), "tables/intervals.csv: no rows after the header: the run recorded no coupling interval".to_string()),
            (format!("{header}{}", &row[..20]), "tables/intervals.csv:2: the last line has no line end: the file is truncated".into()),
            (format!("{header}{}", row.replace(",8,", ",9,")), "tables/intervals.csv:2: column 'injected': expected exited + retained + in_flight, got '9'".into()),
            (format!("{header}{}", row.replace(",0\n", ",x\n")), "tables/intervals.csv:2: column 'painted_voxels': expected a whole number >= 0, got 'x'".into()),
        ];
        for (text, message) in cases {
            assert_eq!(intervals(&text).unwrap_err(), message);
        }
    }
}
