version: 1
name: bounds
image:
  path: berea.tif
  voxel_size: 5.345 um
particles: { size_classes: [ { diameter: 5 um, number_fraction: 0.5 }, { diameter: 2 cm, number_fraction: 0.5 } ], concentration: 1 % }
