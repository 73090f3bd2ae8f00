version: 1
name: sc
image:
  path: sc.mhd
particles:
  diameter: 10 um
  size_classes:
    - { diameter: 2 um, number_fraction: 1 }
  concentration: 5 %
