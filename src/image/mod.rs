//! Voxel images: readers and writers, segmentation, crop and resampling, pore-space analysis
//! (connected clusters, distance transform, percolation, pore sizes) and synthetic geometries.
//! Pure functions under every file reader.

pub mod components;
pub mod distance;
pub mod error;
pub mod mhd;
pub mod percolation;
pub mod pore_size;
pub mod pore_space;
pub mod raw;
pub mod read;
pub mod resample;
pub mod segment;
pub mod smooth;
pub(crate) mod source;
pub mod surface_percolation;
pub mod synthetic;
pub mod synthetic_hard;
pub mod tiff_stack;
pub mod voxel;
pub mod vtk;
