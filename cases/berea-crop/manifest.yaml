# The 200³ crop of the Berea sandstone image (Dong & Blunt 2009), voxels [100, 300) of the 400³
# original on every axis; 0 = pore, 1 = solid; measured porosity 0.19872 (../shared/data/README.md).
version: 1
name: berea-crop
seed: 7
image:
  path: ../../../shared/data/berea/berea_200_crop.raw.gz
  dims: [200, 200, 200]
  voxel_size: 5.345 um
  pore_label: 0
flow:
  solver: native
  axis: x
  pressure_drop: 1 Pa
  fluid: { viscosity: 1 mPa s, density: 1000 kg/m3 }
