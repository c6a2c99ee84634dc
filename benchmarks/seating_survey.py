"""python benchmarks/seating_survey.py [LADDER ...]: Newton iterations of seating over 42 scenes.

The seating ladder (`solver.seating.spring_E_per_Rp`) shapes the path to the tare state only, so
a ladder is judged by two numbers over a spread of scenes: how many seat, and the Newton
iterations they take (the removal of the spring included). The scenes: Dc/Dp 1.3, 2, 3, 4 and 6;
nu 0.3 and 0.5; E 260 and 700 Pa; triangles and quadrilaterals (40), plus a sharp lip
(rf 0.02 Rp) and the cortical tension (1e-4 N/m) on the elastic example. A LADDER is a
comma-separated list of springs in E/Rp ("10,0.1"); the default ladder when none is given.
"""

from __future__ import annotations

import itertools
import logging
import sys
from pathlib import Path

import dolfinx_solver  # noqa: F401

import yaml

ROOT = Path(__file__).resolve().parents[1]
DIAMETER_RATIOS = [1.3, 2.0, 3.0, 4.0, 6.0]
POISSONS_RATIOS = [0.3, 0.5]
MODULI_PA = [260.0, 700.0]
FAMILIES = ["triangle", "quadrilateral"]


def survey_scenes() -> list[tuple[str, dict]]:
    """(label, scene dict) for the 42 seatings."""
    base = yaml.safe_load((ROOT / "examples" / "elastic.yaml").read_text())
    base["output"] = {"fields": False}
    pipette_um = base["pipette"]["inner_diameter_um"]
    scenes = []
    for ratio, nu, E, family in itertools.product(DIAMETER_RATIOS, POISSONS_RATIOS, MODULI_PA, FAMILIES):
        scene = yaml.safe_load(yaml.safe_dump(base))
        scene["cell"]["diameter_um"] = ratio * pipette_um
        scene["material"].update(youngs_modulus_Pa=E, poissons_ratio=nu)
        scene["mesh"] = {"element": family}
        scenes.append((f"Dc/Dp {ratio:g} nu {nu:g} E {E:g} {family[:4]}", scene))
    sharp = yaml.safe_load(yaml.safe_dump(base))
    sharp["pipette"]["corner_radius_um"] = 0.02 * pipette_um / 2
    tense = yaml.safe_load(yaml.safe_dump(base))
    tense["material"]["cortical_tension_N_per_m"] = 1e-4
    return [*scenes, ("sharp lip rf 0.02 Rp", sharp), ("cortical tension 1e-4 N/m", tense)]


def seat_once(scene_data: dict, ladder: list[float] | None) -> tuple[bool, int, str]:
    """Seat one scene: (seated, Newton iterations, failure message)."""
    from aspiration.api import Simulation
    from aspiration.model.config import parse_scene
    from aspiration.solver.driver import AspirationRun, RunFailed

    if ladder is not None:
        scene_data = {**scene_data, "solver": {"seating": {"spring_E_per_Rp": ladder}}}
    sim = Simulation(parse_scene(scene_data))
    run = AspirationRun(sim.scene, sim.problem, sim.equilibrium, lambda state: None)
    try:
        state = run.seat()
    except RunFailed as exc:
        return False, 0, str(exc)
    return True, sum(r.iterations for r in state.newton), ""


def main(argv: list[str]) -> int:
    logging.basicConfig(level=logging.WARNING)
    ladders = [[float(k) for k in arg.split(",")] for arg in argv] or [None]
    scenes = survey_scenes()
    print(
        "| scene | "
        + " | ".join("default" if lad is None else ", ".join(f"{k:g}" for k in lad) for lad in ladders)
        + " |"
    )
    print("| --- " * (len(ladders) + 1) + "|")
    totals = [[0, 0] for _ in ladders]  # seated, iterations
    for label, scene in scenes:
        cells = []
        for total, ladder in zip(totals, ladders):
            seated, iterations, message = seat_once(scene, ladder)
            total[0] += seated
            total[1] += iterations
            cells.append(str(iterations) if seated else f"FAILED ({message})")
        print(f"| {label} | " + " | ".join(cells) + " |", flush=True)
    print("| seated, iterations | " + " | ".join(f"{s} of {len(scenes)}, {i}" for s, i in totals) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
