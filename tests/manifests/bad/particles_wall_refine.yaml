version: 1
name: sc
image:
  path: sc.mhd
particles:
  diameter: 10 um
  concentration: 1 %
  wall_refine: 0
