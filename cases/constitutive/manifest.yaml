# The constitutive study (issue 17): is the rate of entrapment T = λ(σ) u c? An 80³ sub-volume
# of the Berea 200³ crop (voxels [60, 140) of it on every axis, porosity 0.243, percolation
# diameter along x 30.33 µm from `poretrap plan`: the flow's smoothed surface 4× finer than the
# image, which the particles' walls are), 25 µm quartz particles (d/d_perc = 0.82: straining
# and bridging), gravity on, three pore volumes per run. results/ is stale: it was computed
# with 18 µm particles against the image's 20.84 µm, on the voxel-staircase flow. The
# concentration and the Darcy velocity below are replaced by the grid's:
#   poretrap constitutive cases/constitutive/manifest.yaml \
#       --concentrations "0.5 %,1 %,2 %,4 %" \
#       --velocities "0.25 mm/s,0.5 mm/s,1 mm/s,2 mm/s" --out study
version: 1
name: berea-80-constitutive
seed: 11
image:
  path: ../../../shared/data/berea/berea_200_crop.raw.gz
  dims: [200, 200, 200]
  voxel_size: 5.345 um
  pore_label: 0
  crop: { origin: [60, 60, 60], size: [80, 80, 80] }
flow:
  axis: x
  pressure_drop: 1 Pa
  # k's discretisation estimate is not what this study measures (it costs ~10 s per run).
  resolution_probes: 0
particles:
  diameter: 25 um
  concentration: 2 %
coupling:
  darcy_velocity: 1 mm/s
  pore_volumes: 3
output:
  flow_fields: []
