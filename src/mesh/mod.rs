//! Meshes for the external flow path: the voxel hex mesh of the pore space for OpenFOAM, and the
//! pore/solid surface (marching cubes, STL) for gmsh and for LIGGGHTS walls.

pub mod clean;
pub mod decimate;
pub mod deviation;
pub mod gmsh;
pub mod grid_clearance;
pub mod marching;
pub mod stl;
pub mod surface;
pub mod voxel_hex;
pub mod wall_surface;
