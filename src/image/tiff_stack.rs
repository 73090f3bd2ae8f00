//! Multi-page TIFF stacks (one grey page per z slice, e.g. ImageJ stacks), and `.zip` archives
//! holding one such stack: read and write.
//!
//! Pages are 8-bit or 16-bit unsigned, or 32-bit float grey; every page must have the size and
//! sample type of page 0. Samples are returned **as stored**: pages tagged WhiteIsZero are not
//! inverted (the `tiff` crate inverts them on decoding; this module undoes that, exactly for
//! integers, to within rounding for floats). The voxel size is taken from an ImageJ description
//! (`unit=micron` / `um` / `mm` / `nm` / `cm` / `m`) with `XResolution` (pixels per unit), and
//! is `None` otherwise. The writer writes uncompressed pages with such an ImageJ description when
//! the voxel size is known.
//!
//! Before a page is allocated its size is checked against the bytes its strips hold (all of
//! them when uncompressed, at least a 4096th when compressed) and the pages so far against 4096
//! times the file; a zip member's declared size is checked before it is inflated (see
//! [`read_zip_image_from_reader`]).

use std::io::{self, BufReader, Cursor, Read, Seek, SeekFrom, Write};
use std::path::Path;

use tiff::decoder::{ifd::Value, ChunkType, Decoder, DecodingBuffer};
use tiff::tags::Tag;
use tiff::ColorType;

use super::error::{ImageError, ImageErrorKind, Result};
use super::raw::{persist, read_growing, write_temp_beside, SampleType};
use super::source::{open_regular, Role};
use super::voxel::{Samples, VoxelImage};

/// Reads a TIFF stack from any seekable reader; `name` names the source in errors.
pub fn read_tiff_stack_from_reader<R: Read + Seek>(reader: R, name: &str) -> Result<VoxelImage> {
    let terr = |page: usize, e: tiff::TiffError| {
        ImageError::invalid(name, format!("cannot decode TIFF page {page}: {e}"))
    };
    let mut reader = reader;
    let file_len = reader
        .seek(SeekFrom::End(0))
        .and_then(|n| reader.rewind().map(|_| n))
        .map_err(|e| ImageError::io(name, "cannot read", e))?;
    let mut dec = Decoder::new(reader)
        .map_err(|e| ImageError::invalid(name, format!("not a readable TIFF file: {e}")))?;
    let (w, h) = dec.dimensions().map_err(|e| terr(0, e))?;
    let (w, h) = (w as usize, h as usize);
    let sample = page_sample_type(&mut dec, name, 0)?;
    let description = dec
        .get_tag_ascii_string(Tag::ImageDescription)
        .unwrap_or_default();
    let voxel_size = imagej_voxel_size(&mut dec, &description);
    let hint = imagej_key(&description, "images")
        .and_then(|v| v.parse::<usize>().ok())
        .unwrap_or(1)
        .clamp(1, 1 << 16);
    let page_len = w
        .checked_mul(h)
        .ok_or_else(|| ImageError::invalid(name, "page size overflows"))?;
    // a hint only: when it cannot be had, the vector grows page by page; never more than the
    // file could decode to
    let most = usize::try_from(file_len.saturating_mul(TIFF_MAX_EXPANSION)).unwrap_or(usize::MAX);
    let reserve = page_len.saturating_mul(hint).min(most / sample.bytes());
    let mut decoded = 0u64;
    let mut out = match sample {
        SampleType::U8 => Samples::U8(try_vec(reserve)),
        SampleType::U16 => Samples::U16(try_vec(reserve)),
        SampleType::F32 => Samples::F32(try_vec(reserve)),
    };
    let no_memory = |page: usize| {
        ImageError::invalid(
            name,
            format!("cannot allocate memory for page {page} ({w} x {h})"),
        )
    };
    let mut page = 0usize;
    loop {
        if page > 0 {
            let (pw, ph) = dec.dimensions().map_err(|e| terr(page, e))?;
            if (pw as usize, ph as usize) != (w, h) {
                return Err(ImageError::new(
                    name,
                    ImageErrorKind::PageMismatch {
                        page,
                        what: format!("{pw} x {ph}"),
                        first: format!("{w} x {h}"),
                        property: "size",
                    },
                ));
            }
            let ps = page_sample_type(&mut dec, name, page)?;
            if ps != sample {
                return Err(ImageError::new(
                    name,
                    ImageErrorKind::PageMismatch {
                        page,
                        what: format!("{} samples", ps.name()),
                        first: format!("{} samples", sample.name()),
                        property: "sample type",
                    },
                ));
            }
        }
        decoded = check_page_size(&mut dec, name, page, [w, h], sample, file_len, decoded)?;
        let white_is_zero = matches!(
            dec.find_tag_unsigned::<u16>(Tag::PhotometricInterpretation),
            Ok(Some(0))
        );
        let start = out.len();
        match &mut out {
            Samples::U8(v) => {
                v.try_reserve(page_len).map_err(|_| no_memory(page))?;
                v.resize(start + page_len, 0);
                decode_page(&mut dec, Tail::U8(&mut v[start..]), w, h)
                    .map_err(|e| terr(page, e))?;
                if white_is_zero {
                    v[start..].iter_mut().for_each(|x| *x = 255 - *x);
                }
            }
            Samples::U16(v) => {
                v.try_reserve(page_len).map_err(|_| no_memory(page))?;
                v.resize(start + page_len, 0);
                decode_page(&mut dec, Tail::U16(&mut v[start..]), w, h)
                    .map_err(|e| terr(page, e))?;
                if white_is_zero {
                    v[start..].iter_mut().for_each(|x| *x = 65535 - *x);
                }
            }
            Samples::F32(v) => {
                v.try_reserve(page_len).map_err(|_| no_memory(page))?;
                v.resize(start + page_len, 0.0);
                decode_page(&mut dec, Tail::F32(&mut v[start..]), w, h)
                    .map_err(|e| terr(page, e))?;
                if white_is_zero {
                    v[start..].iter_mut().for_each(|x| *x = 1.0 - *x);
                }
            }
        }
        page += 1;
        if !dec.more_images() {
            break;
        }
        dec.next_image().map_err(|e| terr(page, e))?;
    }
    Ok(VoxelImage::new([w, h, page], voxel_size, out))
}

