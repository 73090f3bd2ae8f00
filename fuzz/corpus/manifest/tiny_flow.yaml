# A flow-only scene for the flow-resolution convergence test: a circular tube along x (tube.mhd,
# radius 12 voxels, 24 long, written by the test with `poretrap generate tube`), wall sides.
version: 1
name: tiny-flow
image: { path: tube.mhd }
flow: { sides: wall }
