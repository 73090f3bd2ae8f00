version: 1
name: berea-crop
image:
  path: berea.raw.gz
  dims: [200, 200, 200]
  voxel_size: 5.345 um
  crop: { origin: [150, 0, 0], size: [100, 100, 100] }
