//! Voxel fields for ParaView: VTK XML ImageData (.vti) with Float32 cell arrays (one value or
//! vector per voxel, spacing in m, origin at the image corner), written z slice by z slice into
//! the file's appended binary data, so that no array is ever held whole in memory.
//!
//! The layout is VTK's (VTK File Formats, docs.vtk.org, "XML File Formats": ImageData, appended
//! data, compressed data): a `VTKFile` of `version="1.0"` with `header_type="UInt64"` and
//! little-endian data, one `Piece` over the whole extent, every `DataArray`
//! `format="appended"` with its `offset` counted in bytes from the first byte after the `_` that
//! opens `<AppendedData encoding="raw">`. Each array's block there starts with UInt64 headers:
//! - uncompressed: the array's byte count, then the bytes;
//! - `compressor="vtkZLibDataCompressor"`: the number of blocks, the block size before
//!   compression, the size of the last block before compression (0 when it is a full block),
//!   the compressed size of every block, then the blocks, each a zlib stream (RFC 1950) of its
//!   part of the array's bytes.

use flate2::{write::ZlibEncoder, Compression};
use std::io::{self, Read, Seek, SeekFrom, Write};

/// Bytes of one zlib block before compression (VTK's writer uses 32 KiB; any size reads).
pub const ZLIB_BLOCK: usize = 1 << 20;

/// One named Float32 cell array: `components` values per voxel (3: a vector, shown by ParaView
/// as the active vectors when it is the first such array).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CellArraySpec {
    pub name: String,
    pub components: usize,
}

/// Where the compressed blocks wait while their sizes (which the header must state before
/// them) are not known yet: a file beside the output, or memory in tests.
pub trait Scratch: Read + Write + Seek {}
impl<T: Read + Write + Seek> Scratch for T {}

/// How the appended data is stored.
pub enum Appended<'a> {
    /// Raw bytes: every offset is known beforehand, so the file is written in one pass
    /// (4 bytes per value per voxel on disk).
    Raw,
    /// zlib blocks of [`ZLIB_BLOCK`] bytes at this level (0-9): the blocks go to `scratch`
    /// first and are copied behind the header once their sizes are known.
    Zlib {
        level: u32,
        scratch: &'a mut dyn Scratch,
    },
}

/// What was written: the file's size and, per array, its offset and the bytes of its
/// appended block (headers included).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct VtiWritten {
    pub file_bytes: u64,
    pub arrays: Vec<(u64, u64)>,
}

/// Writes a .vti of `dims` voxels of edge `voxel_size` m with `arrays`, and `comment` as an
/// XML comment (units, provenance). `fill(a, k, out)` writes z slice `k` of array `a` into
/// `out` (`dims[0]·dims[1]·components` values, x fastest, the components of a voxel together),
/// which is zeroed before every call; arrays are asked for in order, slices from 0 up.
/// Memory: one slice of one array, plus one block when compressing.
pub fn write_vti(
    out: &mut dyn Write,
    dims: [usize; 3],
    voxel_size: f64,
    comment: &str,
    arrays: &[CellArraySpec],
    appended: Appended,
    fill: &mut dyn FnMut(usize, usize, &mut [f32]),
) -> io::Result<VtiWritten> {
    let slice_voxels = dims[0] * dims[1];
    let value_bytes = |a: &CellArraySpec| (slice_voxels * dims[2] * a.components * 4) as u64;
    let mut slice = Vec::new();
    let mut bytes = Vec::new();
    let mut next_slice = |a: usize, k: usize, slice: &mut Vec<f32>, bytes: &mut Vec<u8>| {
        slice.clear();
        slice.resize(slice_voxels * arrays[a].components, 0.0);
        fill(a, k, slice);
        bytes.clear();
        bytes.extend(slice.iter().flat_map(|v| v.to_le_bytes()));
    };
    match appended {
        Appended::Raw => {
            let sizes: Vec<u64> = arrays.iter().map(|a| 8 + value_bytes(a)).collect();
            let mut written = header(out, dims, voxel_size, comment, arrays, &sizes, false)?;
            for (a, spec) in arrays.iter().enumerate() {
                out.write_all(&value_bytes(spec).to_le_bytes())?;
                for k in 0..dims[2] {
                    next_slice(a, k, &mut slice, &mut bytes);
                    out.write_all(&bytes)?;
                }
            }
            written.file_bytes += sizes.iter().sum::<u64>() + footer(out)?;
            Ok(written)
        }
        Appended::Zlib { level, scratch } => {
            scratch.seek(SeekFrom::Start(0))?;
            let mut blocks: Vec<Vec<u64>> = Vec::with_capacity(arrays.len());
            let mut block = Vec::with_capacity(ZLIB_BLOCK);
            let mut compressed = Vec::new();
            let mut flush = |block: &mut Vec<u8>, sizes: &mut Vec<u64>| -> io::Result<()> {
                compressed.clear();
                let mut z = ZlibEncoder::new(&mut compressed, Compression::new(level));
                z.write_all(block)?;
                z.finish()?;
                scratch.write_all(&compressed)?;
                sizes.push(compressed.len() as u64);
                block.clear();
                Ok(())
            };
            for a in 0..arrays.len() {
                let mut sizes = Vec::new();
                for k in 0..dims[2] {
                    next_slice(a, k, &mut slice, &mut bytes);
                    let mut rest = &bytes[..];
                    while !rest.is_empty() {
                        let take = rest.len().min(ZLIB_BLOCK - block.len());
                        block.extend_from_slice(&rest[..take]);
                        rest = &rest[take..];
                        if block.len() == ZLIB_BLOCK {
                            flush(&mut block, &mut sizes)?;
                        }
                    }
                }
                if !block.is_empty() {
                    flush(&mut block, &mut sizes)?;
                }
                blocks.push(sizes);
            }
            let appended_sizes: Vec<u64> = blocks
                .iter()
                .map(|b| 8 * (3 + b.len() as u64) + b.iter().sum::<u64>())
                .collect();
            let mut written = header(
                out,
                dims,
                voxel_size,
                comment,
                arrays,
                &appended_sizes,
                true,
            )?;
            scratch.seek(SeekFrom::Start(0))?;
            for (spec, sizes) in arrays.iter().zip(&blocks) {
                let total = value_bytes(spec);
                let last = total % ZLIB_BLOCK as u64;
                let mut head = vec![sizes.len() as u64, ZLIB_BLOCK as u64, last];
                head.extend(sizes);
                for v in head {
                    out.write_all(&v.to_le_bytes())?;
                }
                let n = sizes.iter().sum::<u64>();
                let copied = io::copy(&mut (&mut *scratch).take(n), out)?;
                if copied != n {
                    return Err(io::Error::new(
                        io::ErrorKind::UnexpectedEof,
                        "the scratch file of the compressed blocks ended early",
                    ));
                }
            }
            written.file_bytes += appended_sizes.iter().sum::<u64>() + footer(out)?;
            Ok(written)
        }
    }
}

