version: 2
name: berea-crop
image:
  path: berea.tif
