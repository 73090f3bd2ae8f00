# Hard case: particles equal to the throat size (issue 8 item 3, issue 4 "Must show").
# d_p = 25.04 µm = the percolation diameter along x: the largest sphere that can cross the sample.
# Must show: runs to the end, no NaN, exact mass balance, bounded energy; the particles are
# held at the constrictions: retained mostly by straining, (almost) none reach the outlet.
# Grains: cases/hard/images/grains40.mhd (40³ voxels of 5 µm, porosity 0.367, percolation
# diameter along x 25.04 µm from `poretrap inspect`: on the flow's smoothed surface 4× finer
# than the image, the walls the particles meet; 25 µm on the image's own voxels), made by
#   poretrap generate grains --dims 40,40,40 --porosity 0.35 --radius 6 --seed 3 \
#       --voxel-size 5um --out cases/hard/images/grains40.mhd
version: 1
name: hard-throat-size
seed: 11
image: { path: ../images/grains40.mhd, pore_label: 0 }
flow: { solver: native, axis: x }
particles: { diameter: 25.04 um, concentration: 5 % }
coupling: { darcy_velocity: 1 mm/s, pore_volumes: 3 }
