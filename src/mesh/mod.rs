//! Meshes for the external flow path: the voxel hex mesh of the pore space for OpenFOAM.

pub mod voxel_hex;