/// The XML up to and including the `_` that opens the appended data; `sizes` are the bytes
/// of each array's appended block. Returns the bytes written and the offsets.
fn header(
    out: &mut dyn Write,
    dims: [usize; 3],
    voxel_size: f64,
    comment: &str,
    arrays: &[CellArraySpec],
    sizes: &[u64],
    zlib: bool,
) -> io::Result<VtiWritten> {
    let extent = format!("0 {} 0 {} 0 {}", dims[0], dims[1], dims[2]);
    // "--" may not appear inside an XML comment
    let comment = comment.replace("--", "- -");
    let compressor = if zlib {
        " compressor=\"vtkZLibDataCompressor\""
    } else {
        ""
    };
    let mut text = format!(
        "<?xml version=\"1.0\"?>\n<!-- {comment} -->\n<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\"{compressor}>\n  <ImageData WholeExtent=\"{extent}\" Origin=\"0 0 0\" Spacing=\"{h:e} {h:e} {h:e}\">\n    <Piece Extent=\"{extent}\">\n",
        h = voxel_size
    );
    let mut active = String::new();
    if let Some(a) = arrays.iter().find(|a| a.components == 1) {
        active.push_str(&format!(" Scalars=\"{}\"", a.name));
    }
    if let Some(a) = arrays.iter().find(|a| a.components == 3) {
        active.push_str(&format!(" Vectors=\"{}\"", a.name));
    }
    text.push_str(&format!("      <CellData{active}>\n"));
    let mut offsets = Vec::with_capacity(arrays.len());
    let mut offset = 0u64;
    for (a, size) in arrays.iter().zip(sizes) {
        text.push_str(&format!(
            "        <DataArray type=\"Float32\" Name=\"{}\" NumberOfComponents=\"{}\" format=\"appended\" offset=\"{offset}\"/>\n",
            a.name, a.components
        ));
        offsets.push((offset, *size));
        offset += size;
    }
    text.push_str(
        "      </CellData>\n    </Piece>\n  </ImageData>\n  <AppendedData encoding=\"raw\">\n   _",
    );
    out.write_all(text.as_bytes())?;
    Ok(VtiWritten {
        file_bytes: text.len() as u64,
        arrays: offsets,
    })
}

fn footer(out: &mut dyn Write) -> io::Result<u64> {
    let text = "\n  </AppendedData>\n</VTKFile>\n";
    out.write_all(text.as_bytes())?;
    Ok(text.len() as u64)
}

#[cfg(test)]
#[path = "vtk_field_tests.rs"]
mod tests;
