//! Raw voxel volumes (headerless or fixed-header binary, optionally gzip-compressed): read and write.
//!
//! A raw file holds `dims[0] * dims[1] * dims[2]` samples, x fastest, then y, then z, after
//! `header_bytes` bytes that are skipped. Gzip is detected by the magic bytes `1f 8b`; a name
//! ending in `.gz` must hold gzip data. The header is counted in the decompressed stream.
//! The size check is exact: fewer bytes than the dims need, or more, are both errors. A file is
//! checked against the dims before it is read (and must be a regular file); a gzip stream is
//! inflated no further than one byte past what the dims need.

use std::fs::File;
use std::io::{self, BufRead, BufReader, BufWriter, Read, Write};
use std::path::Path;

use flate2::read::MultiGzDecoder;

use super::error::{ImageError, ImageErrorKind, Result};
use super::source::{open_regular, Role};
use super::voxel::Samples;
use crate::geom::Dims;

/// Type of one stored sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SampleType {
    U8,
    U16,
    F32,
}

impl SampleType {
    /// Bytes per sample.
    pub fn bytes(self) -> usize {
        match self {
            SampleType::U8 => 1,
            SampleType::U16 => 2,
            SampleType::F32 => 4,
        }
    }

    /// "u8", "u16" or "f32" (as in [`Samples::type_name`]).
    pub fn name(self) -> &'static str {
        match self {
            SampleType::U8 => "u8",
            SampleType::U16 => "u16",
            SampleType::F32 => "f32",
        }
    }

    /// The type of stored samples.
    pub fn of(samples: &Samples) -> SampleType {
        match samples {
            Samples::U8(_) => SampleType::U8,
            Samples::U16(_) => SampleType::U16,
            Samples::F32(_) => SampleType::F32,
        }
    }
}

/// Byte order of multi-byte samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ByteOrder {
    /// Least significant byte first (x86, ARM; the usual case).
    #[default]
    Little,
    /// Most significant byte first ("MSB", network order).
    Big,
}

/// How the samples of a raw file are laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RawLayout {
    /// Voxels along x, y, z.
    pub dims: Dims,
    pub sample: SampleType,
    pub byte_order: ByteOrder,
    /// Bytes skipped before the first sample (counted after decompression).
    pub header_bytes: usize,
}

/// Reads raw samples from `reader` (gzip-compressed or not); `name` names the source in errors.
///
/// The reader's length is not known, so memory grows with the bytes that arrive and never past
/// what the dims need; a compressed stream is inflated no further than one byte past them.
/// An uncompressed stream is read to its end to count surplus bytes (without storing them).
pub fn read_raw_from_reader<R: Read>(reader: R, name: &str, layout: &RawLayout) -> Result<Samples> {
    read_raw_source(reader, name, layout, None)
}

/// Reads a raw file (gzip when it is gzip data, see the module doc). The path must be a regular
/// file; an uncompressed file's length is checked against the dims before anything is read.
pub fn read_raw(path: &Path, layout: &RawLayout) -> Result<Samples> {
    let name = path.display().to_string();
    let source = open_regular(path, &name, Role::Image)?;
    read_raw_source(source.file, &name, layout, Some(source.len))
}

/// [`read_raw_from_reader`], with the source's length in bytes when it is known.
fn read_raw_source<R: Read>(
    reader: R,
    name: &str,
    layout: &RawLayout,
    len: Option<u64>,
) -> Result<Samples> {
    let need = payload_bytes(
        name,
        layout.dims,
        layout.sample.name(),
        layout.sample.bytes(),
    )?;
    let mut reader = BufReader::with_capacity(1 << 16, reader);
    let head = reader
        .fill_buf()
        .map_err(|e| ImageError::io(name, "cannot read", e))?;
    let is_gzip = head.len() >= 2 && head[0] == 0x1f && head[1] == 0x8b;
    let mut what = PayloadSpec {
        dims: layout.dims,
        sample: layout.sample.name(),
        header_bytes: layout.header_bytes,
        compression: None,
        source_len: len,
    };
    let bytes = if is_gzip {
        what.compression = Some("gzip");
        what.source_len = None;
        let gz = BufReader::with_capacity(1 << 16, MultiGzDecoder::new(reader));
        read_payload(gz, name, need, &what)?
    } else if name.to_ascii_lowercase().ends_with(".gz") {
        return Err(ImageError::invalid(
            name,
            "the name ends in .gz but the file does not start with the gzip magic bytes 1f 8b",
        ));
    } else {
        read_payload(reader, name, need, &what)?
    };
    Ok(decode_samples(bytes, layout.sample, layout.byte_order))
}

