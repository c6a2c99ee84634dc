"""Accuracy presets, `solver.accuracy: fast | default | reference`.

A preset fills in the mesh and time-tolerance keys a scene does not set itself; keys the
scene sets win. The values are the cheapest settings that `make bench` (docs/benchmarks.md)
showed to meet each target on the examples:

- fast, 2%: P2/P1 triangles at mouth 0.1 Rp (0.5% on the elastic example with 1474 dofs against
  the default's 2312), time tolerances 4x looser than the default;
- default, 0.5%: the schema's defaults, P2/P1 triangles at mouth 0.07 Rp (0.2% on the elastic
  example; Q2/Q1 quads at 0.07 Rp are as accurate, at about twice the Newton iterations, and
  the hard cases and the envelope of docs/robustness.md are measured on these triangles) and the
  default time tolerances. A nearly incompressible cell (an elastic or viscoelastic model with
  nu > 0.45) also gets a 0.035 Rp layer on the surface of the mouth band: without it the P1
  pressure cannot hold J near 1 where the lip bends the surface around its rounding, and L is
  off by up to 3.3% at nu 0.49-0.5 (docs/robustness.md), against 0.3% at nu <= 0.45;
- reference, 0.05%: P2/P1 triangles, mouth 0.025 Rp, time tolerances 64x tighter.
"""

from __future__ import annotations

import copy
from typing import Any

TARGETS = {"fast": 2e-2, "default": 5e-3, "reference": 5e-4}  # relative error of L

PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "fast": {
        "mesh": {"mouth_size_over_Rp": 0.1, "bulk_size_over_Rp": 1.0},
        "time_stepping": {"stress_tolerance_over_G": 1.6e-2, "volume_tolerance": 4.8e-2},
    },
    "default": {"mesh": {}, "time_stepping": {}},
    "reference": {
        "mesh": {"element": "triangle", "mouth_size_over_Rp": 0.025, "bulk_size_over_Rp": 0.25},
        "time_stepping": {"stress_tolerance_over_G": 6.25e-5, "volume_tolerance": 1.9e-4},
    },
}

# what a preset adds for a nearly incompressible cell; the reference mouth is already finer
INCOMPRESSIBLE_MESH: dict[str, dict[str, Any]] = {"default": {"surface_size_over_Rp": 0.035}}
NEARLY_INCOMPRESSIBLE_NU = 0.45  # the largest nu measured to keep the default mesh within 0.5%


def apply_preset(data: Any) -> Any:
    """The raw scene with the preset's values under the keys it leaves unset. Anything that is
    not a mapping, or an unknown preset name, is passed through for the schema to reject."""
    if not isinstance(data, dict):
        return data
    solver = data.get("solver")
    name = solver.get("accuracy", "default") if isinstance(solver, dict) else "default"
    preset = PRESETS.get(name) if isinstance(name, str) else None
    if not preset:
        return data
    data = copy.deepcopy(data)
    mesh = preset["mesh"] | (INCOMPRESSIBLE_MESH.get(name, {}) if _nearly_incompressible(data) else {})
    for section, values in (("mesh", mesh), ("time_stepping", preset["time_stepping"])):
        if not values:
            continue
        # time-stepping values come only from a preset named in `solver`, so it is a mapping
        target = data.setdefault("mesh", {}) if section == "mesh" else data["solver"].setdefault(section, {})
        if isinstance(target, dict):  # anything else is for the schema to reject
            for key, value in values.items():
                target.setdefault(key, value)
    return data


def _nearly_incompressible(data: dict) -> bool:
    """An elastic or viscoelastic cell with nu above NEARLY_INCOMPRESSIBLE_NU. A biphasic cell
    is left out: its skeleton's nu is the drained one (docs/robustness.md says what its undrained
    response costs in accuracy)."""
    material = data.get("material")
    if not isinstance(material, dict) or material.get("model") == "biphasic":
        return False
    nu = material.get("poissons_ratio")
    return isinstance(nu, (int, float)) and not isinstance(nu, bool) and nu > NEARLY_INCOMPRESSIBLE_NU
