# Hard case: stagnant dead-end pores (issue 8 item 3, issue 4 "Must show").
# A channel 40 µm high under the top face (60 × 12 × 24 voxels of 5 µm), with three 40 µm
# cubic pockets hanging below its floor, open to it on one side only: the fluid in them is
# stagnant. Made by
#   poretrap generate dead-ends --dims 60,12,24 --channel 8 --pocket 8 --pockets 3 \
#       --voxel-size 5um --out cases/hard/dead-ends/pockets.mhd
# 12 µm quartz with gravity settle (v_s = 1.3e-4 m/s) out of the slow channel flow into the
# pockets and onto the channel floor.
# Must show: runs to the end, no NaN, exact mass balance, bounded energy; particles come to
# rest in the stagnant pockets (retained there by deposition), the flow in the pockets is a
# small fraction of the channel's.
version: 1
name: hard-dead-ends
seed: 31
image: { path: pockets.mhd, pore_label: 0 }
flow: { solver: native, axis: x }
particles: { diameter: 12 um, concentration: 2 % }
coupling: { darcy_velocity: 0.2 mm/s, pore_volumes: 2 }
