//! In-memory voxel images: grey samples as read from disk, and the binary pore mask.

use crate::geom::{volume, Dims};
use std::sync::Arc;

/// The stored samples of a voxel image, x fastest, then y, then z.
#[derive(Clone, Debug, PartialEq)]
pub enum Samples {
    U8(Vec<u8>),
    U16(Vec<u16>),
    F32(Vec<f32>),
}

impl Samples {
    pub fn len(&self) -> usize {
        match self {
            Samples::U8(v) => v.len(),
            Samples::U16(v) => v.len(),
            Samples::F32(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Sample `n` as f64 (exact for every stored type).
    #[inline]
    pub fn get_f64(&self, n: usize) -> f64 {
        match self {
            Samples::U8(v) => v[n] as f64,
            Samples::U16(v) => v[n] as f64,
            Samples::F32(v) => v[n] as f64,
        }
    }

    /// Name of the sample type as in MetaImage (`MET_UCHAR`, ...) terms: "u8", "u16", "f32".
    pub fn type_name(&self) -> &'static str {
        match self {
            Samples::U8(_) => "u8",
            Samples::U16(_) => "u16",
            Samples::F32(_) => "f32",
        }
    }
}

/// A grey (or already labelled) voxel image as read from a file.
#[derive(Clone, Debug, PartialEq)]
pub struct VoxelImage {
    /// Voxels along x, y, z.
    pub dims: Dims,
    /// Edge length of one cubic voxel, m. `None` when the file does not say.
    pub voxel_size: Option<f64>,
    pub samples: Samples,
}

impl VoxelImage {
    pub fn new(dims: Dims, voxel_size: Option<f64>, samples: Samples) -> Self {
        debug_assert_eq!(volume(dims), samples.len());
        VoxelImage {
            dims,
            voxel_size,
            samples,
        }
    }
}

/// Binary segmentation: `true` where the voxel is pore (fluid), x fastest.
#[derive(Clone, Debug, PartialEq)]
pub struct PoreMask {
    pub dims: Dims,
    /// Voxel edge length, m.
    pub voxel_size: f64,
    pub pore: Vec<bool>,
    /// Where the pore surface lies inside the voxels, when known: one or more level fields at
    /// every voxel centre (each x fastest, as `pore`); the pore is where the largest of their
    /// trilinear interpolants exceeds ½ (`image::smooth::smoothed_surface`: the smoothed and the
    /// unsmoothed pore indicator). `None`: the surface is the voxel staircase. The flow solver
    /// places its no-slip walls on it; voxels made solid later (clogging) are staircase walls
    /// whatever this says.
    pub surface: Option<Arc<Vec<Vec<f32>>>>,
}

impl PoreMask {
    pub fn new(dims: Dims, voxel_size: f64, pore: Vec<bool>) -> Self {
        debug_assert_eq!(volume(dims), pore.len());
        PoreMask {
            dims,
            voxel_size,
            pore,
            surface: None,
        }
    }

    /// The same mask with the sub-voxel surface of the level fields `levels` (one value per
    /// voxel each) attached.
    pub fn with_surface(mut self, levels: Vec<Vec<f32>>) -> Self {
        debug_assert!(levels.iter().all(|l| l.len() == self.pore.len()));
        self.surface = Some(Arc::new(levels));
        self
    }

    /// Pore voxels / all voxels.
    pub fn porosity(&self) -> f64 {
        if self.pore.is_empty() {
            return 0.0;
        }
        self.pore.iter().filter(|&&p| p).count() as f64 / self.pore.len() as f64
    }

    #[inline(always)]
    pub fn is_pore(&self, i: usize, j: usize, k: usize) -> bool {
        self.pore[crate::geom::linear(self.dims, i, j, k)]
    }
}
