# Hard case: a grey image that needs Otsu (issue 8 item 3).
# The grains of cases/hard/images/grains40.mhd as a scanner might see them: pore grey 60,
# solid 180, Gaussian noise σ = 25 grey levels, u8, made by
#   poretrap generate grains --dims 40,40,40 --porosity 0.35 --radius 6 --seed 3 \
#       --voxel-size 5um --grey 60,180,25 --out cases/hard/otsu-grey/grains40-grey.mhd
# Must show: Otsu's threshold near the mean of the two levels (120), the porosity within
# counting noise of φ(1 − Q) + (1 − φ)Q (φ = 0.36711 the labelled porosity, Q the fraction of a
# phase the noise pushes across the threshold, about Q(60/25) = 0.8 %); the noise's 1-voxel pore
# specks in the grains isolated and excluded; then the run as usual: no NaN, exact mass balance,
# bounded energy.
version: 1
name: hard-otsu-grey
seed: 23
image: { path: grains40-grey.mhd, threshold: otsu, pore_phase: dark }
flow: { solver: native, axis: x }
particles: { diameter: 8 um, concentration: 2 % }
coupling: { darcy_velocity: 1 mm/s, pore_volumes: 1 }