/// Bytes taken by `dims` samples of `sample_bytes` bytes each, or an error when the product
/// overflows (`sample` names the type in it).
pub(crate) fn payload_bytes(
    name: &str,
    dims: Dims,
    sample: &'static str,
    sample_bytes: usize,
) -> Result<usize> {
    crate::geom::checked_volume(dims)
        .and_then(|n| n.checked_mul(sample_bytes))
        .ok_or_else(|| ImageError::new(name, ImageErrorKind::DimsOverflow { dims, sample }))
}

/// What a payload is, for the size-check errors.
pub(crate) struct PayloadSpec {
    pub dims: Dims,
    pub sample: &'static str,
    pub header_bytes: usize,
    /// "gzip" or "zlib" when the stream is compressed.
    pub compression: Option<&'static str>,
    /// Bytes in the source, header included, when known (an uncompressed regular file): then
    /// the size is checked before anything is allocated or read.
    pub source_len: Option<u64>,
}

/// Skips `spec.header_bytes`, reads exactly `need` bytes and checks that nothing follows.
///
/// With `spec.source_len` known the sizes are compared first and exactly `need` bytes are
/// allocated; otherwise the buffer grows with the data read, up to `need`, so that a header's
/// claim costs no memory until the data are there.
pub(crate) fn read_payload<R: Read>(
    mut reader: R,
    name: &str,
    need: usize,
    spec: &PayloadSpec,
) -> Result<Vec<u8>> {
    let map_err = |e: io::Error| stream_error(name, spec.compression, e);
    let header = spec.header_bytes as u64;
    let too_short = |got: u64| {
        ImageError::new(
            name,
            ImageErrorKind::TooShort {
                got,
                need: need as u64,
                header_bytes: spec.header_bytes,
                dims: spec.dims,
                sample: spec.sample,
            },
        )
    };
    let too_long = |got: u64| {
        ImageError::new(
            name,
            ImageErrorKind::TooLong {
                got,
                need: need as u64,
                header_bytes: spec.header_bytes,
                dims: spec.dims,
                sample: spec.sample,
            },
        )
    };
    let short_header = |got: u64| {
        ImageError::invalid(
            name,
            format!(
                "file holds {got} bytes, less than its {}-byte header",
                spec.header_bytes
            ),
        )
    };
    if let Some(len) = spec.source_len {
        if len < header {
            return Err(short_header(len));
        }
        match (len - header).cmp(&(need as u64)) {
            std::cmp::Ordering::Less => return Err(too_short(len - header)),
            std::cmp::Ordering::Greater => return Err(too_long(len - header)),
            std::cmp::Ordering::Equal => {}
        }
    }
    let skipped = io::copy(&mut reader.by_ref().take(header), &mut io::sink()).map_err(map_err)?;
    if skipped < header {
        return Err(short_header(skipped));
    }
    // the whole payload at once when the file is known to hold it, else 1 MiB to start with
    let first = match spec.source_len {
        Some(_) => need,
        None => need.min(1 << 20),
    };
    let no_memory = |n: usize| {
        ImageError::invalid(
            name,
            format!(
                "cannot allocate {n} bytes for dims {:?} of {}",
                spec.dims, spec.sample
            ),
        )
    };
    let buf = read_growing(&mut reader, need, first, no_memory, map_err)?;
    if buf.len() < need {
        return Err(too_short(buf.len() as u64));
    }
    match spec.compression {
        // a compressed stream is inflated no further than one byte past the payload
        Some(c) => {
            let mut one = [0u8; 1];
            if read_full(&mut reader, &mut one).map_err(map_err)? > 0 {
                return Err(ImageError::new(
                    name,
                    ImageErrorKind::StreamTooLong {
                        compression: c,
                        need: need as u64,
                        header_bytes: spec.header_bytes,
                        dims: spec.dims,
                        sample: spec.sample,
                    },
                ));
            }
        }
        None => {
            let extra = io::copy(&mut reader, &mut io::sink()).map_err(map_err)?;
            if extra > 0 {
                return Err(too_long(need as u64 + extra));
            }
        }
    }
    Ok(buf)
}

