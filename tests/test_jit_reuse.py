"""A rebuilt problem loads its compiled forms from the JIT cache instead of compiling them again.

UFL names a compiled form by its signature, and UFL orders the operands of sums and products by
comparing Constants' reprs, so by the digits of their global count (forms/_ufl_order.py). Without
the numeric order, a scene rebuilt after the count crossed a digit boundary compiled its forms
again (about 2.5 s a scene in a sweep or a fit). A number written into a form as a literal
instead of a Constant does the same for every new cell size.
"""

from __future__ import annotations

import copy
from pathlib import Path

import dolfinx.fem as fem
import dolfinx.jit
import pytest
import yaml
from conftest import EXAMPLES
from mpi4py import MPI

from aspiration.model.config import parse_scene
from aspiration.model.geometry import build_geometry
from aspiration.model.problem import build_problem
from aspiration.solver.equilibrium import Equilibrium


def compiled_libraries() -> set[str]:
    """The compiled form and expression libraries in the JIT cache."""
    return {p.name for p in Path(dolfinx.jit.get_options()["cache_dir"]).glob("libffcx_*.so")}


def build(scene) -> None:
    """Every form and expression the equilibrium solver assembles, JIT-compiled or loaded."""
    problem = build_problem(scene, build_geometry(scene, MPI.COMM_SELF))
    Equilibrium(problem, scene)


@pytest.mark.parametrize("example", ["elastic.yaml", "creep.yaml", "biphasic.yaml"])
def test_the_same_scene_compiles_to_the_same_modules_after_many_constants(example):
    data = yaml.safe_load((EXAMPLES / example).read_text())
    data.setdefault("mesh", {}).update(mouth_size_over_Rp=0.2, bulk_size_over_Rp=0.8)
    scene = parse_scene(data)
    build(scene)  # compiles what the cache does not hold yet
    compiled = compiled_libraries()
    mesh = build_geometry(scene, MPI.COMM_SELF).mesh
    for extra in (5, 50, 500, 5000):  # the global counts cross digit boundaries at different places
        _ = [fem.Constant(mesh, 0.0) for _ in range(extra)]
        build(scene)
        assert compiled_libraries() == compiled
    bigger = copy.deepcopy(data)
    bigger["cell"]["diameter_um"] *= 1.3
    build(parse_scene(bigger))
    assert compiled_libraries() == compiled  # numbers enter as Constants or via the mesh