/// The most a TIFF compression expands its data, output bytes per stored byte: deflate 1032
/// (RFC 1951), PackBits 64 (a 2-byte run code gives 128 bytes), LZW with 12-bit codes under
/// 4096 (one code stands for a string of at most 4096 bytes); 4096 bounds them all.
const TIFF_MAX_EXPANSION: u64 = 4096;

/// Checks, before page `page` is allocated, that its strips (or tiles) hold enough bytes for
/// its size: as many as the page when uncompressed, a 4096th of it when compressed, and that
/// the pages so far (`decoded` bytes before this one) do not decode to more than 4096 times the
/// file. Returns the bytes decoded with this page.
fn check_page_size<R: Read + Seek>(
    dec: &mut Decoder<R>,
    name: &str,
    page: usize,
    [w, h]: [usize; 2],
    sample: SampleType,
    file_len: u64,
    decoded: u64,
) -> Result<u64> {
    let page_bytes = (w as u64)
        .saturating_mul(h as u64)
        .saturating_mul(sample.bytes() as u64);
    let compression = dec
        .find_tag_unsigned::<u16>(Tag::Compression)
        .ok()
        .flatten()
        .unwrap_or(1);
    let (counts, chunks) = match dec.get_chunk_type() {
        ChunkType::Strip => (Tag::StripByteCounts, "strips"),
        ChunkType::Tile => (Tag::TileByteCounts, "tiles"),
    };
    let stored = dec
        .find_tag_unsigned_vec::<u64>(counts)
        .ok()
        .flatten()
        .unwrap_or_default()
        .iter()
        .fold(0u64, |a, &c| a.saturating_add(c))
        .min(file_len);
    let (ratio, how) = if compression == 1 {
        (1, "uncompressed")
    } else {
        (TIFF_MAX_EXPANSION, "compressed")
    };
    if page_bytes > stored.saturating_mul(ratio) {
        return Err(ImageError::invalid(
            name,
            format!(
                "page {page} is {w} x {h} of {} ({page_bytes} bytes) but its {how} {chunks} \
                 hold {stored} bytes (the file is truncated or its header is wrong)",
                sample.name()
            ),
        ));
    }
    let total = decoded.saturating_add(page_bytes);
    if total > file_len.saturating_mul(TIFF_MAX_EXPANSION) {
        return Err(ImageError::invalid(
            name,
            format!(
                "pages 0 to {page} decode to {total} bytes, more than {TIFF_MAX_EXPANSION} times \
                 the file's {file_len} bytes: no TIFF compression expands that much (pages share \
                 their data, or the header is wrong)"
            ),
        ));
    }
    Ok(total)
}

