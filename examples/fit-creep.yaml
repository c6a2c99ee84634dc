# Fit E, beta and lambda of the viscoelastic cell (S6)-(S7), nu = 0.4, to the average chondrocyte's
# creep curve of docs/model.md §1 ((S1) with k1 = 240 Pa, k2 = 160 Pa, tau = 33 s for a 362 Pa step; see the CSV).
# The time tolerance is coarser than examples/creep.yaml's (the mesh is the default one, spelled out)
# so that the fit (about 20 solves) takes well under two minutes; docs/fitting.md has what that costs.
cell:     {diameter_um: 13.7}
pipette:  {inner_diameter_um: 5.0, wall_thickness_um: 1.25, corner_radius_um: 0.375}
material: {model: viscoelastic, poissons_ratio: 0.4}   # E, beta, lambda start from fit.parameters
loading:
  tare_pressure_Pa: 10.0
  protocol:
    - {ramp_to_Pa: 372.0, over_s: 0.5}
    - {hold_s: 180.0}
mesh:     {mouth_size_over_Rp: 0.07, bulk_size_over_Rp: 0.7}
solver:   {time_stepping: {stress_tolerance_over_G: 1.0e-2}}
output:   {directory: results/fit-creep}
fit:
  data: data/average_chondrocyte.csv      # relative to this file's folder
  parameters:
    youngs_modulus_Pa: {initial: 300.0, bounds: [50.0, 5000.0]}
    beta:              {initial: 1.0,   bounds: [0.0, 10.0]}
    relaxation_time_s: {initial: 10.0,  bounds: [0.1, 1000.0]}
