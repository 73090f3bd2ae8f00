version: 1
name: sc
image:
  path: sc.mhd
flow:
  refine: -2