/// Reads up to `need` bytes into a buffer that starts with room for `first` and grows (at most
/// doubling, never past `need`) only as data arrive; `no_memory` makes the error for an
/// allocation of n bytes that failed.
pub(crate) fn read_growing<R: Read>(
    reader: &mut R,
    need: usize,
    first: usize,
    no_memory: impl Fn(usize) -> ImageError,
    map_err: impl Fn(io::Error) -> ImageError,
) -> Result<Vec<u8>> {
    let mut buf: Vec<u8> = Vec::new();
    let first = first.min(need);
    buf.try_reserve_exact(first).map_err(|_| no_memory(first))?;
    while buf.len() < need {
        if buf.len() == buf.capacity() {
            let add = buf.capacity().max(1 << 16).min(need - buf.len());
            buf.try_reserve_exact(add)
                .map_err(|_| no_memory(buf.len() + add))?;
        }
        let start = buf.len();
        let end = buf.capacity().min(need);
        buf.resize(end, 0);
        let n = read_full(reader, &mut buf[start..end]).map_err(&map_err)?;
        buf.truncate(start + n);
        if n < end - start {
            break;
        }
    }
    Ok(buf)
}

/// Fills `buf` as far as the reader allows; returns the number of bytes read.
fn read_full<R: Read>(reader: &mut R, buf: &mut [u8]) -> io::Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        match reader.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}

/// Turns an I/O error of a (possibly compressed) stream into an `ImageError`.
pub(crate) fn stream_error(
    name: &str,
    compression: Option<&'static str>,
    e: io::Error,
) -> ImageError {
    match compression {
        Some(c) if e.kind() == io::ErrorKind::UnexpectedEof => {
            ImageError::new(name, ImageErrorKind::TruncatedStream(c))
        }
        Some(c)
            if matches!(
                e.kind(),
                io::ErrorKind::InvalidInput | io::ErrorKind::InvalidData
            ) =>
        {
            ImageError::invalid(name, format!("corrupt {c} stream: {e}"))
        }
        _ => ImageError::io(name, "cannot read", e),
    }
}

/// Decodes stored bytes (whose length is a multiple of the sample size) into samples.
pub(crate) fn decode_samples(bytes: Vec<u8>, sample: SampleType, order: ByteOrder) -> Samples {
    match sample {
        SampleType::U8 => Samples::U8(bytes),
        SampleType::U16 => Samples::U16(
            bytes
                .chunks_exact(2)
                .map(|c| {
                    let b = [c[0], c[1]];
                    match order {
                        ByteOrder::Little => u16::from_le_bytes(b),
                        ByteOrder::Big => u16::from_be_bytes(b),
                    }
                })
                .collect(),
        ),
        SampleType::F32 => Samples::F32(
            bytes
                .chunks_exact(4)
                .map(|c| {
                    let b = [c[0], c[1], c[2], c[3]];
                    match order {
                        ByteOrder::Little => f32::from_le_bytes(b),
                        ByteOrder::Big => f32::from_be_bytes(b),
                    }
                })
                .collect(),
        ),
    }
}

