"""The scene and the model it describes: the validated config (config), its scales, the mesh
and measures (geometry), the composed weak problem (problem), the history of time-dependent
models, and the closed forms the model is checked and compared against."""
