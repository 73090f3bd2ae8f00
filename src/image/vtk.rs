//! VTK image data: legacy `STRUCTURED_POINTS` (`.vtk`, ASCII or BINARY) and XML ImageData
//! (`.vti`), read and written with the `vtkio` crate.
//!
//! **Spacing in VTK files is in metres** (poretrap's convention, the unit of
//! [`VoxelImage::voxel_size`]); VTK stores it as f32, so it is read back to 7 significant digits.
//! Spacing exactly 1 in all three axes (VTK's default) reads as "unknown" (`None`), and an image
//! without a voxel size is written with spacing 1. The writer stores voxels as point data (one
//! point per voxel, origin 0); the reader takes the first one-component array of point data with
//! one value per point, or else of cell data with one value per cell. Samples are u8, u16 or f32.

use std::io::{BufRead, BufReader, Read, Seek, Write};
use std::path::Path;

use vtkio::model::{
    Attribute, Attributes, ByteOrder as VtkByteOrder, DataSet, Extent, IOBuffer, ImageDataPiece,
    Piece, Version, Vtk,
};

use super::error::{ImageError, Result};
use super::raw::{persist, write_temp_beside};
use super::source::{open_regular, Role};
use super::voxel::{Samples, VoxelImage};
use crate::geom::Dims;

/// Which VTK flavour to write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VtkFormat {
    /// Legacy `.vtk`, ASCII.
    LegacyAscii,
    /// Legacy `.vtk`, BINARY (big endian, as the format requires).
    LegacyBinary,
    /// XML ImageData `.vti` (inline base64).
    Xml,
}

/// The `vtkio` model of `img` (copies the samples).
pub fn vtk_model(img: &VoxelImage, format: VtkFormat) -> Vtk {
    let [nx, ny, nz] = img.dims.map(|n| n as u32);
    let extent = match format {
        VtkFormat::Xml => Extent::Ranges([
            0..=(nx as i32 - 1),
            0..=(ny as i32 - 1),
            0..=(nz as i32 - 1),
        ]),
        _ => Extent::Dims([nx, ny, nz]),
    };
    let s = img.voxel_size.map(|v| v as f32).unwrap_or(1.0);
    let data: IOBuffer = match &img.samples {
        Samples::U8(v) => IOBuffer::U8(v.clone()),
        Samples::U16(v) => IOBuffer::U16(v.clone()),
        Samples::F32(v) => IOBuffer::F32(v.clone()),
    };
    let piece = ImageDataPiece {
        extent: extent.clone(),
        data: Attributes {
            point: vec![Attribute::scalars("image", 1).with_data(data)],
            cell: Vec::new(),
        },
    };
    Vtk {
        version: match format {
            VtkFormat::Xml => Version::new((1, 0)),
            _ => Version::new((3, 0)),
        },
        title: "poretrap voxel image (spacing in m)".to_string(),
        // legacy binary files are big endian by definition; XML says which it uses
        byte_order: match format {
            VtkFormat::Xml => VtkByteOrder::LittleEndian,
            _ => VtkByteOrder::BigEndian,
        },
        file_path: None,
        data: DataSet::ImageData {
            extent,
            origin: [0.0; 3],
            spacing: [s; 3],
            meta: None,
            pieces: vec![Piece::Inline(Box::new(piece))],
        },
    }
}

/// f32 spacing to f64 by its shortest decimal text (5.345e-6 stays 5.345e-6).
fn widen(x: f32) -> f64 {
    format!("{x}").parse().unwrap_or(x as f64)
}

