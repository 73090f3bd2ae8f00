version: 1
name: sweep
image:
  path: berea.tif
  voxel_size: 5.345 um
flow:
  processes: 4
hpc:
  tasks: 2
