//! A small little-endian binary codec for checkpoints: every f64 is stored as its bit pattern,
//! so a restored state is bit-identical to the saved one (text formats may round the last bit).
//! Pure: bytes in, bytes out; the pipeline writes the files.

/// Why a checkpoint could not be read back.
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    #[error("truncated: needed {needed} more bytes at offset {offset} while reading {what}")]
    Truncated {
        what: &'static str,
        offset: usize,
        needed: usize,
    },
    #[error("unexpected value {value} for {what}")]
    BadValue { what: &'static str, value: u64 },
    #[error("expected section '{expected}', found '{found}'")]
    BadTag { expected: String, found: String },
    /// The values decode but do not fit together (an index outside its grid, arrays of
    /// different lengths): a checkpoint that was written by something else.
    #[error("inconsistent {what}: {detail}")]
    Inconsistent { what: &'static str, detail: String },
}

/// Appends values to a byte vector.
#[derive(Default)]
pub struct Enc {
    pub bytes: Vec<u8>,
}

impl Enc {
    pub fn new() -> Self {
        Self::default()
    }
    /// A section tag: a length-prefixed name checked on decoding, so a reader out of step with
    /// the writer fails with a message naming the section instead of reading garbage.
    pub fn tag(&mut self, name: &str) {
        self.str(name);
    }
    pub fn u8(&mut self, v: u8) {
        self.bytes.push(v);
    }
    pub fn u64(&mut self, v: u64) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u128(&mut self, v: u128) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    pub fn usize(&mut self, v: usize) {
        self.u64(v as u64);
    }
    pub fn bool(&mut self, v: bool) {
        self.u8(u8::from(v));
    }
    pub fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    pub fn v3(&mut self, v: [f64; 3]) {
        v.iter().for_each(|&x| self.f64(x));
    }
    pub fn opt_f64(&mut self, v: Option<f64>) {
        self.bool(v.is_some());
        self.f64(v.unwrap_or(0.0));
    }
    pub fn str(&mut self, s: &str) {
        self.usize(s.len());
        self.bytes.extend_from_slice(s.as_bytes());
    }
    pub fn bytes(&mut self, b: &[u8]) {
        self.usize(b.len());
        self.bytes.extend_from_slice(b);
    }
    pub fn f64s(&mut self, v: &[f64]) {
        self.usize(v.len());
        v.iter().for_each(|&x| self.f64(x));
    }
    pub fn u32s(&mut self, v: &[u32]) {
        self.usize(v.len());
        for &x in v {
            self.bytes.extend_from_slice(&x.to_le_bytes());
        }
    }
    pub fn v3s(&mut self, v: &[[f64; 3]]) {
        self.usize(v.len());
        v.iter().for_each(|&x| self.v3(x));
    }
}

/// Reads values in the order [`Enc`] wrote them.
pub struct Dec<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Dec<'a> {
    pub fn new(bytes: &'a [u8]) -> Self {
        Dec { bytes, pos: 0 }
    }
    pub fn is_done(&self) -> bool {
        self.pos == self.bytes.len()
    }
    fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], DecodeError> {
        if self.bytes.len() - self.pos < n {
            return Err(DecodeError::Truncated {
                what,
                offset: self.pos,
                needed: n - (self.bytes.len() - self.pos),
            });
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    pub fn tag(&mut self, name: &str) -> Result<(), DecodeError> {
        let found = self.str("a section tag")?;
        if found != name {
            return Err(DecodeError::BadTag {
                expected: name.into(),
                found,
            });
        }
        Ok(())
    }
    pub fn u8(&mut self, what: &'static str) -> Result<u8, DecodeError> {
        Ok(self.take(1, what)?[0])
    }
    pub fn u64(&mut self, what: &'static str) -> Result<u64, DecodeError> {
        let b = self.take(8, what)?;
        Ok(u64::from_le_bytes(b.try_into().expect("8 bytes")))
    }
    pub fn u128(&mut self, what: &'static str) -> Result<u128, DecodeError> {
        let b = self.take(16, what)?;
        Ok(u128::from_le_bytes(b.try_into().expect("16 bytes")))
    }
    pub fn usize(&mut self, what: &'static str) -> Result<usize, DecodeError> {
        let v = self.u64(what)?;
        usize::try_from(v).map_err(|_| DecodeError::BadValue { what, value: v })
    }
    /// The count of a list whose elements are encoded in at least `elem` bytes each: refused
    /// (as truncated) when the bytes left cannot hold that many, so that a damaged count never
    /// allocates more than the input's size.
    pub fn count(&mut self, elem: usize, what: &'static str) -> Result<usize, DecodeError> {
        self.len(elem, what)
    }
    /// A length that must fit in the bytes left (each element at least `elem` bytes).
    fn len(&mut self, elem: usize, what: &'static str) -> Result<usize, DecodeError> {
        let n = self.usize(what)?;
        if n.saturating_mul(elem) > self.bytes.len() - self.pos {
            return Err(DecodeError::Truncated {
                what,
                offset: self.pos,
                needed: n.saturating_mul(elem) - (self.bytes.len() - self.pos),
            });
        }
        Ok(n)
    }
    pub fn bool(&mut self, what: &'static str) -> Result<bool, DecodeError> {
        match self.u8(what)? {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(DecodeError::BadValue {
                what,
                value: v as u64,
            }),
        }
    }
    pub fn f64(&mut self, what: &'static str) -> Result<f64, DecodeError> {
        Ok(f64::from_bits(self.u64(what)?))
    }
    pub fn v3(&mut self, what: &'static str) -> Result<[f64; 3], DecodeError> {
        Ok([self.f64(what)?, self.f64(what)?, self.f64(what)?])
    }
    pub fn opt_f64(&mut self, what: &'static str) -> Result<Option<f64>, DecodeError> {
        let some = self.bool(what)?;
        let v = self.f64(what)?;
        Ok(some.then_some(v))
    }
    pub fn str(&mut self, what: &'static str) -> Result<String, DecodeError> {
        let n = self.len(1, what)?;
        Ok(String::from_utf8_lossy(self.take(n, what)?).into_owned())
    }
    pub fn bytes(&mut self, what: &'static str) -> Result<Vec<u8>, DecodeError> {
        let n = self.len(1, what)?;
        Ok(self.take(n, what)?.to_vec())
    }
    pub fn f64s(&mut self, what: &'static str) -> Result<Vec<f64>, DecodeError> {
        let n = self.len(8, what)?;
        (0..n).map(|_| self.f64(what)).collect()
    }
    pub fn u32s(&mut self, what: &'static str) -> Result<Vec<u32>, DecodeError> {
        let n = self.len(4, what)?;
        (0..n)
            .map(|_| {
                let b = self.take(4, what)?;
                Ok(u32::from_le_bytes(b.try_into().expect("4 bytes")))
            })
            .collect()
    }
    pub fn v3s(&mut self, what: &'static str) -> Result<Vec<[f64; 3]>, DecodeError> {
        let n = self.len(24, what)?;
        (0..n).map(|_| self.v3(what)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_round_trip_bit_for_bit() {
        let mut e = Enc::new();
        e.tag("t");
        e.f64(0.1 + 0.2);
        e.f64(-0.0);
        e.f64(f64::INFINITY);
        e.opt_f64(None);
        e.opt_f64(Some(f64::MIN_POSITIVE / 3.0));
        e.u128(u128::MAX - 5);
        e.v3s(&[[1e-300, 2.5, -3.0]]);
        e.u32s(&[7, u32::MAX]);
        e.str("x-min");
        let mut d = Dec::new(&e.bytes);
        d.tag("t").unwrap();
        assert_eq!(d.f64("a").unwrap().to_bits(), (0.1f64 + 0.2).to_bits());
        assert_eq!(d.f64("b").unwrap().to_bits(), (-0.0f64).to_bits());
        assert_eq!(d.f64("c").unwrap(), f64::INFINITY);
        assert_eq!(d.opt_f64("d").unwrap(), None);
        assert_eq!(d.opt_f64("e").unwrap(), Some(f64::MIN_POSITIVE / 3.0));
        assert_eq!(d.u128("f").unwrap(), u128::MAX - 5);
        assert_eq!(d.v3s("g").unwrap(), vec![[1e-300, 2.5, -3.0]]);
        assert_eq!(d.u32s("h").unwrap(), vec![7, u32::MAX]);
        assert_eq!(d.str("i").unwrap(), "x-min");
        assert!(d.is_done());
    }

    #[test]
    fn truncated_and_out_of_step_input_is_an_error() {
        let mut e = Enc::new();
        e.tag("particles");
        e.f64s(&[1.0, 2.0]);
        let cut = &e.bytes[..e.bytes.len() - 3];
        let mut d = Dec::new(cut);
        d.tag("particles").unwrap();
        assert_eq!(
            d.f64s("positions").unwrap_err().to_string(),
            "truncated: needed 3 more bytes at offset 25 while reading positions"
        );
        let mut d = Dec::new(&e.bytes);
        assert_eq!(
            d.tag("flow").unwrap_err().to_string(),
            "expected section 'flow', found 'particles'"
        );
    }
}
