//! The pipe protocol between poretrap and its LIGGGHTS worker: length-prefixed binary frames
//! (u32 little-endian byte count, then the payload), numbers little-endian, strings as u32
//! length + UTF-8. One request, one reply; the worker never speaks unasked.

use std::io::{self, Read, Write};

/// Requests, parent → worker.
#[derive(Clone, Debug, PartialEq)]
pub enum Request {
    /// Load the library and open an instance with these command-line arguments.
    Open { args: Vec<String> },
    /// One LIGGGHTS input line.
    Command { line: String },
    /// Set the drag coefficient Ksl (N s/m) and fluid velocity uf (m/s) of the atoms with these
    /// tags, then `run steps` (`pre yes` when atoms were created or deleted since the last run),
    /// then reply with the state.
    Exchange {
        steps: u64,
        setup: bool,
        tags: Vec<i32>,
        ksl: Vec<f64>,
        uf: Vec<f64>,
    },
    /// Overwrite velocity and angular velocity of these atoms.
    SetVelocity {
        tags: Vec<i32>,
        v: Vec<f64>,
        omega: Vec<f64>,
    },
    /// Reply with the state.
    State,
    /// Execute an input file (path relative to the worker's folder).
    File { path: String },
    /// Close the instance and exit.
    Close,
}

/// All atoms after a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct State {
    pub tags: Vec<i32>,
    /// 3 per atom, m.
    pub x: Vec<f64>,
    /// m/s
    pub v: Vec<f64>,
    /// rad/s
    pub omega: Vec<f64>,
    /// Wall time spent inside `run`, s.
    pub run_seconds: f64,
}

/// Replies, worker → parent.
#[derive(Clone, Debug, PartialEq)]
pub enum Reply {
    Ok,
    State(State),
    /// An error the worker caught (not LIGGGHTS' own exit()).
    Error(String),
}

#[derive(Default)]
struct Buf(Vec<u8>);

impl Buf {
    fn u8(&mut self, v: u8) {
        self.0.push(v)
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes())
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes())
    }
    fn str(&mut self, s: &str) {
        self.u64(s.len() as u64);
        self.0.extend_from_slice(s.as_bytes());
    }
    fn i32s(&mut self, v: &[i32]) {
        self.u64(v.len() as u64);
        for x in v {
            self.0.extend_from_slice(&x.to_le_bytes());
        }
    }
    fn f64s(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        for x in v {
            self.f64(*x);
        }
    }
}

struct Cursor<'a>(&'a [u8]);

fn short() -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, "truncated frame")
}

impl Cursor<'_> {
    fn take(&mut self, n: usize) -> io::Result<&[u8]> {
        if self.0.len() < n {
            return Err(short());
        }
        let (a, b) = self.0.split_at(n);
        self.0 = b;
        Ok(a)
    }
    fn u8(&mut self) -> io::Result<u8> {
        Ok(self.take(1)?[0])
    }
    fn u64(&mut self) -> io::Result<u64> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8")))
    }
    fn f64(&mut self) -> io::Result<f64> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().expect("8")))
    }
    fn len(&mut self, unit: usize) -> io::Result<usize> {
        let n = self.u64()? as usize;
        if n.saturating_mul(unit) > self.0.len() {
            return Err(short());
        }
        Ok(n)
    }
    fn str(&mut self) -> io::Result<String> {
        let n = self.len(1)?;
        String::from_utf8(self.take(n)?.to_vec())
            .map_err(|_| io::Error::new(io::ErrorKind::InvalidData, "string is not UTF-8"))
    }
    fn i32s(&mut self) -> io::Result<Vec<i32>> {
        let n = self.len(4)?;
        Ok(self
            .take(4 * n)?
            .chunks_exact(4)
            .map(|c| i32::from_le_bytes(c.try_into().expect("4")))
            .collect())
    }
    fn f64s(&mut self) -> io::Result<Vec<f64>> {
        let n = self.len(8)?;
        Ok(self
            .take(8 * n)?
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8")))
            .collect())
    }
}

fn write_frame(w: &mut dyn Write, payload: &[u8]) -> io::Result<()> {
    w.write_all(&(payload.len() as u32).to_le_bytes())?;
    w.write_all(payload)?;
    w.flush()
}

/// Reads one frame; `Ok(None)` at a clean end of stream.
fn read_frame(r: &mut dyn Read) -> io::Result<Option<Vec<u8>>> {
    let mut len = [0u8; 4];
    match r.read_exact(&mut len) {
        Ok(()) => {}
        Err(e) if e.kind() == io::ErrorKind::UnexpectedEof => return Ok(None),
        Err(e) => return Err(e),
    }
    let mut buf = vec![0u8; u32::from_le_bytes(len) as usize];
    r.read_exact(&mut buf)?;
    Ok(Some(buf))
}

