# Hard case: τ_p far below the contact step (issue 8 item 3, issue 4 "Must show").
# 5 µm quartz in a fluid of 100 Pa s (a very viscous oil): τ_p = ρ_p d²/(18 μ) = 3.7e-11 s,
# about 1/1300 of the Hertz contact step (4.7e-8 s; `poretrap plan` prints both). An explicit
# drag term would need steps below τ_p; the drag-exact step does not (PHYSICS.md §3).
# The Darcy velocity is low (0.01 mm/s) so that the viscous drag does not squash the soft
# (5 MPa) particles into the grains: Hertz balance 3πμdu = (4/3)E*√a δ^1.5 gives δ/a ≈ 3 %.
# Must show: runs to the end, no NaN, exact mass balance, energy ratio within the limit,
# particles carried at the fluid speed (the energy ratio stays near or below 1).
# Grains: cases/hard/images/grains40.mhd, made by
#   poretrap generate grains --dims 40,40,40 --porosity 0.35 --radius 6 --seed 3 \
#       --voxel-size 5um --out cases/hard/images/grains40.mhd
version: 1
name: hard-tau-p-tiny
seed: 5
image: { path: ../images/grains40.mhd, pore_label: 0 }
flow:
  solver: native
  axis: x
  fluid: { viscosity: 100 Pa s, density: 1000 kg/m3 }
particles: { diameter: 5 um, concentration: 1 % }
coupling: { darcy_velocity: 0.01 mm/s, pore_volumes: 1 }
