version: 1
name: sc
image:
  path: sc.mhd
particles:
  concentration: 5 %
