# A tiny filtration scene for the compare / sweep tests: 8 µm particles through a 2×2×2 simple
# cubic array of spheres (sc.mhd, written by the test with `poretrap generate sc-array`), a
# quarter pore volume at 5 % by volume.
version: 1
name: tiny
seed: 5
image: { path: sc.mhd }
flow: { sides: wall }
particles:
  diameter: 8 um
  concentration: 5 %
  gravity: false
coupling:
  darcy_velocity: 1 mm/s
  pore_volumes: 0.25