/// An empty vector with room for `n` elements if that much memory can be had, else none.
fn try_vec<T>(n: usize) -> Vec<T> {
    let mut v = Vec::new();
    let _ = v.try_reserve_exact(n);
    v
}

/// Reads a TIFF stack file (a regular file).
pub fn read_tiff_stack(path: &Path) -> Result<VoxelImage> {
    let name = path.display().to_string();
    let source = open_regular(path, &name, Role::Image)?;
    read_tiff_stack_from_reader(BufReader::with_capacity(1 << 16, source.file), &name)
}

/// The destination of one page in the growing sample vector.
enum Tail<'a> {
    U8(&'a mut [u8]),
    U16(&'a mut [u16]),
    F32(&'a mut [f32]),
}

impl Tail<'_> {
    fn len(&self) -> usize {
        match self {
            Tail::U8(v) => v.len(),
            Tail::U16(v) => v.len(),
            Tail::F32(v) => v.len(),
        }
    }

    fn sub(&mut self, start: usize, len: usize) -> DecodingBuffer<'_> {
        match self {
            Tail::U8(v) => DecodingBuffer::U8(&mut v[start..start + len]),
            Tail::U16(v) => DecodingBuffer::U16(&mut v[start..start + len]),
            Tail::F32(v) => DecodingBuffer::F32(&mut v[start..start + len]),
        }
    }
}

fn format_error(msg: &str) -> tiff::TiffError {
    tiff::TiffError::IoError(std::io::Error::new(
        std::io::ErrorKind::InvalidData,
        msg.to_string(),
    ))
}

/// Decodes the current page straight into `out` (strips), or through one page buffer (tiles).
fn decode_page<R: Read + Seek>(
    dec: &mut Decoder<R>,
    mut out: Tail<'_>,
    w: usize,
    h: usize,
) -> tiff::TiffResult<()> {
    if out.len() != w * h {
        return Err(format_error("page buffer has the wrong size"));
    }
    if w == 0 || h == 0 {
        return Ok(());
    }
    match dec.get_chunk_type() {
        ChunkType::Strip => {
            let strips = dec.strip_count()?;
            let rows_per_strip = dec.chunk_dimensions().1 as usize;
            if strips == 0 || rows_per_strip == 0 {
                return Err(format_error("page has no strips"));
            }
            for s in 0..strips {
                let (cw, ch) = dec.chunk_data_dimensions(s);
                let start = s as usize * rows_per_strip * w;
                let len = cw as usize * ch as usize;
                if cw as usize != w || start + len > w * h {
                    return Err(format_error("strip does not fit in the page"));
                }
                dec.read_chunk_to_buffer(out.sub(start, len), s, w)?;
            }
            Ok(())
        }
        ChunkType::Tile => {
            use tiff::decoder::DecodingResult as D;
            match (dec.read_image()?, out) {
                (D::U8(src), Tail::U8(dst)) if src.len() == dst.len() => dst.copy_from_slice(&src),
                (D::U16(src), Tail::U16(dst)) if src.len() == dst.len() => {
                    dst.copy_from_slice(&src)
                }
                (D::F32(src), Tail::F32(dst)) if src.len() == dst.len() => {
                    dst.copy_from_slice(&src)
                }
                _ => return Err(format_error("tile data do not match the page")),
            }
            Ok(())
        }
    }
}

