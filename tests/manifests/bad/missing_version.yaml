name: berea-crop
image:
  path: berea.tif
  voxel_size: 5.345 um
