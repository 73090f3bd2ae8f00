version: 1
name: sc
image:
  path: sc.mhd
post:
  core_rate: 1 mm/s
