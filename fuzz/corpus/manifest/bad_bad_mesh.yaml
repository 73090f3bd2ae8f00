version: 1
name: sc
image:
  path: sc.mhd
flow:
  solver: openfoam
  mesh: tets

