version: 1
name: sc
image:
  path: sc.mhd
post:
  windows: 2
