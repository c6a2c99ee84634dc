# Aspiration beyond L/Rp = 3 with the spec's mouth fillet (rf = 0.15 Rp): the average chondrocyte
# of examples/elastic.yaml pulled to dp/E = 2.4: L/Rp = 3.80 (about 90 s). Pulled on, it stops
# cleanly at dp/E 2.57, L/Rp 4.14 (tests/hard).
# What it takes, each measured in docs/robustness.md ("Large aspiration"):
#  - a 0.1 Rp fillet on the wall's outer edge (the spec's sharp corner stops the cell wrapping it at L/Rp 1.9)
#  - the volumetric energy with a barrier ((S4) crushes the lip to J ~ 0.005 by L/Rp 3)
#  - the plain contact penalty (the augmented multiplier update stops fine meshes early)
#  - Q2/Q1 quads at mouth 0.025 Rp (0.05 stops at L/Rp 1.7; triangles do not get there)
cell:     {diameter_um: 13.7}
pipette:  {inner_diameter_um: 5.0, wall_thickness_um: 1.25, corner_radius_um: 0.375, outer_corner_radius_um: 0.25}
material: {model: neo-hookean, youngs_modulus_Pa: 480.0, poissons_ratio: 0.4, volumetric: log}
loading:  {tare_pressure_Pa: 10.0, pressures_Pa: [480, 960, 1152]}   # dp/E = 1, 2, 2.4
mesh:     {element: quadrilateral, mouth_size_over_Rp: 0.025, bulk_size_over_Rp: 0.5}
solver:   {contact: {augmented: false, penalty_E_per_Rp: 3000}}
output:   {directory: results/large-aspiration}
