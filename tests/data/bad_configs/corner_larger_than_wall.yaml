# Wrong: corner_radius_um = 1.5 rounds more of the end face than wall_thickness_um = 1.25 (it does not fit on the wall).
cell:     {diameter_um: 13.7}
pipette:  {inner_diameter_um: 5.0, wall_thickness_um: 1.25, corner_radius_um: 1.5}
material: {model: neo-hookean, youngs_modulus_Pa: 480.0, poissons_ratio: 0.4}
loading:  {tare_pressure_Pa: 10.0, pressures_Pa: [50, 100, 200, 362, 500]}
mesh:     {element: quadrilateral, mouth_size_over_Rp: 0.05}
output:   {directory: results/elastic}
