//! Format dispatch: read or write a voxel image choosing the format by the file name's extension.
//!
//! | extension                         | format                                   | reads | writes |
//! |-----------------------------------|------------------------------------------|-------|--------|
//! | `.raw` `.bin` (`.gz` after either) | raw samples; needs `image.dims`          | yes   | yes    |
//! | `.mhd` / `.mha`                   | MetaImage (spacing in mm)                | yes   | yes    |
//! | `.tif` `.tiff`                    | multi-page TIFF stack                    | yes   | yes    |
//! | `.vti` / `.vtk`                   | VTK XML ImageData / legacy (spacing in m) | yes   | yes    |
//! | `.zip`                            | a zip archive holding one `.tif` stack   | yes   | no     |

use std::path::Path;

use super::error::{ImageError, ImageErrorKind, Result};
use super::mhd::{read_mhd, write_mha, write_mhd};
use super::raw::{read_raw, write_raw, ByteOrder, RawLayout, SampleType};
use super::tiff_stack::{read_tiff_stack, read_zip_image, write_tiff_stack};
use super::voxel::VoxelImage;
use super::vtk::{read_vtk, write_vtk, VtkFormat};
use crate::geom::Dims;

/// How to read an image. Only raw files use `dims` (required), `sample` (default u8),
/// `byte_order` and `header_bytes`; the other formats describe themselves: for them `sample`,
/// `byte_order` and `header_bytes` are ignored and a given `dims` is checked against the file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReadOptions {
    /// Voxels along x, y, z (manifest key `image.dims`).
    pub dims: Option<Dims>,
    /// Sample type of a raw file (default u8).
    pub sample: Option<SampleType>,
    /// Byte order of a raw file (default little endian).
    pub byte_order: ByteOrder,
    /// Bytes to skip at the start of a raw file.
    pub header_bytes: usize,
    /// Voxel edge length, m; overrides the file's.
    pub voxel_size: Option<f64>,
}

/// The file formats, as chosen by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    Raw,
    MetaImage,
    MetaImageInline,
    Tiff,
    VtkXml,
    VtkLegacy,
    Zip,
}

const READABLE: &str = ".raw, .raw.gz, .bin, .bin.gz, .mhd, .mha, .tif, .tiff, .vti, .vtk, .zip";
const WRITABLE: &str = ".raw, .raw.gz, .bin, .mhd, .mha, .tif, .tiff, .vti, .vtk";

/// The format of `path` by its extension (case-insensitive).
pub fn format_of(path: &Path) -> Option<ImageFormat> {
    let name = path.file_name()?.to_string_lossy().to_ascii_lowercase();
    let has = |ext: &str| name.len() > ext.len() && name.ends_with(ext);
    Some(
        if has(".raw") || has(".bin") || has(".raw.gz") || has(".bin.gz") {
            ImageFormat::Raw
        } else if has(".mhd") {
            ImageFormat::MetaImage
        } else if has(".mha") {
            ImageFormat::MetaImageInline
        } else if has(".tif") || has(".tiff") {
            ImageFormat::Tiff
        } else if has(".vti") {
            ImageFormat::VtkXml
        } else if has(".vtk") {
            ImageFormat::VtkLegacy
        } else if has(".zip") {
            ImageFormat::Zip
        } else {
            return None;
        },
    )
}

fn unknown_extension(path: &Path, supported: &str) -> ImageError {
    let ext = match path.extension() {
        Some(e) => format!("'.{}'", e.to_string_lossy()),
        None => "(none)".to_string(),
    };
    ImageError::new(
        path.display().to_string(),
        ImageErrorKind::UnknownExtension {
            ext,
            supported: supported.to_string(),
        },
    )
}

/// Reads the image at `path`, choosing the format by extension.
pub fn read_image(path: &Path, opts: &ReadOptions) -> Result<VoxelImage> {
    let name = path.display().to_string();
    if let Some(v) = opts.voxel_size {
        if !(v.is_finite() && v > 0.0) {
            return Err(ImageError::invalid(
                &name,
                format!("image.voxel_size must be a positive length in m, got {v}"),
            ));
        }
    }
    let format = format_of(path).ok_or_else(|| unknown_extension(path, READABLE))?;
    let mut img = match format {
        ImageFormat::Raw => {
            let dims = opts
                .dims
                .ok_or_else(|| ImageError::new(&name, ImageErrorKind::MissingDims))?;
            if dims.contains(&0) {
                return Err(ImageError::invalid(
                    &name,
                    format!("image.dims must be three positive numbers, got {dims:?}"),
                ));
            }
            let layout = RawLayout {
                dims,
                sample: opts.sample.unwrap_or(SampleType::U8),
                byte_order: opts.byte_order,
                header_bytes: opts.header_bytes,
            };
            let samples = read_raw(path, &layout)?;
            VoxelImage::new(dims, None, samples)
        }
        ImageFormat::MetaImage | ImageFormat::MetaImageInline => read_mhd(path, opts.voxel_size)?,
        ImageFormat::Tiff => read_tiff_stack(path)?,
        ImageFormat::Zip => read_zip_image(path)?,
        ImageFormat::VtkXml | ImageFormat::VtkLegacy => read_vtk(path, opts.voxel_size)?,
    };
    if format != ImageFormat::Raw {
        if let Some(d) = opts.dims {
            if d != img.dims {
                return Err(ImageError::invalid(
                    &name,
                    format!(
                        "the file holds dims {:?} but image.dims says {d:?}",
                        img.dims
                    ),
                ));
            }
        }
    }
    if opts.voxel_size.is_some() {
        img.voxel_size = opts.voxel_size;
    }
    Ok(img)
}

