//! MetaImage (ITK) images: `.mhd` header + data file, or `.mha` with the data inline; read and write.
//!
//! Keys read: `NDims` (2 or 3), `DimSize`, `ElementType` (`MET_UCHAR`, `MET_USHORT`,
//! `MET_FLOAT`, and the signed `MET_CHAR` / `MET_SHORT`, which are kept exact: as `u8` / `u16`
//! when no sample is negative, else as `f32`), `ElementSpacing`, `ElementByteOrderMSB` /
//! `BinaryDataByteOrderMSB`, `HeaderSize` (bytes skipped in the data file; `-1` means the data
//! are the last bytes of the file), `CompressedData` (zlib), `ElementDataFile` (a file name
//! relative to the header's folder, or `LOCAL` for data following the header in the same file;
//! it must be the last key). `ElementNumberOfChannels` must be 1. Other keys are ignored.
//!
//! **`ElementSpacing` is in millimetres** (the ITK / 3D Slicer convention);
//! [`VoxelImage::voxel_size`] is in metres. Voxels must be cubic (equal spacings).
//!
//! The writer writes `NAME.mhd` + `NAME.raw` beside it (little endian, uncompressed), or a single
//! `.mha`, each through a temporary file renamed into place (the `.raw` first).

use std::io::{BufRead, BufReader, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use flate2::read::ZlibDecoder;

use super::error::{ImageError, ImageErrorKind, Result};
use super::raw::{
    decode_samples, payload_bytes, persist, read_payload, write_raw_to_writer, write_temp_beside,
    ByteOrder, PayloadSpec, SampleType,
};
use super::source::{open_regular, Role};
use super::voxel::{Samples, VoxelImage};
use crate::geom::Dims;

/// The MetaImage element types poretrap reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MetElement {
    /// `MET_UCHAR`, u8.
    UChar,
    /// `MET_CHAR`, i8.
    Char,
    /// `MET_USHORT`, u16.
    UShort,
    /// `MET_SHORT`, i16.
    Short,
    /// `MET_FLOAT`, f32.
    Float,
}

impl MetElement {
    pub fn bytes(self) -> usize {
        match self {
            MetElement::UChar | MetElement::Char => 1,
            MetElement::UShort | MetElement::Short => 2,
            MetElement::Float => 4,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            MetElement::UChar => "MET_UCHAR",
            MetElement::Char => "MET_CHAR",
            MetElement::UShort => "MET_USHORT",
            MetElement::Short => "MET_SHORT",
            MetElement::Float => "MET_FLOAT",
        }
    }

    fn parse(s: &str) -> Option<MetElement> {
        Some(match s {
            "MET_UCHAR" => MetElement::UChar,
            "MET_CHAR" => MetElement::Char,
            "MET_USHORT" => MetElement::UShort,
            "MET_SHORT" => MetElement::Short,
            "MET_FLOAT" => MetElement::Float,
            _ => return None,
        })
    }

    fn of(sample: SampleType) -> MetElement {
        match sample {
            SampleType::U8 => MetElement::UChar,
            SampleType::U16 => MetElement::UShort,
            SampleType::F32 => MetElement::Float,
        }
    }
}

/// Where the data start in the data file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MhdHeaderSize {
    /// Skip this many bytes (`HeaderSize = n`; 0 when absent).
    Bytes(usize),
    /// `HeaderSize = -1`: the data are the last bytes of the file.
    AtEnd,
}

/// Where the data are.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum MhdDataFile {
    /// `ElementDataFile = LOCAL`: right after the header, in the same file.
    Local,
    /// A file name, relative to the header's folder (or absolute).
    File(String),
}

/// A parsed MetaImage header.
#[derive(Clone, Debug, PartialEq)]
pub struct MhdHeader {
    pub dims: Dims,
    pub element: MetElement,
    /// `ElementSpacing`, mm (x, y, z), when given.
    pub spacing_mm: Option<[f64; 3]>,
    pub byte_order: ByteOrder,
    pub header_size: MhdHeaderSize,
    /// zlib-compressed data.
    pub compressed: bool,
    pub data_file: MhdDataFile,
}

