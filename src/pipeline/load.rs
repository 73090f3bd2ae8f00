//! Stage 1: from the image file to the pore mask (read, crop, segment, downsample).

use super::plan::ImagePlan;
use crate::image::read::read_image;
use crate::image::resample::{crop_image, downsample_mask};
use crate::image::segment::segment;
use crate::image::voxel::PoreMask;
use anyhow::{bail, Context, Result};

/// The pore mask of a plan's image, and whether its voxel size is known (from the manifest or
/// the file). When unknown the mask's voxel size is 1 m, meaning "lengths in voxels".
pub struct LoadedMask {
    pub mask: PoreMask,
    pub voxel_size_known: bool,
    /// The grey threshold that segmented the image (Otsu's when `threshold: otsu`); `None`
    /// for a labelled image.
    pub threshold: Option<f64>,
}

/// Read, crop, segment and downsample as the plan says.
pub fn load_pore_mask(image: &ImagePlan) -> Result<LoadedMask> {
    // ImageError names the file already.
    let mut img = read_image(&image.path, &image.read)?;
    if let Some((origin, size)) = image.crop {
        img = crop_image(&img, origin, size).context("image.crop")?;
    }
    let (voxel_size, known) = match img.voxel_size {
        Some(v) => (v, true),
        None => (1.0, false),
    };
    let threshold = match &image.segmentation {
        crate::image::segment::Segmentation::Label(_) => None,
        crate::image::segment::Segmentation::Threshold { value, .. } => Some(*value),
        crate::image::segment::Segmentation::Otsu { .. } => {
            Some(crate::image::segment::otsu_threshold(&img))
        }
    };
    let mut mask = segment(&img, &image.segmentation, voxel_size);
    drop(img);
    if image.downsample > 1 {
        mask = downsample_mask(&mask, image.downsample);
    }
    if !mask.pore.iter().any(|&p| p) {
        bail!(
            "{}: the image has no pore voxels ({} selects nothing); check image.pore_label or image.threshold",
            image.path.display(),
            describe_segmentation(image)
        );
    }
    Ok(LoadedMask {
        mask,
        voxel_size_known: known,
        threshold,
    })
}

fn describe_segmentation(image: &ImagePlan) -> String {
    use crate::image::segment::Segmentation::*;
    match &image.segmentation {
        Label(v) => format!("pore_label {v}"),
        Threshold { value, pore_below } => format!(
            "threshold {value} with pore {}",
            if *pore_below { "at or below" } else { "above" }
        ),
        Otsu { .. } => "the Otsu threshold".to_string(),
    }
}