/// The sample type of the current page, or a clear error for unsupported pages.
fn page_sample_type<R: Read + Seek>(
    dec: &mut Decoder<R>,
    name: &str,
    page: usize,
) -> Result<SampleType> {
    let color = dec.colortype().map_err(|e| {
        ImageError::invalid(name, format!("page {page}: unsupported TIFF page: {e}"))
    })?;
    let format = dec
        .find_tag_unsigned_vec::<u16>(Tag::SampleFormat)
        .ok()
        .flatten()
        .and_then(|v| v.first().copied())
        .unwrap_or(1);
    match (color, format) {
        (ColorType::Gray(8), 1) => Ok(SampleType::U8),
        (ColorType::Gray(16), 1) => Ok(SampleType::U16),
        (ColorType::Gray(32), 3) => Ok(SampleType::F32),
        (ColorType::Gray(bits), f) => {
            let kind = match f {
                1 => "unsigned",
                2 => "signed",
                3 => "float",
                _ => "unknown-format",
            };
            Err(ImageError::invalid(
                name,
                format!(
                    "page {page} holds {bits}-bit {kind} samples (supported: 8- and 16-bit \
                     unsigned, 32-bit float grey)"
                ),
            ))
        }
        (other, _) => Err(ImageError::invalid(
            name,
            format!(
                "page {page} is {other:?} colour (supported: one-channel grey pages, 8- and \
                 16-bit unsigned or 32-bit float)"
            ),
        )),
    }
}

/// Value of `key=` in an ImageJ description.
fn imagej_key<'a>(description: &'a str, key: &str) -> Option<&'a str> {
    if !description.starts_with("ImageJ=") {
        return None;
    }
    description.lines().find_map(|l| {
        let (k, v) = l.split_once('=')?;
        (k.trim() == key).then(|| v.trim())
    })
}

/// Voxel size, m, from an ImageJ description + XResolution; `None` when not stated plainly.
fn imagej_voxel_size<R: Read + Seek>(dec: &mut Decoder<R>, description: &str) -> Option<f64> {
    let unit_m = match imagej_key(description, "unit")? {
        "micron" | "um" | "µm" | "\\u00B5m" => 1e-6,
        "mm" => 1e-3,
        "nm" => 1e-9,
        "cm" => 1e-2,
        "m" | "meter" | "metre" => 1.0,
        _ => return None,
    };
    let per_unit = |v: Value| match v {
        Value::Rational(n, d) if n > 0 && d > 0 => Some(n as f64 / d as f64),
        Value::RationalBig(n, d) if n > 0 && d > 0 => Some(n as f64 / d as f64),
        _ => None,
    };
    let x = per_unit(dec.find_tag(Tag::XResolution).ok()??)?;
    let size = unit_m / x;
    if let Some(y) = dec.find_tag(Tag::YResolution).ok().flatten() {
        if (per_unit(y)? - x).abs() > 1e-6 * x {
            return None;
        }
    }
    if let Some(spacing) = imagej_key(description, "spacing") {
        let z: f64 = spacing.parse().ok()?;
        if (z * unit_m - size).abs() > 1e-6 * size {
            return None;
        }
    }
    Some(size)
}

/// Writes `img` as a TIFF stack (one uncompressed page per z slice) to a seekable writer.
pub fn write_tiff_stack_to_writer<W: Write + Seek>(
    writer: W,
    img: &VoxelImage,
) -> tiff::TiffResult<()> {
    use tiff::encoder::{colortype, Rational, TiffEncoder};
    let [nx, ny, nz] = img.dims;
    let (w, h) = (
        u32::try_from(nx).map_err(|_| format_error("image too wide for TIFF"))?,
        u32::try_from(ny).map_err(|_| format_error("image too tall for TIFF"))?,
    );
    let page = nx * ny;
    let description = img.voxel_size.map(|v| {
        let um = v * 1e6;
        format!("ImageJ=1.51\nimages={nz}\nslices={nz}\nunit=micron\nspacing={um}\nloop=false\n")
    });
    // pixels per micron as a rational: 1e6 / (voxel in µm * 1e6)
    let resolution = img.voxel_size.and_then(|v| {
        let d = (v * 1e12).round();
        (d >= 1.0 && d <= u32::MAX as f64).then_some(Rational {
            n: 1_000_000,
            d: d as u32,
        })
    });
    let mut enc = TiffEncoder::new(writer)?;
    macro_rules! pages {
        ($ct:ty, $v:expr) => {
            for z in 0..nz {
                let mut im = enc.new_image::<$ct>(w, h)?;
                if z == 0 {
                    if let (Some(d), Some(r)) = (&description, &resolution) {
                        im.encoder().write_tag(Tag::ImageDescription, d.as_str())?;
                        im.resolution(tiff::tags::ResolutionUnit::None, r.clone());
                    }
                }
                im.write_data(&$v[z * page..(z + 1) * page])?;
            }
        };
    }
    match &img.samples {
        Samples::U8(v) => pages!(colortype::Gray8, v),
        Samples::U16(v) => pages!(colortype::Gray16, v),
        Samples::F32(v) => pages!(colortype::Gray32Float, v),
    }
    Ok(())
}

