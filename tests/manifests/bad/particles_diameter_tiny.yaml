version: 1
name: bounds
image:
  path: berea.tif
  voxel_size: 5.345 um
particles: { diameter: 1e-30 m, concentration: 1 % }
