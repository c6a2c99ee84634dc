# Hostile: an alias inside its own anchor, a structure that contains itself
cell: &c {diameter_um: *c}
