# A tiny filtration scene for the compare / sweep tests: 10 µm particles through a 2×2×2 simple
# cubic array of spheres (sc.mhd, 32³ voxels of 2 µm, percolation diameter 17.6 µm on the flow's
# surface, written by the test with `poretrap generate sc-array`), one pore volume at 10 % by
# volume, slow and with gravity: about 35 particles, a few retained (crowding at the windows).
# Without gravity at 1 mm/s none is retained: the lattice's windows pass every particle
# smaller than the straining threshold.
version: 1
name: tiny
seed: 5
image: { path: sc.mhd }
flow: { sides: wall }
particles:
  diameter: 10 um
  concentration: 10 %
  gravity: true
coupling:
  darcy_velocity: 0.2 mm/s
  pore_volumes: 1
