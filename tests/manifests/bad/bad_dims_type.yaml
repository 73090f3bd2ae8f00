version: 1
name: berea-crop
image:
  path: berea.raw
  dims: [200, 200]
  voxel_size: 5.345 um
