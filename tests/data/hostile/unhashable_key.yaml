# Wrong: a list as a mapping key
? [cell, pipette]
: 1
