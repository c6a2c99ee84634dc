"""The residual and Jacobian kernels are compiled for speed (aspiration.solver.newton.kernel_jit_options):
the numbers they give are the -O2 build's to round-off. No -ffast-math: Newton rejects a trial
iterate by the NaN an inverted element gives, which finite-math code may drop."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import QUICK, scene_dict
from mpi4py import MPI

from aspiration.api import Simulation
from aspiration.model.config import NewtonSettings, parse_scene
from aspiration.solver.newton import NewtonSolver, kernel_jit_options

PLAIN = {"cffi_extra_compile_args": ["-O2"]}  # dolfinx's own default


def test_the_callers_options_win_and_the_cpu_is_in_the_cache_key():
    options = kernel_jit_options({"timeout": 120})
    assert options["timeout"] == 120
    flags = options["cffi_extra_compile_args"]
    assert "-O3" in flags and not any("fast-math" in f or "finite-math" in f for f in flags)
    if "-march=native" in flags:  # the code is this CPU's: another CPU must not load it from a shared cache
        assert any(f.startswith("-DASPIRATION_CPU=") for f in flags)
    assert kernel_jit_options(PLAIN)["cffi_extra_compile_args"] == ["-O2"]


@pytest.fixture(scope="module")
def simulation():
    """A converged state under a suction it was not solved for: every term awake, nothing inverted."""
    simulation = Simulation(parse_scene(scene_dict(**QUICK)), MPI.COMM_SELF)
    assert simulation.solve().completed
    suction = simulation.problem.knobs.suction
    suction.value = 1.5 * float(suction.value)
    return simulation


def test_the_fast_kernels_give_the_plain_ones_numbers(simulation):
    fast, problem = simulation.equilibrium.loading, simulation.problem  # compiled with kernel_jit_options
    plain = NewtonSolver(
        problem.residual, problem.w, problem.bcs, prefix="kernels_", settings=NewtonSettings(), jit_options=PLAIN
    )
    assert fast.residual_norm() == pytest.approx(plain.residual_norm(), rel=1e-12)
    assert np.allclose(fast.b.array, plain.b.array, rtol=0, atol=1e-12 * plain.b.norm())
    difference = fast.assemble_jacobian().copy()
    difference.axpy(-1.0, plain.assemble_jacobian())
    assert difference.norm() <= 1e-12 * plain.A.norm()
