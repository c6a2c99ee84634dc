"""The experiments' envelope (docs/robustness.md): E = 260, 480, 700 Pa; nu = 0.3-0.5; cells of
Dc/Dp = 2, 3, 4 on the study's pipette; suction 140-700 Pa in five pressures, default settings.

A scene docs/robustness.md has reaching 700 Pa must still reach it, with L rising at every
pressure and the penetration within tolerance. A scene it has stopping must stop with the clean
one-line report (or reach 700 Pa, then with the same checks). `make test-hard` runs all 45 on
P2/P1 triangles (the default) and on Q2/Q1 quads, and six scenes on two ranks against one; CI
runs the five hardest of those that complete on triangles, and one on two ranks."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from conftest import scene_dict
from mpi4py import MPI
from test_hard_cases import FAMILIES, MAX_PENETRATION, check_clean_stop

from aspiration.api import solve
from aspiration.model.config import parse_scene
from aspiration.run import run_scene
from aspiration.solver.quantities import BAND_EDGE_OVER_RP

PRESSURES_PA = [140.0, 280.0, 420.0, 560.0, 700.0]
SCENES = list(itertools.product((260.0, 480.0, 700.0), (0.3, 0.4, 0.45, 0.49, 0.5), (10.0, 15.0, 20.0)))
REACHES_700 = {
    *itertools.product((260.0,), (0.3, 0.4), (15.0, 20.0)),  # Dc/Dp 3 on a mesh the check refines
    *itertools.product((260.0,), (0.45, 0.49, 0.5), (15.0, 20.0)),
    *itertools.product((480.0,), (0.3, 0.4), (15.0, 20.0)),
    *itertools.product((480.0,), (0.45, 0.49, 0.5), (10.0, 15.0, 20.0)),
    *itertools.product((700.0,), (0.3, 0.4, 0.45, 0.49, 0.5), (10.0, 15.0, 20.0)),
}
# The small cells that stop: each is drawn in at a limit point that stays put when the run
# repeats itself on finer meshes (on a mouth band widened to cover the contact). The problem
# scales with dp/E, so the limit's dp/E depends on nu alone: E 260 and 480 Pa must agree.
MODEL_LIMITS = {
    *itertools.product((260.0,), (0.3, 0.4, 0.45, 0.49, 0.5), (10.0,)),
    (480.0, 0.3, 10.0),
    (480.0, 0.4, 10.0),
}
LIMIT_DP_OVER_E = {0.3: 1.050, 0.4: 1.361, 0.45: 1.655, 0.49: 2.10, 0.5: 2.29}  # on the finest level
# The incompressible one is drawn in along a sawtooth of element snaps: its peaks on the three
# levels fall by about 2% each (docs/robustness.md), not yet shown to converge.
SAWTOOTH = {(260.0, 0.5, 10.0)}
# Q2/Q1 quads (docs/robustness.md, "The same on Q2/Q1 quadrilaterals") meet the same compressible
# limits, but the six soft incompressible cells stop where their mesh lets them: the stops move
# with the mesh, and the Dc/Dp 3 and 4 ones stop short of the 700 Pa the triangles reach
SOFT_INCOMPRESSIBLE = set(itertools.product((260.0,), (0.49, 0.5), (10.0, 15.0, 20.0)))
REACHES_700_ON = {"triangle": REACHES_700, "quadrilateral": REACHES_700 - SOFT_INCOMPRESSIBLE}
MODEL_LIMITS_ON = {"triangle": MODEL_LIMITS, "quadrilateral": MODEL_LIMITS - SOFT_INCOMPRESSIBLE}
# the softest incompressible cell (the surface layer), one that needs length control, and the
# smallest cells at the largest L, all on triangles; keyed (E, nu, Dc, element) as TWO_RANKS_CI is
CI = {
    (*scene, "triangle")
    for scene in ((260.0, 0.5, 15.0), (260.0, 0.45, 15.0), (700.0, 0.3, 10.0), (480.0, 0.45, 10.0), (480.0, 0.5, 10.0))
}


def _id(E: float, nu: float, Dc: float, element: str = "triangle") -> str:
    return f"E{E:.0f}-nu{nu:g}-Dc{Dc:.0f}{FAMILIES[element]}"


def _ci_marks(key: tuple, ci: set) -> list:
    return [pytest.mark.ci] if key in ci else []


def _param(scene, element):
    return pytest.param(scene, element, marks=_ci_marks((*scene, element), CI), id=_id(*scene, element))


def _scene(E: float, nu: float, Dc: float, element: str = "triangle") -> dict:
    return scene_dict(
        cell__diameter_um=Dc,
        material={"model": "elastic", "youngs_modulus_Pa": E, "poissons_ratio": nu},
        loading__pressures_Pa=PRESSURES_PA,
        output__fields=False,
        mesh__element=element,
    )


@pytest.mark.hard
@pytest.mark.parametrize(("scene", "element"), [_param(s, e) for e in FAMILIES for s in SCENES])
def test_envelope_scene_reaches_700_Pa_or_stops_cleanly(scene, element, tmp_path):
    result = run_scene(parse_scene(_scene(*scene, element)), tmp_path)
    print(f"\nENVELOPE {scene} {element}: {result.status}, {len(result.states)} states; {result.message}")
    if result.status != "completed":
        assert scene not in REACHES_700_ON[element], result.message
        check_clean_stop(result, tmp_path)
        limits = MODEL_LIMITS_ON[element]
        if scene in SAWTOOTH and element == "triangle":
            assert "so it is the model's" in result.message or "it is the mesh's" in result.message, result.message
        else:
            assert ("so it is the model's" in result.message) == (scene in limits), result.message
        E, nu, _ = scene
        if scene in limits:  # past the peak suction the tangent has lost its stability, but nu 0.5
            said = "the tangent has 1 unstable mode" if nu < 0.5 else "the tangent "  # is drawn in on a sawtooth
            assert said in result.message, result.message
            assert result.mesh_check[-1].reached_Pa / E == pytest.approx(LIMIT_DP_OVER_E[nu], rel=0.01)
        return
    requested = [s.length for s in result.states if s.requested]
    assert len(requested) == 1 + len(PRESSURES_PA)
    assert np.all(np.diff(requested) > 0), requested
    assert max(s.penetration for s in result.states) <= MAX_PENETRATION
    # the result's contact stayed on the fine mesh: a run past its band was repeated on a wider one
    band = result.scene.mesh.mouth_band_over_Rp
    assert max(s.contact_reach for s in result.states) <= band - BAND_EDGE_OVER_RP, result.message


# on two ranks: the one that needs length control (in CI), an incompressible small cell, the
# compressible small cell at the largest L, a soft incompressible cell with the surface layer,
# and two of them on quads
TWO_RANKS_CI = {(260.0, 0.45, 15.0, "triangle")}
ON_TWO_RANKS = [
    pytest.param(scene, marks=_ci_marks(scene, TWO_RANKS_CI), id=_id(*scene))
    for scene in (
        *TWO_RANKS_CI,
        (480.0, 0.5, 10.0, "triangle"),
        (700.0, 0.3, 10.0, "triangle"),
        (260.0, 0.5, 20.0, "triangle"),
        (480.0, 0.5, 10.0, "quadrilateral"),
        (700.0, 0.3, 10.0, "quadrilateral"),
    )
]


@pytest.mark.hard
@pytest.mark.mpi
@pytest.mark.parametrize("scene", ON_TWO_RANKS)
def test_an_envelope_scene_on_two_ranks_matches_one(scene):
    """Distributed, every requested L is the one a single rank gets, on the same mesh (`make
    test` runs the CI one under mpirun -n 2, `make test-hard` all of them)."""
    if MPI.COMM_WORLD.size == 1:
        pytest.skip("compares a distributed run with a serial one: run under mpirun")
    data = _scene(*scene)
    parallel, serial = (solve(parse_scene(data), comm) for comm in (MPI.COMM_WORLD, MPI.COMM_SELF))
    assert parallel.completed and serial.completed, (parallel.message, serial.message)
    lengths = [[s.length for s in run.requested] for run in (parallel, serial)]
    assert lengths[0] == pytest.approx(lengths[1], rel=1e-7)