const ELEMENT_TYPES: &str = "MET_UCHAR, MET_CHAR, MET_USHORT, MET_SHORT, MET_FLOAT";

/// Parses the text of a MetaImage header; `name` names the file in errors. Parsing stops at
/// `ElementDataFile` (anything after it is data).
pub fn parse_mhd_header(text: &str, name: &str) -> Result<MhdHeader> {
    let bad = |msg: String| ImageError::invalid(name, msg);
    let mut ndims: Option<usize> = None;
    let mut dim_size: Option<Vec<usize>> = None;
    let mut element: Option<MetElement> = None;
    let mut spacing: Option<Vec<f64>> = None;
    let mut msb = false;
    let mut header_size = MhdHeaderSize::Bytes(0);
    let mut compressed = false;
    let mut data_file: Option<MhdDataFile> = None;

    for (lineno, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let Some((key, value)) = line.split_once('=') else {
            return Err(bad(format!(
                "line {}: expected 'Key = Value', found '{line}'",
                lineno + 1
            )));
        };
        let (key, value) = (key.trim(), value.trim());
        let numbers = |count: Option<usize>| -> Result<Vec<f64>> {
            let v: std::result::Result<Vec<f64>, _> =
                value.split_whitespace().map(str::parse::<f64>).collect();
            let v =
                v.map_err(|_| bad(format!("key '{key}' must hold numbers, found '{value}'")))?;
            if let Some(n) = count {
                if v.len() != n {
                    return Err(bad(format!(
                        "key '{key}' must hold {n} numbers (NDims), found '{value}'"
                    )));
                }
            }
            Ok(v)
        };
        let boolean = || -> Result<bool> {
            match value.to_ascii_lowercase().as_str() {
                "true" | "1" => Ok(true),
                "false" | "0" => Ok(false),
                _ => Err(bad(format!(
                    "key '{key}' must be True or False, found '{value}'"
                ))),
            }
        };
        match key.to_ascii_lowercase().as_str() {
            "ndims" => {
                let n: usize = value
                    .parse()
                    .map_err(|_| bad(format!("key 'NDims' must be 2 or 3, found '{value}'")))?;
                if !(2..=3).contains(&n) {
                    return Err(bad(format!("key 'NDims' must be 2 or 3, found {n}")));
                }
                ndims = Some(n);
            }
            "dimsize" => {
                let v: std::result::Result<Vec<usize>, _> =
                    value.split_whitespace().map(str::parse::<usize>).collect();
                let v = v.map_err(|_| {
                    bad(format!(
                        "key 'DimSize' must hold positive integers, found '{value}'"
                    ))
                })?;
                dim_size = Some(v);
            }
            "elementtype" => {
                element = Some(MetElement::parse(value).ok_or_else(|| {
                    bad(format!(
                        "ElementType {value} is not supported (supported: {ELEMENT_TYPES})"
                    ))
                })?);
            }
            "elementspacing" => spacing = Some(numbers(None)?),
            "elementbyteordermsb" | "binarydatabyteordermsb" => msb = boolean()?,
            "compresseddata" => compressed = boolean()?,
            "binarydata" if !boolean()? => {
                return Err(bad(
                    "BinaryData = False (ASCII data) is not supported".into()
                ));
            }
            "objecttype" if !value.eq_ignore_ascii_case("image") => {
                return Err(bad(format!("ObjectType must be Image, found '{value}'")));
            }
            "elementnumberofchannels" if value != "1" => {
                return Err(bad(format!(
                    "ElementNumberOfChannels must be 1 (grey images only), found '{value}'"
                )));
            }
            "headersize" => {
                let h: i64 = value.parse().map_err(|_| {
                    bad(format!(
                        "key 'HeaderSize' must be an integer, found '{value}'"
                    ))
                })?;
                header_size = match h {
                    -1 => MhdHeaderSize::AtEnd,
                    h if h >= 0 => MhdHeaderSize::Bytes(h as usize),
                    _ => {
                        return Err(bad(format!(
                            "key 'HeaderSize' must be -1 or >= 0, found {h}"
                        )))
                    }
                };
            }
            "elementdatafile" => {
                if value.is_empty() {
                    return Err(bad("key 'ElementDataFile' is empty".into()));
                }
                if value.eq_ignore_ascii_case("local") {
                    data_file = Some(MhdDataFile::Local);
                } else if value.eq_ignore_ascii_case("list")
                    || value.split_whitespace().count() > 1
                    || value.contains('%')
                {
                    return Err(bad(format!(
                        "ElementDataFile '{value}' (a list of slice files) is not supported: \
                         give one data file or LOCAL"
                    )));
                } else {
                    data_file = Some(MhdDataFile::File(value.to_string()));
                }
                break;
            }
            _ => {}
        }
    }

    let missing = |k: &str| ImageError::new(name, ImageErrorKind::MissingKey(k.into()));
    let ndims = ndims.ok_or_else(|| missing("NDims"))?;
    let dim_size = dim_size.ok_or_else(|| missing("DimSize"))?;
    let element = element.ok_or_else(|| missing("ElementType"))?;
    let data_file = data_file.ok_or_else(|| missing("ElementDataFile"))?;
    if dim_size.len() != ndims || dim_size.contains(&0) {
        return Err(bad(format!(
            "DimSize must hold {ndims} positive integers (NDims = {ndims}), found {dim_size:?}"
        )));
    }
    let dims = [
        dim_size[0],
        dim_size[1],
        if ndims == 3 { dim_size[2] } else { 1 },
    ];
    let spacing_mm = match spacing {
        None => None,
        Some(s) => {
            if s.len() != ndims || s.iter().any(|&x| !(x.is_finite() && x > 0.0)) {
                return Err(bad(format!(
                    "ElementSpacing must hold {ndims} positive numbers (mm), found {s:?}"
                )));
            }
            Some([s[0], s[1], if ndims == 3 { s[2] } else { s[0] }])
        }
    };
    if compressed && header_size == MhdHeaderSize::AtEnd {
        return Err(bad(
            "HeaderSize = -1 cannot be used with CompressedData = True".into(),
        ));
    }
    Ok(MhdHeader {
        dims,
        element,
        spacing_mm,
        byte_order: if msb {
            ByteOrder::Big
        } else {
            ByteOrder::Little
        },
        header_size,
        compressed,
        data_file,
    })
}

