# A tiny filtration scene for the compare / sweep tests: 10 µm particles through a 2×2×2 simple
# cubic array of spheres (sc.mhd, 32³ voxels of 2 µm, percolation diameter 15 µm, written by the
# test with `poretrap generate sc-array`), one pore volume at 10 % by volume: about a dozen
# particles, most of them strained.
version: 1
name: tiny
seed: 5
image: { path: sc.mhd }
flow: { sides: wall }
particles:
  diameter: 10 um
  concentration: 10 %
  gravity: false
coupling:
  darcy_velocity: 1 mm/s
  pore_volumes: 1
