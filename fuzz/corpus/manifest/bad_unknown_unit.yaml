version: 1
name: berea-crop
image:
  path: berea.tif
  voxel_size: 5.345 um
flow:
  pressure_drop: 1 atmosphere
