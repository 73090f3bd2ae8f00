version: 1
name: sc
image:
  path: sc.mhd
particles:
  diameter: 10
  concentration: 1 %
