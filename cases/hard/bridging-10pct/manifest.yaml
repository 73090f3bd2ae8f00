# Hard case: inlet concentration 10 % (issue 8 item 3, issue 4 "Must show").
# 10 µm particles (0.40 × the 25.04 µm percolation diameter: each passes a throat alone) at 10 % by
# volume: crowding at the constrictions, particle–particle contacts everywhere.
# Must show: runs to the end, no NaN, exact mass balance, bounded energy; bridging (particles
# held only by other retained particles, each smaller than the throat) appears.
# Grains: cases/hard/images/grains40.mhd (40³ voxels of 5 µm, porosity 0.367, percolation
# diameter along x 25.04 µm from `poretrap inspect`), made by
#   poretrap generate grains --dims 40,40,40 --porosity 0.35 --radius 6 --seed 3 \
#       --voxel-size 5um --out cases/hard/images/grains40.mhd
version: 1
name: hard-bridging-10pct
seed: 13
image: { path: ../images/grains40.mhd, pore_label: 0 }
flow: { solver: native, axis: x }
particles: { diameter: 10 um, concentration: 10 % }
coupling: { darcy_velocity: 1 mm/s, pore_volumes: 1 }
