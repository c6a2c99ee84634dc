"""The Python API on the elastic example: L against the suction, no files written.

.venv/bin/python examples/api.py
"""

from pathlib import Path

import aspiration

scene = aspiration.load_scene(Path(__file__).with_name("elastic.yaml"))
solution = aspiration.solve(scene)
print(f"{solution.status}: {len(solution.states)} states")
for pressure, length in zip(solution.pressure_Pa, solution.length_um):
    print(f"dp = {pressure:6.1f} Pa   L = {length:.3f} um")