impl Request {
    pub fn write(&self, w: &mut dyn Write) -> io::Result<()> {
        let mut b = Buf::default();
        match self {
            Request::Open { args } => {
                b.u8(1);
                b.u64(args.len() as u64);
                for a in args {
                    b.str(a);
                }
            }
            Request::Command { line } => {
                b.u8(2);
                b.str(line);
            }
            Request::Exchange {
                steps,
                setup,
                tags,
                ksl,
                uf,
            } => {
                b.u8(3);
                b.u64(*steps);
                b.u8(*setup as u8);
                b.i32s(tags);
                b.f64s(ksl);
                b.f64s(uf);
            }
            Request::SetVelocity { tags, v, omega } => {
                b.u8(4);
                b.i32s(tags);
                b.f64s(v);
                b.f64s(omega);
            }
            Request::State => b.u8(5),
            Request::File { path } => {
                b.u8(7);
                b.str(path);
            }
            Request::Close => b.u8(6),
        }
        write_frame(w, &b.0)
    }

    /// `Ok(None)` when the parent closed the pipe.
    pub fn read(r: &mut dyn Read) -> io::Result<Option<Request>> {
        let Some(frame) = read_frame(r)? else {
            return Ok(None);
        };
        let mut c = Cursor(&frame);
        let req = match c.u8()? {
            1 => {
                let n = c.len(8)?;
                let args = (0..n).map(|_| c.str()).collect::<io::Result<_>>()?;
                Request::Open { args }
            }
            2 => Request::Command { line: c.str()? },
            3 => Request::Exchange {
                steps: c.u64()?,
                setup: c.u8()? != 0,
                tags: c.i32s()?,
                ksl: c.f64s()?,
                uf: c.f64s()?,
            },
            4 => Request::SetVelocity {
                tags: c.i32s()?,
                v: c.f64s()?,
                omega: c.f64s()?,
            },
            5 => Request::State,
            6 => Request::Close,
            7 => Request::File { path: c.str()? },
            op => {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidData,
                    format!("unknown request {op}"),
                ))
            }
        };
        Ok(Some(req))
    }
}

impl Reply {
    pub fn write(&self, w: &mut dyn Write) -> io::Result<()> {
        let mut b = Buf::default();
        match self {
            Reply::Ok => b.u8(0),
            Reply::State(s) => {
                b.u8(1);
                b.i32s(&s.tags);
                b.f64s(&s.x);
                b.f64s(&s.v);
                b.f64s(&s.omega);
                b.f64(s.run_seconds);
            }
            Reply::Error(m) => {
                b.u8(2);
                b.str(m);
            }
        }
        write_frame(w, &b.0)
    }

    /// `Ok(None)` when the worker's end closed (it exited).
    pub fn read(r: &mut dyn Read) -> io::Result<Option<Reply>> {
        let Some(frame) = read_frame(r)? else {
            return Ok(None);
        };
        let mut c = Cursor(&frame);
        let rep = match c.u8()? {
            0 => Reply::Ok,
            1 => Reply::State(State {
                tags: c.i32s()?,
                x: c.f64s()?,
                v: c.f64s()?,
                omega: c.f64s()?,
                run_seconds: c.f64()?,
            }),
            2 => Reply::Error(c.str()?),
            op => {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidData,
                    format!("unknown reply {op}"),
                ))
            }
        };
        Ok(Some(rep))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_round_trip() {
        let reqs = [
            Request::Open {
                args: vec!["-screen".into(), "s.txt".into()],
            },
            Request::Command {
                line: "run 10".into(),
            },
            Request::Exchange {
                steps: 7,
                setup: true,
                tags: vec![1, 5],
                ksl: vec![1e-7, 2e-7],
                uf: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            },
            Request::SetVelocity {
                tags: vec![3],
                v: vec![0.0; 3],
                omega: vec![0.5; 3],
            },
            Request::State,
            Request::Close,
            Request::File {
                path: "in.liggghts".into(),
            },
        ];
        let mut bytes = Vec::new();
        for r in &reqs {
            r.write(&mut bytes).unwrap();
        }
        let mut rd = &bytes[..];
        for r in &reqs {
            assert_eq!(Request::read(&mut rd).unwrap().as_ref(), Some(r));
        }
        assert_eq!(Request::read(&mut rd).unwrap(), None);
        let st = Reply::State(State {
            tags: vec![2],
            x: vec![1.0, 2.0, 3.0],
            v: vec![0.1; 3],
            omega: vec![0.0; 3],
            run_seconds: 0.25,
        });
        let mut bytes = Vec::new();
        st.write(&mut bytes).unwrap();
        Reply::Error("boom".into()).write(&mut bytes).unwrap();
        let mut rd = &bytes[..];
        assert_eq!(Reply::read(&mut rd).unwrap(), Some(st));
        assert_eq!(
            Reply::read(&mut rd).unwrap(),
            Some(Reply::Error("boom".into()))
        );
        // a frame cut short is an error, not a panic
        let mut cut = Vec::new();
        Request::Command {
            line: "run 10".into(),
        }
        .write(&mut cut)
        .unwrap();
        cut.truncate(cut.len() - 2);
        assert!(Request::read(&mut &cut[..]).is_err());
    }
}
