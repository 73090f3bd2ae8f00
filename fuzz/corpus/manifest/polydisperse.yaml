# Hard case: polydisperse sizes 1:10 (issue 8 item 3).
# Two classes, 2 µm and 20 µm, 80 % / 20 % by number (the large class holds 96 % of the volume).
# The contact step is set by the small particles, the cell list by the large ones.
# Must show: runs to the end, no NaN, exact mass balance, bounded energy; both classes injected
# in the set proportion (binomial); the large ones retained far more often than the small.
# Grains: cases/hard/images/grains40.mhd (40³ voxels of 5 µm, porosity 0.367, percolation
# diameter along x 25.04 µm from `poretrap inspect`), made by
#   poretrap generate grains --dims 40,40,40 --porosity 0.35 --radius 6 --seed 3 \
#       --voxel-size 5um --out cases/hard/images/grains40.mhd
version: 1
name: hard-polydisperse
seed: 17
image: { path: ../images/grains40.mhd, pore_label: 0 }
flow: { solver: native, axis: x }
particles:
  size_classes:
    - { diameter: 2 um, number_fraction: 0.8 }
    - { diameter: 20 um, number_fraction: 0.2 }
  concentration: 5 %
coupling: { darcy_velocity: 1 mm/s, pore_volumes: 1 }
