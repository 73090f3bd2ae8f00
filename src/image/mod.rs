//! Voxel images: readers and writers, segmentation, crop and resampling, pore-space analysis
//! (connected clusters, distance transform, percolation, pore sizes) and synthetic geometries.
//! Pure functions under every file reader.

pub mod error;
pub mod mhd;
pub mod raw;
pub mod read;
pub mod resample;
pub mod segment;
pub mod tiff_stack;
pub mod voxel;
pub mod vtk;
