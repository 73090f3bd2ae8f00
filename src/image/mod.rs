//! Voxel images: readers and writers, segmentation, crop and resampling, pore-space analysis
//! (connected clusters, distance transform, percolation, pore sizes) and synthetic geometries.
//! Pure functions under every file reader.

pub mod raw;
pub mod read;
pub mod segment;
pub mod voxel;
