version: 1
name: berea-crop
image:
  path: berea.raw.gz
  voxel_size: 5.345 um
