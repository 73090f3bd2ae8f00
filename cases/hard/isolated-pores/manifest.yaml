# Hard case: an image with isolated pores (issue 8 item 3).
# The grains of cases/hard/images/grains40.mhd with 12 spherical cavities (radius 3 voxels)
# carved into the solid, each 5 voxels or more from any pore: 2.1 % isolated porosity
# (`poretrap inspect`: porosity 0.388, connected 0.367), made by
#   poretrap generate grains --dims 40,40,40 --porosity 0.35 --radius 6 --seed 3 \
#       --voxel-size 5um --cavities 12 --cavity-radius 3 \
#       --out cases/hard/isolated-pores/grains40-cavities.mhd
# Must show: runs to the end, no NaN, exact mass balance, bounded energy; the isolated pores
# are excluded from the flow (the same k as without them) and from the injection (no particle
# ever placed or found in one).
version: 1
name: hard-isolated-pores
seed: 19
image: { path: grains40-cavities.mhd, pore_label: 0 }
flow: { solver: native, axis: x }
particles: { diameter: 8 um, concentration: 2 % }
coupling: { darcy_velocity: 1 mm/s, pore_volumes: 1 }