/// Writes a TIFF stack file, atomically.
pub fn write_tiff_stack(path: &Path, img: &VoxelImage) -> Result<()> {
    let mut buf = Cursor::new(Vec::new());
    write_tiff_stack_to_writer(&mut buf, img).map_err(|e| {
        ImageError::invalid(
            path.display().to_string(),
            format!("cannot encode TIFF: {e}"),
        )
    })?;
    let tmp = write_temp_beside(path, |w| w.write_all(buf.get_ref()))?;
    persist(tmp, path)
}

/// Largest zip member poretrap inflates, bytes (64 GiB: a 4000³ u8 stack, far past any microCT
/// image that fits in memory with its analysis).
pub const MAX_ZIP_MEMBER_BYTES: u64 = 1 << 36;

/// The most deflate can expand: 1032 output bytes per input byte (a 258-byte match coded in two
/// bits; RFC 1951, section 3.2.5).
const DEFLATE_MAX_RATIO: u64 = 1032;

/// Reads a `.zip` archive holding exactly one image file (a `.tif` / `.tiff` stack), which is
/// decompressed into memory. Folders and `__MACOSX/` or dot-file entries are ignored.
///
/// The member's declared size is checked before it is inflated: at most
/// [`MAX_ZIP_MEMBER_BYTES`], equal to its compressed size when stored, at most 1032 times it
/// when deflated. The inflated stream is read no further than one byte past the declared size,
/// and memory grows with the bytes that arrive, so a lying header costs no more than the data.
pub fn read_zip_image_from_reader<R: Read + Seek>(mut reader: R, name: &str) -> Result<VoxelImage> {
    let zerr = |e: zip::result::ZipError| {
        ImageError::invalid(name, format!("not a readable zip archive: {e}"))
    };
    let archive_len = reader
        .seek(SeekFrom::End(0))
        .and_then(|n| reader.rewind().map(|_| n))
        .map_err(|e| ImageError::io(name, "cannot read", e))?;
    let mut archive = zip::ZipArchive::new(reader).map_err(zerr)?;
    let members: Vec<String> = archive
        .file_names()
        .filter(|n| {
            let base = n.rsplit('/').next().unwrap_or(n);
            !n.ends_with('/') && !n.starts_with("__MACOSX/") && !base.starts_with('.')
        })
        .map(str::to_owned)
        .collect();
    let member = match members.as_slice() {
        [one] => one.clone(),
        [] => {
            return Err(ImageError::invalid(
                name,
                "the zip archive holds no file (expected exactly one .tif image)",
            ))
        }
        many => {
            return Err(ImageError::invalid(
                name,
                format!(
                    "the zip archive holds {} files ({}) but must hold exactly one image",
                    many.len(),
                    many.join(", ")
                ),
            ))
        }
    };
    let member_name = format!("{name}/{member}");
    let lower = member.to_ascii_lowercase();
    if !(lower.ends_with(".tif") || lower.ends_with(".tiff")) {
        return Err(ImageError::invalid(
            &member_name,
            "a zip archive must hold a .tif or .tiff stack",
        ));
    }
    let file = archive.by_name(&member).map_err(zerr)?;
    let declared = file.size();
    check_member_size(
        &member_name,
        declared,
        file.compressed_size(),
        file.compression(),
        archive_len,
    )?;
    // checked against MAX_ZIP_MEMBER_BYTES, which fits in memory addresses of 64-bit machines
    let declared_usize = usize::try_from(declared).map_err(|_| {
        ImageError::invalid(
            &member_name,
            format!("the zip member declares {declared} bytes, more than this machine can address"),
        )
    })?;
    let damaged = |e: io::Error| {
        ImageError::io(
            &member_name,
            "cannot decompress (the zip member is damaged)",
            e,
        )
    };
    let no_memory = |n: usize| {
        ImageError::invalid(
            &member_name,
            format!("cannot allocate {n} bytes to decompress the zip member"),
        )
    };
    let mut limited = file.take(declared.saturating_add(1));
    let bytes = read_growing(
        &mut limited,
        declared_usize.saturating_add(1),
        1 << 20,
        no_memory,
        damaged,
    )?;
    if bytes.len() as u64 != declared {
        let how = if bytes.len() as u64 > declared {
            "more than".to_string()
        } else {
            format!("{} bytes, fewer than", bytes.len())
        };
        return Err(ImageError::invalid(
            &member_name,
            format!(
                "the zip member inflates to {how} the {declared} bytes its header declares (the \
                 archive is damaged or crafted)"
            ),
        ));
    }
    read_tiff_stack_from_reader(Cursor::new(bytes), &member_name)
}

