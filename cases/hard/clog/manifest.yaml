# Hard case: a sample that clogs completely (issue 8 item 3).
# An open box (48 × 32 × 32 voxels of 2 µm) with a plate across it at x = 48–56 µm, pierced by
# 2 × 2 square holes of 10 µm (the percolation diameter), made by
#   poretrap generate sieve --dims 48,32,32 --plate-at 24 --thickness 4 --hole 5 \
#       --holes-per-side 2 --voxel-size 2um --out cases/hard/clog/sieve.mhd
# 16 µm particles at 10 %, gravity off: each hole catches particles by straining; painted into
# the pore space they seal it until no path is left (k → 0).
# Must show: the run ENDS CLEANLY when the sample clogs: results.json → filtration.checks
# outcome "clogged" with the clogging time and pore volumes (also printed), k = 0 in the
# interval table from then on; no NaN, exact mass balance, bounded energy up to then.
version: 1
name: hard-clog
seed: 29
image: { path: sieve.mhd, pore_label: 0 }
flow: { solver: native, axis: x }
particles: { diameter: 16 um, concentration: 10 %, gravity: false }
coupling: { darcy_velocity: 1 mm/s, pore_volumes: 20 }
