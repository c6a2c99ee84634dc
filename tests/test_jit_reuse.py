"""A rebuilt problem loads its compiled forms from the JIT cache instead of compiling them again.

UFL names a compiled form by its signature, and UFL orders the operands of sums and products by
comparing Constants' reprs, so by the digits of their global count (forms/_ufl_order.py). Without
the numeric order, a scene rebuilt after the count crossed a digit boundary compiled its forms
again (about 2.5 s a scene in a sweep or a fit). A number written into a form as a literal
instead of a Constant does the same for every new cell size.
"""

from __future__ import annotations

import copy
import hashlib

import dolfinx.fem as fem
import pytest
import yaml
from conftest import EXAMPLES
from mpi4py import MPI

from aspiration.model.config import parse_scene
from aspiration.model.geometry import build_geometry
from aspiration.model.problem import build_problem
from aspiration.solver.equilibrium import Equilibrium


def compiled_modules(scene) -> list[str]:
    """The compiled module of every form and expression the equilibrium solver assembles."""
    problem = build_problem(scene, build_geometry(scene, MPI.COMM_SELF))
    eq = Equilibrium(problem, scene)
    forms = [
        eq.loading.residual_form,
        eq.loading.jacobian_form,
        eq.seating.residual_form,
        eq.seating.jacobian_form,
        *eq.volume._forms,
    ]
    expressions = [
        eq.contact.pressure_expression,
        eq.contact._expression,
        eq.folds._expression,
        eq.stretch.field.expression,
    ]
    return [hashlib.sha1(str(f.code).encode()).hexdigest() for f in [*forms, *expressions]]


@pytest.mark.parametrize("example", ["elastic.yaml", "creep.yaml", "biphasic.yaml"])
def test_the_same_scene_compiles_to_the_same_modules_after_many_constants(example):
    data = yaml.safe_load((EXAMPLES / example).read_text())
    data.setdefault("mesh", {}).update(mouth_size_over_Rp=0.2, bulk_size_over_Rp=0.8)
    scene = parse_scene(data)
    first = compiled_modules(scene)
    mesh = build_geometry(scene, MPI.COMM_SELF).mesh
    _ = [fem.Constant(mesh, 0.0) for _ in range(150)]  # global counts cross a digit boundary
    assert compiled_modules(scene) == first
    bigger = copy.deepcopy(data)
    bigger["cell"]["diameter_um"] *= 1.3
    assert compiled_modules(parse_scene(bigger)) == first  # numbers enter as Constants or via the mesh
