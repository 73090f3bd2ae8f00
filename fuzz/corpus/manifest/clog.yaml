# Hard case: a sample that clogs completely (issue 8 item 3).
# An open box (48 × 32 × 32 voxels of 2 µm) with a plate across it at x = 48–56 µm, pierced by
# 2 × 2 square holes of one voxel (2 µm; percolation diameter 0.95 µm on the flow's smoothed
# surface, whose trilinear corners round a one-voxel hole), made by
#   poretrap generate sieve --dims 48,32,32 --plate-at 24 --thickness 4 --hole 1 \
#       --holes-per-side 2 --voxel-size 2um --out cases/hard/clog/sieve.mhd
# 16 µm particles at 10 %, gravity off: each hole catches a particle by straining; painted into
# the pore space (a voxel turns solid when half of it is covered, coupling/paint.rs) the
# particle seals its hole, and when all four are sealed no path is left (k → 0). (With 6 µm
# holes the painted spheres left sub-voxel gaps open: k fell 39× but never to 0, the chamber
# before the plate filled, and the injection stalled.)
# Must show: the run ENDS CLEANLY when the sample clogs: results.json → filtration.checks
# outcome "clogged" with the clogging time and pore volumes (also printed), k = 0 in the
# interval table from then on; no NaN, exact mass balance, bounded energy up to then.
version: 1
name: hard-clog
seed: 29
image: { path: sieve.mhd, pore_label: 0 }
flow: { solver: native, axis: x }
# wall_refine 1: the particles' walls on the image's voxels, where a particle resting on a hole
# overlaps the plate enough for the painting (a voxel turns solid when half covered) to seal it.
# On the default walls (the smoothed surface 4× finer) a 16 µm sphere sinks only 0.06 µm into a
# 2 µm hole, the hole voxel is never half covered, and 20 PV end with k = 9.4 mD, not 0
# (session 9): the painting rule, not the walls, decides whether a strained particle seals.
particles: { diameter: 16 um, concentration: 10 %, gravity: false, wall_refine: 1 }
coupling: { darcy_velocity: 1 mm/s, pore_volumes: 20 }
