version: 1
name: sc
image:
  path: sc.mhd
post:
  core_length: 0 cm
