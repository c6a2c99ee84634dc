"""The Jacobian of every model's residual is the exact derivative of the residual: the Taylor
remainder |r(w + h dw) - r(w) - h J(w) dw| falls as h^2. Checked at a state clear of the glass
and at one pressed into it (the contact and the suction's free-surface weight active), for
each energy of the solid in each material model, and with the cortical tension on."""

from __future__ import annotations

import dolfinx_solver  # noqa: F401

import numpy as np
import pytest
import ufl
import yaml
from conftest import EXAMPLES
from dolfinx import fem
from dolfinx.fem import petsc as fem_petsc
from mpi4py import MPI

from aspiration.model.config import parse_scene
from aspiration.model.geometry import build_geometry
from aspiration.model.problem import build_problem

pytestmark = pytest.mark.fast

MOONEY_RIVLIN = {"energy": "mooney-rivlin", "second_invariant_share": 0.4}
MODELS = {
    "neo-hookean": ("elastic.yaml", {}),
    "mooney-rivlin": ("elastic.yaml", MOONEY_RIVLIN),
    "neo-hookean, incompressible": ("elastic.yaml", {"poissons_ratio": 0.5}),
    "mooney-rivlin, incompressible": ("elastic.yaml", {**MOONEY_RIVLIN, "poissons_ratio": 0.5}),
    "cortical tension": ("elastic.yaml", {"cortical_tension_N_per_m": 1e-4}),
    "viscoelastic": ("creep.yaml", {}),
    "viscoelastic, mooney-rivlin": ("creep.yaml", MOONEY_RIVLIN),
    "biphasic": ("biphasic.yaml", {}),
    "biphasic, mooney-rivlin": ("biphasic.yaml", MOONEY_RIVLIN),
    "biphasic-viscoelastic": ("biphasic-viscoelastic.yaml", {}),
    "biphasic-viscoelastic, mooney-rivlin": ("biphasic-viscoelastic.yaml", MOONEY_RIVLIN),
}
# (u_r, u_z) in Rp: moved off the lip, or pushed 0.01 Rp into it, with a smooth strain on top
STATES = {
    "clear": lambda x: np.vstack([0.03 * x[0] + 0.01 * x[0] * x[1], -0.1 + 0.02 * x[1] - 0.01 * x[0] ** 2]),
    "pressed": lambda x: np.vstack([0.02 * x[0] * x[1], 0.01 + 0.01 * x[1]]),
}


def remainders(problem, steps) -> list[float]:
    w = problem.w
    residual = fem.form(problem.residual)
    jacobian = fem.form(ufl.derivative(problem.residual, w))
    base = fem_petsc.assemble_vector(residual)
    base.ghostUpdate(addv=1, mode=0)  # ADD_VALUES, REVERSE
    A = fem_petsc.assemble_matrix(jacobian)
    A.assemble()
    direction = w.x.petsc_vec.duplicate()
    rng = np.random.default_rng(7)
    direction.array[:] = rng.uniform(-1, 1, direction.array.size) * 1e-2
    change = base.duplicate()
    A.mult(direction, change)
    start = w.x.array.copy()
    out = []
    for h in steps:
        w.x.array[:] = start
        w.x.petsc_vec.axpy(h, direction)
        w.x.scatter_forward()
        moved = fem_petsc.assemble_vector(residual)
        moved.ghostUpdate(addv=1, mode=0)
        moved.axpy(-1.0, base)
        moved.axpy(-h, change)
        out.append(moved.norm())
    w.x.array[:] = start
    w.x.scatter_forward()
    return out


@pytest.mark.parametrize("state", STATES)
@pytest.mark.parametrize("model", MODELS)
def test_the_jacobian_is_the_derivative_of_the_residual(model, state):
    example, material = MODELS[model]
    data = yaml.safe_load((EXAMPLES / example).read_text())
    data["material"].update(material)
    data.setdefault("mesh", {}).update(mouth_size_over_Rp=0.2, bulk_size_over_Rp=0.8)
    scene = parse_scene(data)
    assert scene.material.energy == material.get("energy", "neo-hookean")
    problem = build_problem(scene, build_geometry(scene, MPI.COMM_SELF))
    problem.knobs.suction.value = 1.0
    problem.w.sub(0).interpolate(STATES[state])
    problem.w.sub(1).interpolate(lambda x: 0.1 + 0.05 * x[1])
    problem.w.x.scatter_forward()
    pressed = fem.assemble_scalar(
        fem.form(problem.contact.energy(problem.current_position) * problem.geometry.ds_contact)
    )
    assert (pressed > 0) == (state == "pressed")
    steps = [1e-2 / 2**k for k in range(4)]
    errors = remainders(problem, steps)
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert rates.min() > 1.8, (errors, rates)
