version: 1
name: sc
image:
  path: sc.mhd
particles:
  solver: liggghts
  diameter: 10 um
  concentration: 1 %
  near_wall: faxen