/// The voxel image in a `vtkio` model; `name` names the source in errors. The voxel size is
/// `voxel_size` (m) when given, else the file's spacing.
pub fn image_from_vtk(vtk: Vtk, name: &str, voxel_size: Option<f64>) -> Result<VoxelImage> {
    let bad = |m: String| ImageError::invalid(name, m);
    let DataSet::ImageData {
        extent,
        spacing,
        pieces,
        ..
    } = vtk.data
    else {
        return Err(bad(
            "the file holds no image data (expected DATASET STRUCTURED_POINTS or ImageData)".into(),
        ));
    };
    let points = extent.into_dims().map(|n| n as usize);
    if points.contains(&0) {
        return Err(bad(format!("image extent is empty (dims {points:?})")));
    }
    if pieces.len() != 1 {
        return Err(bad(format!(
            "the image has {} pieces (poretrap reads single-piece images)",
            pieces.len()
        )));
    }
    let Some(Piece::Inline(piece)) = pieces.into_iter().next() else {
        return Err(bad(
            "the image piece is stored in another file (not supported)".into(),
        ));
    };
    let cells = points.map(|n| n.saturating_sub(1));
    // a product that overflows matches no array (an array that long cannot exist)
    let count = crate::geom::checked_volume;
    let one_comp = |a: &Attribute, n: Option<usize>| match a {
        Attribute::DataArray(d) => d.elem.num_comp() == 1 && Some(d.data.len()) == n,
        Attribute::Field { .. } => false,
    };
    let ImageDataPiece { data, .. } = *piece;
    let (dims, attr): (Dims, Attribute) =
        if let Some(a) = data.point.into_iter().find(|a| one_comp(a, count(points))) {
            (points, a)
        } else if let Some(a) = data
            .cell
            .into_iter()
            .find(|a| !cells.contains(&0) && one_comp(a, count(cells)))
        {
            (cells, a)
        } else {
            return Err(bad(format!(
                "no one-component scalar array with one value per point ({points:?}) or per cell \
             ({cells:?})"
            )));
        };
    let Attribute::DataArray(array) = attr else {
        return Err(bad("unexpected field data".into()));
    };
    let samples = match array.data {
        IOBuffer::U8(v) => Samples::U8(v),
        IOBuffer::U16(v) => Samples::U16(v),
        IOBuffer::F32(v) => Samples::F32(v),
        other => {
            return Err(bad(format!(
                "scalars '{}' are of type {:?}; supported: unsigned_char (u8), unsigned_short \
                 (u16), float (f32)",
                array.name,
                other.scalar_type()
            )))
        }
    };
    let voxel_size = if voxel_size.is_some() {
        voxel_size
    } else if spacing == [1.0; 3] {
        None
    } else {
        let s = spacing.map(widen);
        let iso = s.iter().all(|&x| (x - s[0]).abs() <= 1e-6 * s[0].abs());
        if !(iso && s[0].is_finite() && s[0] > 0.0) {
            return Err(bad(format!(
                "spacing {} {} {} (m) is not one positive size: poretrap needs cubic voxels \
                 (set image.voxel_size to use one size anyway)",
                s[0], s[1], s[2]
            )));
        }
        Some(s[0])
    };
    Ok(VoxelImage::new(dims, voxel_size, samples))
}

fn vtk_error(name: &str, e: vtkio::Error) -> ImageError {
    ImageError::invalid(name, format!("not a readable VTK image file: {e}"))
}

/// Reads a legacy `.vtk` file (ASCII or BINARY) from a reader (held in memory whole, as the
/// parser needs it).
pub fn read_vtk_legacy_from_reader<R: Read>(mut reader: R, name: &str) -> Result<VoxelImage> {
    let mut bytes = Vec::new();
    reader
        .read_to_end(&mut bytes)
        .map_err(|e| ImageError::io(name, "cannot read", e))?;
    check_legacy_counts(&bytes[..], name, bytes.len() as u64)?;
    let vtk = Vtk::parse_legacy_be(&bytes[..]).map_err(|e| vtk_error(name, e))?;
    image_from_vtk(vtk, name, None)
}

/// Checks the counts of a legacy VTK file against its length before the parser, which
/// allocates what the counts say (a `POINT_DATA 51539607552` line aborted the process on a
/// failed 206 GB allocation), sees them. Every text line whose first word is a keyword or an
/// array name is read, up to the first line that is not text (where binary data begin): the
/// product of its whole numbers (a count times components, as for `SCALARS v float 4` or a
/// field array's `name 3 1000 float`) must fit in the file, 8 values per byte (bits) plus a
/// few header values. Lines after binary data are not read.
fn check_legacy_counts<R: BufRead>(mut reader: R, name: &str, len: u64) -> Result<()> {
    let most = len.saturating_mul(8).saturating_add(64);
    let mut line = Vec::new();
    for lineno in 1.. {
        line.clear();
        let n = reader
            .by_ref()
            .take(1 << 16)
            .read_until(b'\n', &mut line)
            .map_err(|e| ImageError::io(name, "cannot read", e))?;
        if n == 0 {
            break;
        }
        let Ok(text) = std::str::from_utf8(&line) else {
            break;
        };
        if text
            .chars()
            .any(|c| c.is_control() && !c.is_ascii_whitespace())
        {
            break;
        }
        let mut words = text.split_ascii_whitespace();
        if !words
            .next()
            .is_some_and(|w| w.starts_with(|c: char| c.is_ascii_alphabetic()))
        {
            continue;
        }
        let product = words
            .filter_map(|w| w.parse::<u64>().ok())
            .fold(1u64, |a, n| a.saturating_mul(n.max(1)));
        if product > most {
            return Err(ImageError::invalid(
                name,
                format!(
                    "line {lineno}: '{}' counts {product} values, more than the file's {len} \
                     bytes can hold",
                    text.trim()
                ),
            ));
        }
    }
    Ok(())
}

