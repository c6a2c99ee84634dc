# The average chondrocyte of docs/model.md §1 as a biphasic cell whose skeleton is viscoelastic (S6)-(S7)
# inside (S8)-(S10): the fluid drains in ~1 s (k = 7.7e-15 m^4/(N s)), the Maxwell mode creeps
# over relaxation_time_s. beta and relaxation_time_s are illustrative, as in creep.yaml.
cell:     {diameter_um: 13.7}
pipette:  {inner_diameter_um: 5.0, wall_thickness_um: 1.25, corner_radius_um: 0.375}
material: {model: biphasic, solid: viscoelastic, youngs_modulus_Pa: 480.0, poissons_ratio: 0.4,
           beta: 1.0, relaxation_time_s: 20.0, permeability_m4_per_Ns: 7.7e-15}
loading:
  tare_pressure_Pa: 10.0
  protocol:
    - {ramp_to_Pa: 372.0, over_s: 0.5}
    - {hold_s: 180.0}
output: {directory: results/biphasic-viscoelastic}
