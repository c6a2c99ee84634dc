# Fit E of the compressible neo-Hookean cell (S4), nu = 0.4, to equilibrium lengths: those the
# half-space formula (S2) gives for the average chondrocyte of docs/model.md §1 (E = 360 Pa; see the CSV).
# One continuation over dp/E serves every E (docs/fitting.md), so this takes seconds.
cell:     {diameter_um: 13.7}
pipette:  {inner_diameter_um: 5.0, wall_thickness_um: 1.25, corner_radius_um: 0.375}
material: {model: elastic, poissons_ratio: 0.4}          # E starts from fit.parameters
loading:  {tare_pressure_Pa: 10.0, pressures_Pa: [50, 100, 150, 200, 250, 300, 362]}  # as in the data
mesh:     {mouth_size_over_Rp: 0.05}
output:   {directory: results/fit-elastic}
fit:
  data: data/average_chondrocyte_equilibria.csv      # relative to this file's folder
  parameters:
    youngs_modulus_Pa: {initial: 300.0, bounds: [50.0, 5000.0]}