/// Reads an XML ImageData `.vti` file from a reader.
pub fn read_vti_from_reader<R: BufRead>(reader: R, name: &str) -> Result<VoxelImage> {
    let vtk = Vtk::parse_xml(reader).map_err(|e| vtk_error(name, e))?;
    image_from_vtk(vtk, name, None)
}

/// Reads a `.vti` (XML) or any other name as legacy `.vtk` from a regular file; `voxel_size`
/// (m) overrides the file's spacing.
pub fn read_vtk(path: &Path, voxel_size: Option<f64>) -> Result<VoxelImage> {
    let name = path.display().to_string();
    let mut source = open_regular(path, &name, Role::Image)?;
    if !is_vti(path) {
        check_legacy_counts(
            BufReader::with_capacity(1 << 16, &mut source.file),
            &name,
            source.len,
        )?;
        source
            .file
            .rewind()
            .map_err(|e| ImageError::io(&name, "cannot read", e))?;
    }
    let reader = BufReader::with_capacity(1 << 16, source.file);
    let vtk = if is_vti(path) {
        Vtk::parse_xml(reader)
    } else {
        Vtk::parse_legacy_be(reader)
    }
    .map_err(|e| vtk_error(&name, e))?;
    image_from_vtk(vtk, &name, voxel_size)
}

fn is_vti(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("vti"))
}

/// Writes `img` in `format` to a writer.
pub fn write_vtk_to_writer<W: Write>(
    mut writer: W,
    img: &VoxelImage,
    format: VtkFormat,
) -> std::result::Result<(), vtkio::Error> {
    let vtk = vtk_model(img, format);
    match format {
        VtkFormat::LegacyBinary => vtk.write_legacy(writer),
        VtkFormat::Xml => vtk.write_xml(writer),
        VtkFormat::LegacyAscii => {
            let mut s = String::new();
            vtk.write_legacy_ascii(&mut s)?;
            writer.write_all(s.as_bytes())?;
            Ok(())
        }
    }
}

