version: 1
name: sc
image:
  path: sc.mhd
output:
  flow_fields: [velocity, fluid, velocity]