/// The cubic voxel size, m, of a header (`None` without `ElementSpacing`).
pub fn voxel_size_m(header: &MhdHeader, name: &str) -> Result<Option<f64>> {
    let Some(s) = header.spacing_mm else {
        return Ok(None);
    };
    let isotropic = s.iter().all(|&x| (x - s[0]).abs() <= 1e-9 * s[0]);
    if !isotropic {
        return Err(ImageError::invalid(
            name,
            format!(
                "ElementSpacing {} {} {} (mm) is not isotropic: poretrap needs cubic voxels \
                 (set image.voxel_size to use one size anyway)",
                s[0], s[1], s[2]
            ),
        ));
    }
    Ok(Some(s[0] * 1e-3))
}

/// Reads the header lines of a MetaImage file, up to and including `ElementDataFile`;
/// the reader is left at the first byte after that line.
fn read_header_text<R: BufRead>(reader: &mut R, name: &str) -> Result<(String, u64)> {
    const MAX_HEADER: u64 = 1 << 20;
    let mut text = String::new();
    let mut consumed = 0u64;
    let mut line = Vec::new();
    loop {
        line.clear();
        let n = reader
            .by_ref()
            .take(MAX_HEADER)
            .read_until(b'\n', &mut line)
            .map_err(|e| ImageError::io(name, "cannot read", e))?;
        if n == 0 {
            break;
        }
        consumed += n as u64;
        let s = std::str::from_utf8(&line).map_err(|_| {
            ImageError::invalid(
                name,
                "the header is not text (a MetaImage header ends with the ElementDataFile key)",
            )
        })?;
        text.push_str(s);
        if s.trim_start()
            .to_ascii_lowercase()
            .starts_with("elementdatafile")
        {
            break;
        }
        if consumed > MAX_HEADER {
            return Err(ImageError::invalid(
                name,
                "header longer than 1 MiB without an ElementDataFile key",
            ));
        }
    }
    Ok((text, consumed))
}

