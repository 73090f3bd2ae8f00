version: 1
name: bounds
image:
  path: berea.tif
  voxel_size: 1e300 Gm