/// Checks a zip member's declared (uncompressed) size against its compressed size, the archive
/// and [`MAX_ZIP_MEMBER_BYTES`], before anything is inflated.
fn check_member_size(
    name: &str,
    declared: u64,
    compressed: u64,
    method: zip::CompressionMethod,
    archive_len: u64,
) -> Result<()> {
    let bad = |m: String| Err(ImageError::invalid(name, m));
    if compressed > archive_len {
        return bad(format!(
            "the zip member claims {compressed} compressed bytes but the archive holds \
             {archive_len} (the archive is damaged or crafted)"
        ));
    }
    if declared > MAX_ZIP_MEMBER_BYTES {
        return bad(format!(
            "the zip member declares {declared} bytes, more than poretrap inflates \
             ({MAX_ZIP_MEMBER_BYTES} bytes, 64 GiB)"
        ));
    }
    match method {
        zip::CompressionMethod::Stored if declared != compressed => bad(format!(
            "the zip member is stored (not compressed) but declares {declared} bytes from \
             {compressed} stored bytes (the archive is damaged or crafted)"
        )),
        zip::CompressionMethod::Deflated
            if declared > compressed.saturating_mul(DEFLATE_MAX_RATIO) =>
        {
            bad(format!(
                "the zip member declares {declared} bytes from {compressed} compressed bytes, \
                 more than deflate can expand them (at most {DEFLATE_MAX_RATIO} to 1; the \
                 archive is damaged or crafted)"
            ))
        }
        _ => Ok(()),
    }
}