/// Reads a `.mhd` or `.mha` image. The voxel size is `voxel_size` (m) when given, else the
/// file's `ElementSpacing` converted from mm. The header and the data file must be regular
/// files; the data size is checked against the header before the data are read.
pub fn read_mhd(path: &Path, voxel_size: Option<f64>) -> Result<VoxelImage> {
    let name = path.display().to_string();
    let source = open_regular(path, &name, Role::Image)?;
    let mut reader = BufReader::with_capacity(1 << 16, source.file);
    let (text, header_len) = read_header_text(&mut reader, &name)?;
    let header = parse_mhd_header(&text, &name)?;
    let voxel = match voxel_size {
        Some(v) => Some(v),
        None => voxel_size_m(&header, &name)?,
    };
    let samples = match &header.data_file {
        MhdDataFile::Local => read_data(
            reader,
            &name,
            &header,
            source.len.saturating_sub(header_len),
        )?,
        MhdDataFile::File(f) => {
            let data_path = data_file_path(path, f);
            let data_name = data_path.display().to_string();
            let data = open_regular(&data_path, &data_name, Role::MhdDataFile)?;
            read_data(
                BufReader::with_capacity(1 << 16, data.file),
                &data_name,
                &header,
                data.len,
            )?
        }
    };
    Ok(VoxelImage::new(header.dims, voxel, samples))
}

/// The data file named by `ElementDataFile`, relative to the header's folder.
fn data_file_path(header_path: &Path, file: &str) -> PathBuf {
    let f = Path::new(file);
    if f.is_absolute() {
        return f.to_path_buf();
    }
    match header_path.parent() {
        Some(dir) => dir.join(f),
        None => f.to_path_buf(),
    }
}

/// Reads the data of `header` from `reader`, which holds `available` bytes from its position
/// to its end: uncompressed data are size-checked before they are read, zlib data are inflated
/// no further than one byte past what the dims need.
fn read_data<R: Read + Seek>(
    mut reader: R,
    name: &str,
    header: &MhdHeader,
    available: u64,
) -> Result<Samples> {
    let sample = sample_name(header.element);
    let need = payload_bytes(name, header.dims, sample, header.element.bytes())?;
    let skip = match header.header_size {
        MhdHeaderSize::Bytes(n) => n,
        // the data are the last `need` bytes; a shorter file fails the size check below
        MhdHeaderSize::AtEnd => usize::try_from(available.saturating_sub(need as u64))
            .map_err(|_| ImageError::invalid(name, "the file is too large to address"))?,
    };
    let mut spec = PayloadSpec {
        dims: header.dims,
        sample,
        header_bytes: skip,
        compression: None,
        source_len: Some(available),
    };
    let bytes = if header.compressed {
        if skip as u64 > available {
            return Err(ImageError::invalid(
                name,
                format!(
                    "file holds {available} bytes, less than its {skip}-byte header (HeaderSize)"
                ),
            ));
        }
        reader
            .seek(SeekFrom::Current(skip as i64))
            .map_err(|e| ImageError::io(name, "cannot read", e))?;
        spec.header_bytes = 0;
        spec.compression = Some("zlib");
        spec.source_len = None;
        read_payload(ZlibDecoder::new(reader), name, need, &spec)?
    } else {
        read_payload(reader, name, need, &spec)?
    };
    Ok(decode_element(bytes, header.element, header.byte_order))
}

fn sample_name(e: MetElement) -> &'static str {
    match e {
        MetElement::UChar => "u8",
        MetElement::Char => "i8",
        MetElement::UShort => "u16",
        MetElement::Short => "i16",
        MetElement::Float => "f32",
    }
}

