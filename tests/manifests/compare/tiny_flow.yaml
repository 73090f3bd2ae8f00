# A flow-only scene for the flow-resolution convergence test: one cell of a simple cubic sphere
# array (sc.mhd, 24³ voxels, written by the test), symmetry sides.
version: 1
name: tiny-flow
image: { path: sc.mhd }
flow: { sides: symmetry }
