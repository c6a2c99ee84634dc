# The average chondrocyte of the reference study (docs/model.md §1), compressible neo-Hookean (S4).
cell:     {diameter_um: 13.7}
pipette:  {inner_diameter_um: 5.0, wall_thickness_um: 1.25, corner_radius_um: 0.375}
material: {model: elastic, youngs_modulus_Pa: 480.0, poissons_ratio: 0.4}   # 0.5 = incompressible
loading:  {tare_pressure_Pa: 10.0, pressures_Pa: [50, 100, 200, 362, 500]}       # equilibria, in order
# mesh and time tolerances come from solver.accuracy (default: P2/P1 triangles, mouth 0.07 Rp); keys set here win
output:   {directory: results/elastic}
