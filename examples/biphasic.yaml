# The average chondrocyte of docs/model.md §1 as a biphasic cell (S8)-(S10) with an elastic skeleton:
# k = 7.7e-15 m^4/(N s), an upper limit for cells, so the drainage time Rp^2 / (H_A k) ~ 1 s.
cell:     {diameter_um: 13.7}
pipette:  {inner_diameter_um: 5.0, wall_thickness_um: 1.25, corner_radius_um: 0.375}
material: {model: biphasic, solid: elastic, youngs_modulus_Pa: 480.0, poissons_ratio: 0.4,
           permeability_m4_per_Ns: 7.7e-15}
loading:
  tare_pressure_Pa: 10.0
  protocol:
    - {ramp_to_Pa: 372.0, over_s: 0.5}
    - {hold_s: 180.0}
output: {directory: results/biphasic}
