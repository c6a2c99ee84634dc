"""Verification of the aspiration scene against closed forms and against itself under
refinement (issue: elastic end to end). Each test asserts a number; docs/verification.md
records what they produced."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import scene_dict
from mpi4py import MPI

from aspiration.model.config import parse_scene
from aspiration.model.scales import Scales
from aspiration.run import run_scene

E = 480.0


def lengths(tmp_path, **changes) -> tuple[np.ndarray, object]:
    """L/Rp at the requested pressures (tare excluded) of the example modified by changes."""
    changes.setdefault("output__fields", False)
    result = run_scene(parse_scene(scene_dict(**changes)), tmp_path, MPI.COMM_WORLD)
    assert result.status == "completed", result.message
    return np.array([s.length for s in result.requested[1:]]), result


def test_theret_limit_large_incompressible_cell(tmp_path):
    """Dc/Dp = 8, nu = 0.5, tare 0.01 E: slope of L/Rp against dp/E over [0.1, 0.3] is
    3 Phi / (2 pi) = 0.955-1.003 for Phi = 2.0-2.1 (S2) within [0.90, 1.10]."""
    loads = np.array([0.05, 0.1, 0.15, 0.2, 0.25, 0.3])
    L, _ = lengths(
        tmp_path,
        cell__diameter_um=40.0,
        material__poissons_ratio=0.5,
        loading__tare_pressure_Pa=0.01 * E,
        loading__pressures_Pa=list(loads * E),
    )
    fit = loads >= 0.1
    slope, intercept = np.polyfit(loads[fit], L[fit], 1)
    assert 0.90 <= slope <= 1.10
    # below ~0.05 the cell is still seating on the rounded lip (Hertz-like): L/(dp/E) is higher
    assert L[0] / loads[0] > slope


def test_large_aspiration_beyond_dp_over_E_of_one(tmp_path):
    """Dc/Dp = 2.74, nu = 0.4: continuation to dp/E = 1.0 converges with L/Rp above 1.3."""
    L, result = lengths(tmp_path, loading__pressures_Pa=[0.25 * E, 0.5 * E, 0.75 * E, 1.0 * E])
    assert L[-1] > 1.3
    assert np.all(np.diff(L) > 0)
    assert max(s.penetration for s in result.states) < 2.5e-3


def _solved(pressures_Pa, **changes):
    """The run object of the example after continuing through pressures_Pa (no files)."""
    from aspiration.model.geometry import build_geometry
    from aspiration.model.problem import build_problem
    from aspiration.solver.driver import AspirationRun, Equilibrium
    from aspiration.solver.protocol import follow_loading

    scene = parse_scene(scene_dict(output__fields=False, loading__pressures_Pa=pressures_Pa, **changes))
    problem = build_problem(scene, build_geometry(scene))
    run = AspirationRun(scene, problem, Equilibrium(problem, scene), lambda state: None)
    run.seat()
    follow_loading(run)
    return run


def test_one_step_and_five_agree():
    """L depends on the load only: 362 Pa in one step and in five agree to 1e-6 relative
    (measured: identical to the last bit on this build)."""
    one = _solved([362.0]).states[-1].length
    five = _solved([72.4, 144.8, 217.2, 289.6, 362.0]).states[-1].length
    assert abs(one - five) < 1e-6 * five


def test_the_seal_inside_the_contact_does_not_move_L():
    """Moving the seal by up to 10 deg inside the sealed arc and re-solving changes L by less
    than 1e-5 relative (measured below 1e-12): the suction acts on the free surface only."""
    import math

    run = _solved([362.0])
    eq, knobs = run.eq, run.problem.knobs
    base, half = float(knobs.seal_angle.value), float(knobs.seal_half_width.value)
    length = eq.tip() - run.tare_tip
    first, _, last = eq.contact.arc(eq.sealed * float(knobs.suction.value) + eq.band)
    moved = 0
    for shift in (-10.0, -5.0, 5.0, 10.0):
        angle = base + math.radians(shift)
        if not (first <= angle - half and angle + half <= last):
            continue
        knobs.seal_angle.value = angle
        assert eq.loading.solve().converged
        assert abs(eq.tip() - run.tare_tip - length) < 1e-5 * length
        moved += 1
    assert moved >= 2


def test_an_elastic_cell_retraces_its_loading_curve(tmp_path):
    """Unloading in the equilibrium runs: 100, 200, 362, 200, 100 and back to the 10 Pa tare; L on
    the way down equals L on the way up within 1e-4 relative, and L is 0 at the tare again."""
    L, _ = lengths(tmp_path, loading__pressures_Pa=[100.0, 200.0, 362.0, 200.0, 100.0, 10.0])
    assert L[3] == pytest.approx(L[1], rel=1e-4) and L[4] == pytest.approx(L[0], rel=1e-4)
    assert abs(L[5]) < 1e-5


def test_seating_regularisation_vanishes_from_L(tmp_path):
    """The spring used for seating leaves no trace: two different seating ladders give the same
    L/Rp to 1e-6 (the tare is solved without it)."""
    common = {"mesh__mouth_size_over_Rp": 0.08, "loading__pressures_Pa": [100.0, 240.0]}
    default, _ = lengths(tmp_path / "a", **common)
    other, _ = lengths(tmp_path / "b", **common, solver__seating={"spring_E_per_Rp": [1.0, 1e-2, 1e-5]})
    assert np.max(np.abs(default - other)) < 1e-6


def test_the_rungs_tolerance_leaves_no_trace(tmp_path):
    """The rungs are solved loosely (solver.seating.rtol) and the tare state tightly: the same L/Rp
    to 1e-8 as with every rung solved to solver.newton.rtol."""
    common = {"mesh__mouth_size_over_Rp": 0.08, "loading__pressures_Pa": [100.0]}
    default, _ = lengths(tmp_path / "a", **common)
    tight, _ = lengths(tmp_path / "b", **common, solver__seating__rtol=1e-9)
    assert np.max(np.abs(default - tight)) < 1e-8


def test_a_cell_that_slides_off_without_the_spring_gets_a_softer_rung():
    """A small cell under a large tare/E (Dc/Dp 1.3, E 260 Pa) leaves the lip when the last rung's
    0.1 E/Rp spring is removed; seating relaxes the spring tenfold more, and then the cell seats."""
    from aspiration.api import Simulation
    from aspiration.solver.driver import AspirationRun

    data = scene_dict(cell__diameter_um=6.5, material__youngs_modulus_Pa=260.0, material__poissons_ratio=0.3)
    sim = Simulation(parse_scene(data))
    assert sim.scene.solver.seating.spring_E_per_Rp == [10.0, 0.1]
    eq, spring = sim.equilibrium, sim.problem.knobs.spring
    springs: list[float] = []
    solve = eq.solve

    def spy(solver=None, **kw):
        springs.append(float(spring.value) / Scales.of(sim.scene).from_E(1.0))
        return solve(solver, **kw)

    eq.solve = spy
    run = AspirationRun(sim.scene, sim.problem, eq, lambda state: None)
    run.seat()  # raises SeatingFailed if it cannot
    assert springs[:3] == pytest.approx([10.0, 0.1, 0.0])  # the removal from 0.1 E/Rp fails...
    assert springs[-2:] == pytest.approx([0.01, 0.0])  # ...and succeeds from 0.01 (a rung split on the way)
    assert run.states and run.states[0].length == 0.0


@pytest.mark.parametrize("element", ["quadrilateral", "triangle"])
def test_quadrature_degree_4_is_enough(tmp_path, element):
    """The default quadrature degree 4 against degree 8 on the same mesh: L/Rp within 0.05%."""
    common = {"mesh__element": element, "loading__pressures_Pa": [240.0]}
    low, _ = lengths(tmp_path / "q4", **common)
    high, _ = lengths(tmp_path / "q8", **common, mesh__quadrature_degree=8)
    assert abs(low[0] - high[0]) < 5e-4 * high[0]


def test_mesh_convergence_at_half_E(tmp_path):
    """L/Rp at dp/E = 0.5, Dc/Dp = 2.74, nu = 0.4 on three meshes (all sizes divided by sqrt 2
    each time, the first one the default): L agrees within 5e-4 relative on all three (it has no
    readable order at this level: docs/verification.md), and the penetration, which the
    penalty's 1/h stiffness makes consistent, falls with every refinement."""
    values, penetrations = [], []
    for k, mouth in enumerate((0.07, 0.05, 0.035)):
        L, result = lengths(
            tmp_path / str(k),
            mesh__element="triangle",
            mesh__mouth_size_over_Rp=mouth,
            mesh__bulk_size_over_Rp=10 * mouth,
            loading__pressures_Pa=[0.5 * E],
        )
        values.append(L[-1])
        penetrations.append(max(s.penetration for s in result.states))
    assert max(values) - min(values) < 5e-4 * values[-1]
    assert penetrations[0] > penetrations[1] > penetrations[2]
