version: 1
name: grey
image:
  path: grey.tif
  voxel_size: 2 um
  threshold: median
