"""mesh.volume_least_squares_over_G on a whole scene: the incompressible cell under the lip keeps
its volume element by element, at the length the plain u-p pair gives (the term is consistent)."""

from __future__ import annotations

import pytest
from conftest import scene_dict
from mpi4py import MPI

from aspiration.api import Simulation
from aspiration.model.config import parse_scene

SCENE = {
    "material__poissons_ratio": 0.5,
    "mesh__mouth_size_over_Rp": 0.1,
    "mesh__bulk_size_over_Rp": 0.8,
    "output__fields": False,
    "loading__pressures_Pa": [400.0],  # dp/E 0.83: the lip squeezes the surface layer
}


def last_state(weight: float):
    scene = parse_scene(scene_dict(**SCENE, mesh__volume_least_squares_over_G=weight))
    solution = Simulation(scene, MPI.COMM_SELF).solve()
    assert solution.completed, solution.message
    return solution.states[-1]


@pytest.mark.fast
def test_the_cell_keeps_its_volume_at_the_same_length():
    plain, squared = last_state(0.0), last_state(10.0)
    assert squared.length == pytest.approx(plain.length, rel=5e-3)
    assert 1 - squared.min_volume_ratio < 0.7 * (1 - plain.min_volume_ratio), (plain, squared)


def test_the_incompressible_example_completes_on_the_default_mesh():
    """Without the term this scene stops at 290 Pa on the default mesh (the lip inverts elements
    and folds the surface; docs/robustness.md); with it, it reaches 500 Pa at the L of the plain
    pair one level finer."""
    base = {"material__poissons_ratio": 0.5, "output__fields": False, "solver__refine_on_stop": 0}
    squared = Simulation(parse_scene(scene_dict(**base, mesh__volume_least_squares_over_G=10.0)), MPI.COMM_SELF)
    finer = Simulation(parse_scene(scene_dict(**base, mesh__refinement=1)), MPI.COMM_SELF)
    solutions = squared.solve(), finer.solve()
    for solution in solutions:
        assert solution.completed, solution.message
    assert solutions[0].states[-1].length == pytest.approx(solutions[1].states[-1].length, rel=5e-3)
