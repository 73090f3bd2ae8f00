version: 1
name: sweep
image:
  path: berea.tif
  voxel_size: 5.345 um
hpc:
  time: 2 hours
