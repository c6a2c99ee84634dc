# Aspiration beyond L/Rp = 3 with the default settings: the average chondrocyte of
# examples/elastic.yaml pulled to dp/E = 2.4 (docs/robustness.md has how far each model goes).
cell:     {diameter_um: 13.7}
pipette:  {inner_diameter_um: 5.0, wall_thickness_um: 1.25, corner_radius_um: 0.375}
material: {model: elastic, youngs_modulus_Pa: 480.0, poissons_ratio: 0.4}
loading:  {tare_pressure_Pa: 10.0, pressures_Pa: [480, 960, 1152]}   # dp/E = 1, 2, 2.4
output:   {directory: results/large-aspiration}
