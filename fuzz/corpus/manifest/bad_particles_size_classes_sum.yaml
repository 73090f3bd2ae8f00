version: 1
name: sc
image:
  path: sc.mhd
particles:
  size_classes:
    - { diameter: 2 um, number_fraction: 0.5 }
    - { diameter: 20 um, number_fraction: 0.25 }
  concentration: 5 %