/// Writes the samples, x fastest, without header, in `order`, to `writer`.
pub fn write_raw_to_writer<W: Write>(
    mut writer: W,
    samples: &Samples,
    order: ByteOrder,
) -> io::Result<()> {
    const CHUNK: usize = 1 << 14;
    match samples {
        Samples::U8(v) => writer.write_all(v)?,
        Samples::U16(v) => {
            let mut buf = Vec::with_capacity(CHUNK * 2);
            for chunk in v.chunks(CHUNK) {
                buf.clear();
                for &x in chunk {
                    buf.extend_from_slice(&match order {
                        ByteOrder::Little => x.to_le_bytes(),
                        ByteOrder::Big => x.to_be_bytes(),
                    });
                }
                writer.write_all(&buf)?;
            }
        }
        Samples::F32(v) => {
            let mut buf = Vec::with_capacity(CHUNK * 4);
            for chunk in v.chunks(CHUNK) {
                buf.clear();
                for &x in chunk {
                    buf.extend_from_slice(&match order {
                        ByteOrder::Little => x.to_le_bytes(),
                        ByteOrder::Big => x.to_be_bytes(),
                    });
                }
                writer.write_all(&buf)?;
            }
        }
    }
    writer.flush()
}

/// Writes a raw file (gzip-compressed when the name ends in `.gz`), atomically.
pub fn write_raw(path: &Path, samples: &Samples, order: ByteOrder) -> Result<()> {
    let gz = path.to_string_lossy().to_ascii_lowercase().ends_with(".gz");
    let tmp = write_temp_beside(path, |w| {
        if gz {
            let mut enc = flate2::write::GzEncoder::new(w, flate2::Compression::default());
            write_raw_to_writer(&mut enc, samples, order)?;
            enc.finish()?.flush()
        } else {
            write_raw_to_writer(w, samples, order)
        }
    })?;
    persist(tmp, path)
}

/// Writes a file under a temporary name in the folder of `path`; [`persist`] renames it into place.
pub(crate) fn write_temp_beside(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<&mut File>) -> io::Result<()>,
) -> Result<tempfile::NamedTempFile> {
    let name = path.display().to_string();
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::Builder::new()
        .prefix(".poretrap-")
        .suffix(".part")
        .tempfile_in(dir)
        .map_err(|e| ImageError::io(&name, "cannot create a temporary file beside", e))?;
    {
        let mut w = BufWriter::with_capacity(1 << 16, tmp.as_file_mut());
        write(&mut w).map_err(|e| ImageError::io(&name, "cannot write", e))?;
        w.flush()
            .map_err(|e| ImageError::io(&name, "cannot write", e))?;
    }
    Ok(tmp)
}

