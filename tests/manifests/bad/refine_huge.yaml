version: 1
name: bounds
image:
  path: berea.tif
  voxel_size: 5.345 um
flow: { refine: 1000 }
