# Wrong: the volume least squares weighs the u-p solid's constraint; a biphasic cell has none.
cell:     {diameter_um: 13.7}
pipette:  {inner_diameter_um: 5.0, wall_thickness_um: 1.25, corner_radius_um: 0.375}
material: {model: biphasic, solid: elastic, youngs_modulus_Pa: 480.0, poissons_ratio: 0.4,
           permeability_m4_per_Ns: 7.7e-15}
loading:
  tare_pressure_Pa: 10.0
  protocol:
    - {ramp_to_Pa: 372.0, over_s: 0.5}
    - {hold_s: 180.0}
mesh: {volume_least_squares_over_G: 10}
