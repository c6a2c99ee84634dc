# Wrong: the seating ladder must relax the spring, so its rungs decrease.
cell:     {diameter_um: 13.7}
pipette:  {inner_diameter_um: 5.0, wall_thickness_um: 1.25, corner_radius_um: 0.375}
material: {model: elastic, youngs_modulus_Pa: 480.0, poissons_ratio: 0.4}
loading:  {tare_pressure_Pa: 10.0, pressures_Pa: [50, 100, 200]}
solver:   {seating: {spring_E_per_Rp: [0.1, 10.0]}}
