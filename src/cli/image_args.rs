//! Image options shared by commands that take an image file rather than a manifest.

use anyhow::{Context, Result};
use poretrap::image::raw::{ByteOrder, SampleType};
use poretrap::image::read::ReadOptions;
use poretrap::image::segment::Segmentation;
use poretrap::pipeline::plan::ImagePlan;
use std::path::PathBuf;

#[derive(clap::Args, Debug, Clone)]
pub struct ImageArgs {
    /// Image file: .raw/.raw.gz (needs --dims), .mhd/.mha, .tif/.tiff stack, .vti/.vtk, .zip.
    pub image: PathBuf,
    /// Voxels along x,y,z of a raw file, e.g. 200,200,200.
    #[arg(long, value_parser = super::parse_dims)]
    pub dims: Option<[usize; 3]>,
    /// Voxel edge with units, e.g. "5.345 um" (overrides the file).
    #[arg(long)]
    pub voxel_size: Option<String>,
    /// Raw sample type.
    #[arg(long, default_value = "u8", value_parser = ["u8", "u16", "f32"])]
    pub sample_type: String,
    /// Raw byte order.
    #[arg(long, default_value = "little", value_parser = ["little", "big"])]
    pub byte_order: String,
    /// Bytes to skip at the start of a raw file.
    #[arg(long, default_value_t = 0)]
    pub header_bytes: usize,
    /// Sample value of pore voxels (default 0).
    #[arg(long, conflicts_with = "threshold")]
    pub pore_label: Option<f64>,
    /// Grey threshold (a number or "otsu"); pore at or below it unless --pore-bright.
    #[arg(long)]
    pub threshold: Option<String>,
    /// With --threshold: pore is above the threshold.
    #[arg(long)]
    pub pore_bright: bool,
}

impl ImageArgs {
    /// The image part of a plan, as the manifest's `image` section would give it.
    pub fn plan(&self) -> Result<ImagePlan> {
        let voxel_size = match &self.voxel_size {
            Some(text) => Some(
                poretrap::units::parse_quantity(text, poretrap::units::Kind::Length)
                    .with_context(|| "--voxel-size".to_string())?,
            ),
            None => None,
        };
        let segmentation = match (&self.threshold, self.pore_label) {
            (Some(t), _) if t.trim() == "otsu" => Segmentation::Otsu {
                pore_below: !self.pore_bright,
            },
            (Some(t), _) => Segmentation::Threshold {
                value: t.trim().parse().with_context(|| {
                    format!("--threshold: expected a grey value such as 87, or 'otsu', got '{t}'")
                })?,
                pore_below: !self.pore_bright,
            },
            (None, Some(label)) => Segmentation::Label(label),
            (None, None) => Segmentation::Label(0.0),
        };
        Ok(ImagePlan {
            path: self.image.clone(),
            read: ReadOptions {
                dims: self.dims,
                sample: Some(match self.sample_type.as_str() {
                    "u16" => SampleType::U16,
                    "f32" => SampleType::F32,
                    _ => SampleType::U8,
                }),
                byte_order: if self.byte_order == "big" {
                    ByteOrder::Big
                } else {
                    ByteOrder::Little
                },
                header_bytes: self.header_bytes,
                voxel_size,
            },
            segmentation,
            crop: None,
            downsample: 1,
        })
    }
}