/// Reads a `.zip` archive (a regular file) holding one image file; see
/// [`read_zip_image_from_reader`].
pub fn read_zip_image(path: &Path) -> Result<VoxelImage> {
    let name = path.display().to_string();
    let source = open_regular(path, &name, Role::Image)?;
    read_zip_image_from_reader(BufReader::new(source.file), &name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs::File;
    use tiff::encoder::{colortype, TiffEncoder};

    fn images() -> Vec<VoxelImage> {
        let dims = [5, 4, 3];
        vec![
            VoxelImage::new(
                dims,
                Some(5.345e-6),
                Samples::U8((0..60).map(|i| (i * 4) as u8).collect()),
            ),
            VoxelImage::new(
                dims,
                None,
                Samples::U16((0..60).map(|i| i as u16 * 999).collect()),
            ),
            VoxelImage::new(
                dims,
                Some(2e-3),
                Samples::F32((0..60).map(|i| i as f32 * 0.25 - 2.0).collect()),
            ),
        ]
    }

    #[test]
    fn round_trip_every_sample_type() {
        for img in images() {
            let mut buf = Cursor::new(Vec::new());
            write_tiff_stack_to_writer(&mut buf, &img).unwrap();
            buf.set_position(0);
            let back = read_tiff_stack_from_reader(buf, "mem.tif").unwrap();
            assert_eq!(back.dims, img.dims);
            assert_eq!(back.samples, img.samples);
            match (back.voxel_size, img.voxel_size) {
                (Some(a), Some(b)) => assert!((a - b).abs() < 1e-9 * b, "{a} {b}"),
                (None, None) => {}
                other => panic!("{other:?}"),
            }
        }
    }

    #[test]
    fn file_and_zip_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let img = images().remove(0);
        let p = dir.path().join("s.tif");
        write_tiff_stack(&p, &img).unwrap();
        assert_eq!(read_tiff_stack(&p).unwrap(), img);
        let zp = dir.path().join("s.zip");
        let mut z = zip::ZipWriter::new(File::create(&zp).unwrap());
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated);
        z.start_file("s.tif", opts).unwrap();
        z.write_all(&std::fs::read(&p).unwrap()).unwrap();
        z.add_directory("folder/", opts).unwrap();
        z.finish().unwrap();
        assert_eq!(read_zip_image(&zp).unwrap(), img);
    }

    #[test]
    fn zip_with_two_files_is_an_error() {
        let mut buf = Cursor::new(Vec::new());
        {
            let mut z = zip::ZipWriter::new(&mut buf);
            let opts = zip::write::SimpleFileOptions::default();
            z.start_file("a.tif", opts).unwrap();
            z.start_file("b.tif", opts).unwrap();
            z.finish().unwrap();
        }
        buf.set_position(0);
        let e = read_zip_image_from_reader(buf, "two.zip").unwrap_err();
        assert_eq!(
            e.to_string(),
            "two.zip: the zip archive holds 2 files (a.tif, b.tif) but must hold exactly one image"
        );
    }

    #[test]
    fn pages_of_different_sizes_are_a_clear_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("stack.tif");
        {
            let mut enc = TiffEncoder::new(File::create(&p).unwrap()).unwrap();
            for _ in 0..3 {
                enc.write_image::<colortype::Gray8>(100, 100, &vec![7u8; 10_000])
                    .unwrap();
            }
            enc.write_image::<colortype::Gray8>(100, 90, &vec![7u8; 9_000])
                .unwrap();
        }
        let e = read_tiff_stack_from_reader(File::open(&p).unwrap(), "stack.tif").unwrap_err();
        assert_eq!(
            e.to_string(),
            "stack.tif: page 3 is 100 x 90 but page 0 is 100 x 100 (all pages of a TIFF stack must have the same size)"
        );
    }

    #[test]
    fn pages_of_different_sample_types_are_a_clear_error() {
        let mut buf = Cursor::new(Vec::new());
        {
            let mut enc = TiffEncoder::new(&mut buf).unwrap();
            enc.write_image::<colortype::Gray8>(4, 4, &[1u8; 16])
                .unwrap();
            enc.write_image::<colortype::Gray16>(4, 4, &[1u16; 16])
                .unwrap();
        }
        buf.set_position(0);
        let e = read_tiff_stack_from_reader(buf, "mixed.tif").unwrap_err();
        assert_eq!(
            e.to_string(),
            "mixed.tif: page 1 is u16 samples but page 0 is u8 samples (all pages of a TIFF stack must have the same sample type)"
        );
    }

    #[test]
    fn white_is_zero_pages_keep_their_stored_values() {
        let mut buf = Cursor::new(Vec::new());
        {
            let mut enc = TiffEncoder::new(&mut buf).unwrap();
            let mut im = enc.new_image::<colortype::Gray8>(3, 1).unwrap();
            im.encoder()
                .write_tag(Tag::PhotometricInterpretation, 0u16)
                .unwrap();
            im.write_data(&[0u8, 255, 10]).unwrap();
        }
        buf.set_position(0);
        let img = read_tiff_stack_from_reader(buf, "w.tif").unwrap();
        assert_eq!(img.samples, Samples::U8(vec![0, 255, 10]));
    }

    #[test]
    fn rgb_and_garbage_are_clear_errors() {
        let mut buf = Cursor::new(Vec::new());
        {
            let mut enc = TiffEncoder::new(&mut buf).unwrap();
            enc.write_image::<colortype::RGB8>(2, 1, &[1u8; 6]).unwrap();
        }
        buf.set_position(0);
        let e = read_tiff_stack_from_reader(buf, "c.tif").unwrap_err();
        assert!(
            e.to_string().starts_with("c.tif: page 0 is RGB(8) colour"),
            "{e}"
        );
        let e = read_tiff_stack_from_reader(Cursor::new(b"hello".to_vec()), "g.tif").unwrap_err();
        assert!(
            e.to_string().starts_with("g.tif: not a readable TIFF file"),
            "{e}"
        );
    }
}
