"""The inertia of the tangent (aspiration.solver.stability): a stable state has exactly as many
negative eigenvalues as the pressure has dofs, for the compressible and the incompressible cell,
on both element families, serially and distributed (a sign or count wrong anywhere in the mixed
tangent's structure would show as a difference). Unstable states past the small cells' limit
points: tests/hard/test_envelope.py."""

from __future__ import annotations

import pytest
from conftest import scene_dict
from mpi4py import MPI

from aspiration.api import Simulation
from aspiration.model.config import parse_scene
from aspiration.solver.stability import TangentInertia

pytestmark = pytest.mark.mpi


@pytest.mark.parametrize("element", ["triangle", "quadrilateral"])
@pytest.mark.parametrize("nu", [0.4, 0.5])
def test_an_aspirated_cell_at_a_moderate_suction_is_stable(element, nu):
    scene = parse_scene(
        scene_dict(
            material={"model": "elastic", "youngs_modulus_Pa": 480.0, "poissons_ratio": nu},
            loading__pressures_Pa=[200.0],
            mesh={"element": element, "mouth_size_over_Rp": 0.1, "bulk_size_over_Rp": 1.0},
            output__fields=False,
        )
    )
    simulation = Simulation(scene, MPI.COMM_WORLD)
    assert simulation.solve().completed
    assert TangentInertia(simulation.equilibrium.loading).unstable_modes() == 0