/// Signed types are kept exact: unsigned when no value is negative, else f32.
fn decode_element(bytes: Vec<u8>, element: MetElement, order: ByteOrder) -> Samples {
    match element {
        MetElement::UChar => decode_samples(bytes, SampleType::U8, order),
        MetElement::UShort => decode_samples(bytes, SampleType::U16, order),
        MetElement::Float => decode_samples(bytes, SampleType::F32, order),
        MetElement::Char => {
            if bytes.iter().all(|&b| b < 0x80) {
                Samples::U8(bytes)
            } else {
                Samples::F32(bytes.iter().map(|&b| b as i8 as f32).collect())
            }
        }
        MetElement::Short => {
            let v: Vec<i16> = bytes
                .chunks_exact(2)
                .map(|c| match order {
                    ByteOrder::Little => i16::from_le_bytes([c[0], c[1]]),
                    ByteOrder::Big => i16::from_be_bytes([c[0], c[1]]),
                })
                .collect();
            if v.iter().all(|&x| x >= 0) {
                Samples::U16(v.into_iter().map(|x| x as u16).collect())
            } else {
                Samples::F32(v.into_iter().map(f32::from).collect())
            }
        }
    }
}

/// Shortest decimal text of `x` rounded to 15 significant digits (hides binary noise of x * 1e3).
fn fmt_num(x: f64) -> String {
    let r: f64 = format!("{x:.14e}").parse().unwrap_or(x);
    format!("{r}")
}

/// The header text for `img` with its data in `data_file` (`"LOCAL"` for inline data).
pub fn mhd_header_text(img: &VoxelImage, data_file: &str) -> String {
    let [nx, ny, nz] = img.dims;
    let mut s = String::new();
    s.push_str("ObjectType = Image\nNDims = 3\nBinaryData = True\n");
    s.push_str("BinaryDataByteOrderMSB = False\nCompressedData = False\n");
    s.push_str("TransformMatrix = 1 0 0 0 1 0 0 0 1\nOffset = 0 0 0\nCenterOfRotation = 0 0 0\n");
    if let Some(v) = img.voxel_size {
        let mm = fmt_num(v * 1e3);
        s.push_str(&format!("ElementSpacing = {mm} {mm} {mm}\n"));
    }
    s.push_str(&format!("DimSize = {nx} {ny} {nz}\n"));
    s.push_str(&format!(
        "ElementType = {}\n",
        MetElement::of(SampleType::of(&img.samples)).name()
    ));
    s.push_str(&format!("ElementDataFile = {data_file}\n"));
    s
}

/// Writes `path_mhd` (a `.mhd` header) and the little-endian data as `.raw` beside it.
pub fn write_mhd(path_mhd: &Path, img: &VoxelImage) -> Result<()> {
    let raw_path = path_mhd.with_extension("raw");
    if raw_path == path_mhd {
        return Err(ImageError::invalid(
            path_mhd.display().to_string(),
            "a MetaImage header must not end in .raw (its data go to NAME.raw beside it)",
        ));
    }
    let raw_name = raw_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| ImageError::invalid(path_mhd.display().to_string(), "not a file name"))?;
    let raw_tmp = write_temp_beside(&raw_path, |w| {
        write_raw_to_writer(w, &img.samples, ByteOrder::Little)
    })?;
    let text = mhd_header_text(img, &raw_name);
    let mhd_tmp = write_temp_beside(path_mhd, |w| w.write_all(text.as_bytes()))?;
    persist(raw_tmp, &raw_path)?;
    persist(mhd_tmp, path_mhd)
}

