version: 1
name: bounds
image:
  path: berea.tif
  voxel_size: 5.345 um
flow: { pressure_drop: 1e308 GPa }