/// Writes a `.vti` (XML) or `.vtk` (legacy, `format` LegacyAscii or LegacyBinary) file,
/// atomically. For a `.vti` name the format is always Xml.
pub fn write_vtk(path: &Path, img: &VoxelImage, format: VtkFormat) -> Result<()> {
    let name = path.display().to_string();
    let format = match (is_vti(path), format) {
        (true, _) => VtkFormat::Xml,
        (false, VtkFormat::Xml) => VtkFormat::LegacyBinary,
        (false, f) => f,
    };
    let mut err = None;
    let tmp = write_temp_beside(path, |w| {
        write_vtk_to_writer(w, img, format).map_err(|e| {
            let msg = e.to_string();
            err = Some(e);
            std::io::Error::other(msg)
        })
    });
    if let Some(e) = err {
        return Err(ImageError::invalid(name, format!("cannot write VTK: {e}")));
    }
    persist(tmp?, path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn images() -> Vec<VoxelImage> {
        let dims = [4, 3, 2];
        vec![
            VoxelImage::new(
                dims,
                Some(5.345e-6),
                Samples::U8((0..24).map(|i| (i * 10) as u8).collect()),
            ),
            VoxelImage::new(
                dims,
                None,
                Samples::U16((0..24).map(|i| i as u16 * 2000).collect()),
            ),
            VoxelImage::new(
                dims,
                Some(1e-4),
                Samples::F32((0..24).map(|i| i as f32 * 0.5 - 4.0).collect()),
            ),
        ]
    }

    #[test]
    fn round_trip_all_formats_and_types_in_memory() {
        for img in images() {
            for format in [
                VtkFormat::LegacyAscii,
                VtkFormat::LegacyBinary,
                VtkFormat::Xml,
            ] {
                let mut buf = Vec::new();
                write_vtk_to_writer(&mut buf, &img, format).unwrap();
                let back = match format {
                    VtkFormat::Xml => read_vti_from_reader(Cursor::new(&buf), "m.vti"),
                    _ => read_vtk_legacy_from_reader(Cursor::new(&buf), "m.vtk"),
                }
                .unwrap_or_else(|e| panic!("{format:?} {}: {e}", img.samples.type_name()));
                assert_eq!(back, img, "{format:?}");
            }
        }
    }

    #[test]
    fn round_trip_files() {
        let dir = tempfile::tempdir().unwrap();
        for img in images() {
            for (file, format) in [
                ("a.vti", VtkFormat::Xml),
                ("a.vtk", VtkFormat::LegacyBinary),
                ("b.vtk", VtkFormat::LegacyAscii),
            ] {
                let p = dir.path().join(file);
                write_vtk(&p, &img, format).unwrap();
                assert_eq!(read_vtk(&p, None).unwrap(), img, "{file}");
            }
        }
    }

    #[test]
    fn legacy_ascii_header_states_spacing_in_metres() {
        let mut buf = Vec::new();
        write_vtk_to_writer(&mut buf, &images()[0], VtkFormat::LegacyAscii).unwrap();
        let text = String::from_utf8(buf).unwrap();
        assert!(text.contains("DATASET STRUCTURED_POINTS"), "{text}");
        assert!(text.contains("DIMENSIONS 4 3 2"), "{text}");
        assert!(
            text.contains("SPACING 0.000005345 0.000005345 0.000005345"),
            "{text}"
        );
    }

    #[test]
    fn cell_data_images_are_read() {
        let text = "# vtk DataFile Version 3.0\ncells\nASCII\nDATASET STRUCTURED_POINTS\n\
                    DIMENSIONS 3 2 2\nORIGIN 0 0 0\nSPACING 0.001 0.001 0.001\n\
                    CELL_DATA 2\nSCALARS v unsigned_char 1\nLOOKUP_TABLE default\n7 9\n";
        let img = read_vtk_legacy_from_reader(Cursor::new(text), "c.vtk").unwrap();
        assert_eq!(img.dims, [2, 1, 1]);
        assert_eq!(img.samples, Samples::U8(vec![7, 9]));
        assert_eq!(img.voxel_size, Some(0.001));
    }

    #[test]
    fn counts_larger_than_the_file_are_refused_before_parsing() {
        let text = "# vtk DataFile Version 3.0\nx\nBINARY\nDATASET STRUCTURED_POINTS\n\
                    DIMENSIONS 2 2 2\nPOINT_DATA 51539607552\nSCALARS v float 1\n\
                    LOOKUP_TABLE default\n\x00\x01";
        let e = read_vtk_legacy_from_reader(Cursor::new(text), "big.vtk").unwrap_err();
        assert_eq!(
            e.to_string(),
            "big.vtk: line 6: 'POINT_DATA 51539607552' counts 51539607552 values, more than the \
             file's 143 bytes can hold"
        );
        let text = text.replace(
            "POINT_DATA 51539607552\nSCALARS v float 1",
            "POINT_DATA 8\nSCALARS v float 99999999",
        );
        let e = read_vtk_legacy_from_reader(Cursor::new(text), "c.vtk").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("c.vtk: line 7: 'SCALARS v float 99999999' counts"),
            "{e}"
        );
    }

    #[test]
    fn garbage_is_a_clear_error() {
        let e = read_vtk_legacy_from_reader(Cursor::new("hello"), "g.vtk").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("g.vtk: not a readable VTK image file"),
            "{e}"
        );
        let e = read_vti_from_reader(Cursor::new("<VTKFile type="), "g.vti").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("g.vti: not a readable VTK image file"),
            "{e}"
        );
        let e = read_vti_from_reader(Cursor::new("<x/>"), "x.vti").unwrap_err();
        assert!(e.to_string().starts_with("x.vti: "), "{e}");
    }
}
