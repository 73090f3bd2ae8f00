version: 1
name: sc
image:
  path: sc.mhd
flow:
  refine: 2
particles:
  diameter: 10 um
  concentration: 0.01 %