/// Writes a single `.mha` file: header, then the little-endian data (`ElementDataFile = LOCAL`).
pub fn write_mha(path: &Path, img: &VoxelImage) -> Result<()> {
    let text = mhd_header_text(img, "LOCAL");
    let tmp = write_temp_beside(path, |w| {
        w.write_all(text.as_bytes())?;
        write_raw_to_writer(w, &img.samples, ByteOrder::Little)
    })?;
    persist(tmp, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn images() -> Vec<VoxelImage> {
        let dims = [3, 4, 5];
        vec![
            VoxelImage::new(
                dims,
                Some(5.345e-6),
                Samples::U8((0..60).map(|i| i as u8 * 3).collect()),
            ),
            VoxelImage::new(
                dims,
                None,
                Samples::U16((0..60).map(|i| i as u16 * 1000).collect()),
            ),
            VoxelImage::new(
                dims,
                Some(1e-3),
                Samples::F32((0..60).map(|i| i as f32 * -0.5).collect()),
            ),
        ]
    }

    fn same(a: &VoxelImage, b: &VoxelImage) {
        assert_eq!(a.dims, b.dims);
        assert_eq!(a.samples, b.samples);
        match (a.voxel_size, b.voxel_size) {
            (None, None) => {}
            (Some(x), Some(y)) => assert!((x - y).abs() <= 1e-12 * x, "{x} vs {y}"),
            other => panic!("voxel sizes differ: {other:?}"),
        }
    }

    #[test]
    fn mhd_and_mha_round_trip_every_type() {
        let dir = tempfile::tempdir().unwrap();
        for img in images() {
            let p = dir.path().join("img.mhd");
            write_mhd(&p, &img).unwrap();
            assert!(dir.path().join("img.raw").exists());
            same(&read_mhd(&p, None).unwrap(), &img);
            let p = dir.path().join("img.mha");
            write_mha(&p, &img).unwrap();
            same(&read_mhd(&p, None).unwrap(), &img);
        }
        // no temporary files are left behind
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names.len(), 3, "{names:?}");
    }

    #[test]
    fn spacing_is_millimetres() {
        let img = &images()[0];
        let text = mhd_header_text(img, "img.raw");
        assert!(
            text.contains("ElementSpacing = 0.005345 0.005345 0.005345\n"),
            "{text}"
        );
        let h = parse_mhd_header(&text, "x.mhd").unwrap();
        assert_eq!(voxel_size_m(&h, "x.mhd").unwrap(), Some(0.005345e-3));
    }

    fn write_file(p: &Path, bytes: &[u8]) {
        std::fs::write(p, bytes).unwrap();
    }

    #[test]
    fn big_endian_signed_compressed_and_header_size() {
        let dir = tempfile::tempdir().unwrap();
        // MET_SHORT, big endian, with a negative value -> f32
        let vals: [i16; 4] = [-2, 0, 300, 7];
        let data: Vec<u8> = vals.iter().flat_map(|v| v.to_be_bytes()).collect();
        write_file(&dir.path().join("s.raw"), &data);
        write_file(
            &dir.path().join("s.mhd"),
            b"NDims = 3\nDimSize = 2 2 1\nElementType = MET_SHORT\nElementByteOrderMSB = True\nElementDataFile = s.raw\n",
        );
        let img = read_mhd(&dir.path().join("s.mhd"), None).unwrap();
        assert_eq!(img.samples, Samples::F32(vec![-2.0, 0.0, 300.0, 7.0]));
        assert_eq!(img.voxel_size, None);

        // MET_CHAR without negatives -> u8; zlib-compressed; HeaderSize bytes skipped before it
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        z.write_all(&[1, 2, 3, 4, 5, 6]).unwrap();
        let mut data = vec![0xAAu8; 10];
        data.extend(z.finish().unwrap());
        write_file(&dir.path().join("c.zraw"), &data);
        write_file(
            &dir.path().join("c.mhd"),
            b"ObjectType = Image\nNDims = 3\nDimSize = 3 2 1\nElementType = MET_CHAR\nHeaderSize = 10\nCompressedData = True\nElementSpacing = 0.01 0.01 0.01\nElementDataFile = c.zraw\n",
        );
        let img = read_mhd(&dir.path().join("c.mhd"), None).unwrap();
        assert_eq!(img.samples, Samples::U8(vec![1, 2, 3, 4, 5, 6]));
        assert!((img.voxel_size.unwrap() - 1e-5).abs() < 1e-18);

        // HeaderSize = -1: the data are the last bytes of the file
        let mut data = b"junk header".to_vec();
        data.extend([9u8, 8, 7, 6]);
        write_file(&dir.path().join("e.raw"), &data);
        write_file(
            &dir.path().join("e.mhd"),
            b"NDims = 2\nDimSize = 2 2\nElementType = MET_UCHAR\nHeaderSize = -1\nElementDataFile = e.raw\n",
        );
        let img = read_mhd(&dir.path().join("e.mhd"), Some(2e-6)).unwrap();
        assert_eq!(img.dims, [2, 2, 1]);
        assert_eq!(img.samples, Samples::U8(vec![9, 8, 7, 6]));
        assert_eq!(img.voxel_size, Some(2e-6));
    }

    #[test]
    fn big_endian_data_of_every_type() {
        let dir = tempfile::tempdir().unwrap();
        for img in images() {
            let mut data = Vec::new();
            write_raw_to_writer(&mut data, &img.samples, ByteOrder::Big).unwrap();
            write_file(&dir.path().join("be.raw"), &data);
            let text = mhd_header_text(&img, "be.raw").replace(
                "BinaryDataByteOrderMSB = False",
                "BinaryDataByteOrderMSB = True",
            );
            write_file(&dir.path().join("be.mhd"), text.as_bytes());
            same(&read_mhd(&dir.path().join("be.mhd"), None).unwrap(), &img);
        }
        let e = write_mhd(&dir.path().join("x.raw"), &images()[0]).unwrap_err();
        assert!(e.to_string().contains("must not end in .raw"), "{e}");
    }

    #[test]
    fn missing_key_is_a_clear_error() {
        let e = parse_mhd_header(
            "NDims = 3\nElementType = MET_UCHAR\nElementDataFile = x.raw\n",
            "x.mhd",
        )
        .unwrap_err();
        assert_eq!(e.to_string(), "x.mhd: missing key 'DimSize'");
    }

    #[test]
    fn header_errors_say_what_was_expected() {
        let e = parse_mhd_header(
            "NDims = 3\nDimSize = 2 2 2\nElementType = MET_DOUBLE\nElementDataFile = x.raw\n",
            "x.mhd",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "x.mhd: ElementType MET_DOUBLE is not supported (supported: MET_UCHAR, MET_CHAR, \
             MET_USHORT, MET_SHORT, MET_FLOAT)"
        );
        let e = parse_mhd_header(
            "NDims = 3\nDimSize = 2 2\nElementType = MET_UCHAR\nElementDataFile = x.raw\n",
            "x.mhd",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "x.mhd: DimSize must hold 3 positive integers (NDims = 3), found [2, 2]"
        );
        let h = parse_mhd_header(
            "NDims = 3\nDimSize = 2 2 2\nElementSpacing = 1 1 2\nElementType = MET_UCHAR\nElementDataFile = x.raw\n",
            "x.mhd",
        )
        .unwrap();
        let e = voxel_size_m(&h, "x.mhd").unwrap_err();
        assert!(e.to_string().contains("not isotropic"), "{e}");
    }

    #[test]
    fn data_file_size_is_checked() {
        let dir = tempfile::tempdir().unwrap();
        write_file(&dir.path().join("d.raw"), &[0u8; 7]);
        write_file(
            &dir.path().join("d.mhd"),
            b"NDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\nElementDataFile = d.raw\n",
        );
        let e = read_mhd(&dir.path().join("d.mhd"), None).unwrap_err();
        let raw = dir.path().join("d.raw").display().to_string();
        assert_eq!(
            e.to_string(),
            format!("{raw}: file holds 7 bytes but dims [2, 2, 2] of u8 need 8 (the file is truncated, or the dims are too large)")
        );
    }

    #[test]
    fn truncated_zlib_data() {
        let dir = tempfile::tempdir().unwrap();
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        let data: Vec<u8> = (0..50_000u32).map(|i| (i * 7919 % 251) as u8).collect();
        z.write_all(&data).unwrap();
        let z = z.finish().unwrap();
        write_file(&dir.path().join("t.zraw"), &z[..z.len() / 2]);
        write_file(
            &dir.path().join("t.mhd"),
            b"NDims = 3\nDimSize = 50 100 10\nElementType = MET_UCHAR\nCompressedData = True\nElementDataFile = t.zraw\n",
        );
        let e = read_mhd(&dir.path().join("t.mhd"), None).unwrap_err();
        let name = dir.path().join("t.zraw").display().to_string();
        assert_eq!(e.to_string(), format!("{name}: truncated zlib stream"));
    }
}
