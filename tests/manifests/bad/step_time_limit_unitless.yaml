version: 1
name: bounds
image:
  path: berea.tif
  voxel_size: 5.345 um
step_time_limit: 10
