version: 1
name: bounds
image:
  path: berea.tif
  voxel_size: 5.345 um
particles: { diameter: 10 um, concentration: 1 % }
coupling: { interval: 1e-300 s }
