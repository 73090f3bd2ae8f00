version: 1
name: grey
image:
  path: grey.tif
  voxel_size: 2 um
  pore_label: 0
  threshold: otsu
