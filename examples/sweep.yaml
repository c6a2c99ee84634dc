# Compressibility against cell size: 3 x 3 scenes of the elastic example (S4).
#   aspirate sweep examples/sweep.yaml                 # serial
#   mpirun -n 2 aspirate sweep examples/sweep.yaml     # two scenes at a time
# Run it again to resume: scenes with a completed row in sweep.csv are skipped.
base: elastic.yaml                    # relative to this file; or an inline scene mapping
common:                               # dotted overrides for every scene
  loading.pressures_Pa: [100, 200, 362]
grid:                                 # the cartesian product; the last key varies fastest
  material.poissons_ratio: [0.3, 0.4, 0.5]
  cell.diameter_um: [10.0, 13.7, 20.0]
# or, instead of grid, a list of override mappings:
# scenes:
#   - {material.poissons_ratio: 0.4}
#   - {material.poissons_ratio: 0.5, mesh.element: triangle}
output:
  directory: results/sweep
  fields: false                       # fields.xdmf per scene (default false in sweeps)
ranks_per_scene: 1                    # ranks that share one scene (its own communicator)
quantities: [length_over_Rp, length_um, max_stretch]   # reported at each requested pressure