/// Writes `img` to `path`, choosing the format by extension (raw files are little endian and
/// carry no dims or voxel size). The file appears complete under its name or not at all.
pub fn write_image(path: &Path, img: &VoxelImage) -> Result<()> {
    match format_of(path) {
        Some(ImageFormat::Raw) => write_raw(path, &img.samples, ByteOrder::Little),
        Some(ImageFormat::MetaImage) => write_mhd(path, img),
        Some(ImageFormat::MetaImageInline) => write_mha(path, img),
        Some(ImageFormat::Tiff) => write_tiff_stack(path, img),
        Some(ImageFormat::VtkXml) => write_vtk(path, img, VtkFormat::Xml),
        Some(ImageFormat::VtkLegacy) => write_vtk(path, img, VtkFormat::LegacyBinary),
        Some(ImageFormat::Zip) | None => Err(unknown_extension(path, WRITABLE)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::voxel::Samples;

    fn images() -> Vec<VoxelImage> {
        let dims = [6, 5, 4];
        vec![
            VoxelImage::new(
                dims,
                Some(5.345e-6),
                Samples::U8((0..120).map(|i| (i * 2) as u8).collect()),
            ),
            VoxelImage::new(
                dims,
                Some(3e-6),
                Samples::U16((0..120).map(|i| i as u16 * 500).collect()),
            ),
            VoxelImage::new(
                dims,
                Some(1e-5),
                Samples::F32((0..120).map(|i| i as f32 * 0.1 - 1.0).collect()),
            ),
        ]
    }

    fn close(a: Option<f64>, b: Option<f64>) -> bool {
        match (a, b) {
            (Some(a), Some(b)) => (a - b).abs() <= 1e-9 * b,
            (a, b) => a == b,
        }
    }

    #[test]
    fn every_writer_round_trips_through_read_image() {
        let dir = tempfile::tempdir().unwrap();
        for img in images() {
            for file in [
                "a.mhd", "a.mha", "a.tif", "a.tiff", "a.vti", "a.vtk", "a.raw", "a.raw.gz", "a.bin",
            ] {
                let p = dir.path().join(file);
                write_image(&p, &img).unwrap();
                let is_raw = format_of(&p) == Some(ImageFormat::Raw);
                let opts = ReadOptions {
                    dims: Some(img.dims),
                    sample: Some(SampleType::of(&img.samples)),
                    ..Default::default()
                };
                let back = read_image(&p, &opts).unwrap_or_else(|e| panic!("{file}: {e}"));
                assert_eq!(back.dims, img.dims, "{file}");
                assert_eq!(back.samples, img.samples, "{file}");
                let want = if is_raw { None } else { img.voxel_size };
                assert!(
                    close(back.voxel_size, want),
                    "{file}: {:?}",
                    back.voxel_size
                );
            }
        }
    }

    #[test]
    fn big_endian_raw_and_header_through_options() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("be.raw");
        let mut bytes = vec![0u8; 8];
        for v in [1u16, 2, 3, 0xABCD] {
            bytes.extend(v.to_be_bytes());
        }
        std::fs::write(&p, bytes).unwrap();
        let opts = ReadOptions {
            dims: Some([2, 2, 1]),
            sample: Some(SampleType::U16),
            byte_order: ByteOrder::Big,
            header_bytes: 8,
            voxel_size: Some(2e-6),
        };
        let img = read_image(&p, &opts).unwrap();
        assert_eq!(img.samples, Samples::U16(vec![1, 2, 3, 0xABCD]));
        assert_eq!(img.voxel_size, Some(2e-6));
    }

    #[test]
    fn voxel_size_option_overrides_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("o.mhd");
        write_image(&p, &images()[0]).unwrap();
        let opts = ReadOptions {
            voxel_size: Some(1e-6),
            ..Default::default()
        };
        assert_eq!(read_image(&p, &opts).unwrap().voxel_size, Some(1e-6));
    }

    #[test]
    fn unknown_extension_lists_the_supported_ones() {
        let e = read_image(Path::new("scan.png"), &ReadOptions::default()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "scan.png: unknown image file extension '.png' (supported: .raw, .raw.gz, .bin, \
             .bin.gz, .mhd, .mha, .tif, .tiff, .vti, .vtk, .zip)"
        );
        let e = write_image(Path::new("out.zip"), &images()[0]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "out.zip: unknown image file extension '.zip' (supported: .raw, .raw.gz, .bin, \
             .mhd, .mha, .tif, .tiff, .vti, .vtk)"
        );
        let e = read_image(Path::new("scan"), &ReadOptions::default()).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("scan: unknown image file extension (none)"),
            "{e}"
        );
    }

    #[test]
    fn raw_without_dims_names_the_manifest_key() {
        let e = read_image(Path::new("berea.raw"), &ReadOptions::default()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "berea.raw: a raw image file does not say its size: set `image.dims` in the manifest \
             (ReadOptions.dims), e.g. dims: [400, 400, 400]"
        );
    }

    #[test]
    fn dims_option_is_checked_against_self_describing_files() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.vti");
        write_image(&p, &images()[0]).unwrap();
        let opts = ReadOptions {
            dims: Some([1, 2, 3]),
            ..Default::default()
        };
        let e = read_image(&p, &opts).unwrap_err();
        assert!(
            e.to_string()
                .ends_with("the file holds dims [6, 5, 4] but image.dims says [1, 2, 3]"),
            "{e}"
        );
    }

    #[test]
    fn a_failed_write_leaves_no_file() {
        let dir = tempfile::tempdir().unwrap();
        // 2^32 px wide pages cannot be TIFF: the encoder fails before anything is renamed
        let img = VoxelImage {
            dims: [1 << 32, 0, 0],
            voxel_size: None,
            samples: Samples::U8(Vec::new()),
        };
        let p = dir.path().join("bad.tif");
        assert!(write_image(&p, &img).is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
