# Wrong: output.times_s[0] = 0 is the tare state, which every run records; times come after it.
cell:     {diameter_um: 13.7}
pipette:  {inner_diameter_um: 5.0, wall_thickness_um: 1.25, corner_radius_um: 0.375}
material: {model: viscoelastic, youngs_modulus_Pa: 480.0, poissons_ratio: 0.4, beta: 1.0, relaxation_time_s: 20.0}
loading:
  tare_pressure_Pa: 10.0
  protocol:
    - {ramp_to_Pa: 372.0, over_s: 0.5}
    - {hold_s: 180.0}
    - {ramp_to_Pa: 10.0, over_s: 0.5}
    - {hold_s: 120.0}
output: {directory: results/creep, times_s: [0, 30]}