/// Renames a finished temporary file to `path` (replacing an older file).
pub(crate) fn persist(tmp: tempfile::NamedTempFile, path: &Path) -> Result<()> {
    // temporary files are created private (0600); an output file is an ordinary file
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let _ = tmp
            .as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644));
    }
    tmp.persist(path).map(|_| ()).map_err(|e| {
        ImageError::io(
            path.display().to_string(),
            "cannot rename into place",
            e.error,
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn layout(dims: Dims, sample: SampleType, byte_order: ByteOrder) -> RawLayout {
        RawLayout {
            dims,
            sample,
            byte_order,
            header_bytes: 0,
        }
    }

    fn sample_sets() -> Vec<Samples> {
        vec![
            Samples::U8((0..24).map(|i| (i * 7 % 256) as u8).collect()),
            Samples::U16((0..24).map(|i| (i * 2741 % 65536) as u16).collect()),
            Samples::F32((0..24).map(|i| i as f32 * 0.37 - 3.0).collect()),
        ]
    }

    #[test]
    fn round_trip_every_type_and_byte_order_in_memory_and_on_disk() {
        let dir = tempfile::tempdir().unwrap();
        for s in sample_sets() {
            for order in [ByteOrder::Little, ByteOrder::Big] {
                let l = layout([2, 3, 4], SampleType::of(&s), order);
                let mut bytes = Vec::new();
                write_raw_to_writer(&mut bytes, &s, order).unwrap();
                assert_eq!(bytes.len(), 24 * l.sample.bytes());
                let back = read_raw_from_reader(Cursor::new(&bytes), "mem.raw", &l).unwrap();
                assert_eq!(back, s);
                for name in ["v.raw", "v.raw.gz"] {
                    let p = dir.path().join(name);
                    write_raw(&p, &s, order).unwrap();
                    assert_eq!(read_raw(&p, &l).unwrap(), s, "{name} {order:?}");
                }
            }
        }
    }

    #[test]
    fn big_endian_u16_is_msb_first() {
        let l = layout([2, 1, 1], SampleType::U16, ByteOrder::Big);
        let s = read_raw_from_reader(Cursor::new(vec![1u8, 2, 0, 5]), "b.raw", &l).unwrap();
        assert_eq!(s, Samples::U16(vec![0x0102, 5]));
    }

    #[test]
    fn header_bytes_are_skipped() {
        let mut data = vec![9u8; 16];
        data.extend_from_slice(&[1, 2, 3, 4]);
        let mut l = layout([2, 2, 1], SampleType::U8, ByteOrder::Little);
        l.header_bytes = 16;
        let s = read_raw_from_reader(Cursor::new(data), "h.raw", &l).unwrap();
        assert_eq!(s, Samples::U8(vec![1, 2, 3, 4]));
    }

    #[test]
    fn truncated_raw_is_a_clear_error() {
        let l = layout([200, 200, 200], SampleType::U8, ByteOrder::Little);
        let e =
            read_raw_from_reader(Cursor::new(vec![0u8; 7_999_999]), "berea.raw", &l).unwrap_err();
        assert_eq!(
            e.to_string(),
            "berea.raw: file holds 7999999 bytes but dims [200, 200, 200] of u8 need 8000000 \
             (the file is truncated, or the dims are too large)"
        );
    }

    #[test]
    fn dims_that_do_not_match_the_file_are_a_clear_error() {
        let l = layout([10, 10, 10], SampleType::U16, ByteOrder::Little);
        let e = read_raw_from_reader(Cursor::new(vec![0u8; 2004]), "x.raw", &l).unwrap_err();
        assert_eq!(
            e.to_string(),
            "x.raw: file holds 2004 bytes but dims [10, 10, 10] of u16 need 2000 \
             (the dims, sample type or header size do not match the file)"
        );
    }

    #[test]
    fn truncated_gzip_stream_is_a_clear_error() {
        let s = Samples::U8((0..100_000).map(|i| (i % 251) as u8).collect());
        let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        write_raw_to_writer(&mut enc, &s, ByteOrder::Little).unwrap();
        let gz = enc.finish().unwrap();
        let cut = &gz[..gz.len() / 2];
        let l = layout([100, 100, 10], SampleType::U8, ByteOrder::Little);
        let e = read_raw_from_reader(Cursor::new(cut), "x.raw.gz", &l).unwrap_err();
        assert_eq!(e.to_string(), "x.raw.gz: truncated gzip stream");
        // complete stream, wrong dims: the size is checked on the decompressed data
        let l = layout([100, 100, 11], SampleType::U8, ByteOrder::Little);
        let e = read_raw_from_reader(Cursor::new(&gz), "x.raw.gz", &l).unwrap_err();
        assert!(e
            .to_string()
            .starts_with("x.raw.gz: file holds 100000 bytes but dims [100, 100, 11]"));
    }

    #[test]
    fn gz_name_without_gzip_data_is_an_error() {
        let l = layout([2, 1, 1], SampleType::U8, ByteOrder::Little);
        let e = read_raw_from_reader(Cursor::new(vec![0u8, 0]), "x.raw.gz", &l).unwrap_err();
        assert!(e.to_string().contains("gzip magic bytes"), "{e}");
    }

    #[test]
    fn missing_file_names_the_file() {
        let l = layout([2, 1, 1], SampleType::U8, ByteOrder::Little);
        let e = read_raw(Path::new("/nonexistent/nope.raw"), &l).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("/nonexistent/nope.raw: cannot open: "),
            "{e}"
        );
    }
}
