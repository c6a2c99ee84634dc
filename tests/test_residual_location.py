"""Where a failed Newton solve's residual is largest (aspiration.solver.residual_location): the
equation and the node, in the -v trace. Serial and on 2 ranks."""

from __future__ import annotations

import math

import dolfinx_solver  # noqa: F401

import numpy as np
import pytest
from conftest import QUICK, scene_dict
from dolfinx import mesh
from mpi4py import MPI

from aspiration.api import Simulation
from aspiration.model.config import parse_scene
from aspiration.model.problem import taylor_hood_space
from aspiration.solver.residual_location import ResidualLocation

pytestmark = pytest.mark.mpi


EQUATIONS = [(0, 0, "radial momentum"), (0, 1, "axial momentum"), (1, 0, "pressure")]


@pytest.mark.parametrize("cell", [mesh.CellType.triangle, mesh.CellType.quadrilateral])
@pytest.mark.parametrize(("sub", "component", "equation"), EQUATIONS)
def test_the_largest_entry_is_named_with_its_equation_and_node(cell, sub, component, equation):
    """One large entry planted at the node nearest (0.7, 0.3) of a unit square: the locator names
    its equation and that node, on every rank."""
    W = taylor_hood_space(mesh.create_unit_square(MPI.COMM_WORLD, 4, 4, cell))
    V, to_mixed = W.sub(sub).collapse()
    bs = V.dofmap.index_map_bs
    dofs = np.asarray(to_mixed).reshape(-1, bs)[:, component]
    positions = V.tabulate_dof_coordinates()[:, :2]
    owned = W.dofmap.index_map.size_local * W.dofmap.index_map_bs
    mine = dofs < owned
    distance = np.linalg.norm(positions[mine] - [0.7, 0.3], axis=1)
    nearest = W.mesh.comm.allreduce(distance.min() if len(distance) else np.inf, op=MPI.MIN)
    residual = np.full(owned, 1e-3)
    if len(distance) and distance.min() == nearest:
        residual[dofs[mine][np.argmin(distance)]] = 5.0
    r, z = positions[mine][np.argmin(distance)] if len(distance) and distance.min() == nearest else (np.nan, np.nan)
    node = W.mesh.comm.allgather((r, z))
    r, z = next(p for p in node if not np.isnan(p[0]))
    line = ResidualLocation(W)(residual)
    expected = f"largest residual 5.00e+00 in the {equation} equation at reference (r, z) = ({r:.3f}, {z:.3f}) Rp"
    assert line == expected


def test_depth_and_arc_from_the_touch_point():
    """A node on the sphere at the touch point is 0 deep and 0 along; one at the tip is 0 deep and
    the touch point's polar angle times the radius toward the tip."""
    from meshes import CellPlacement

    place = CellPlacement(cell_radius=3.0, centre_z=-2.0, touch_point=(1.2, -2.0 + math.sqrt(9 - 1.44)))
    W = taylor_hood_space(mesh.create_unit_square(MPI.COMM_WORLD, 1, 1))
    locate = ResidualLocation(W, place)
    at_touch = "0.000 Rp below the surface, +0.000 Rp of arc from the touch point"
    assert locate._on_the_cell(*place.touch_point) == at_touch
    tip = f"{-3.0 * place.touch_polar_angle:+.3f}"
    assert locate._on_the_cell(0.0, 1.0) == f"0.000 Rp below the surface, {tip} Rp of arc from the touch point"
    assert locate._on_the_cell(0.0, -2.0).startswith("3.000 Rp below")


def test_a_non_finite_entry_is_the_largest():
    W = taylor_hood_space(mesh.create_unit_square(MPI.COMM_WORLD, 2, 2))
    owned = W.dofmap.index_map.size_local * W.dofmap.index_map_bs
    residual = np.ones(owned)
    if W.mesh.comm.rank == 0 and owned:
        residual[0] = np.nan
    assert "largest residual inf" in ResidualLocation(W)(residual)


def test_a_failed_solve_reports_where_and_a_converged_one_does_not():
    """The quick scene with one Newton iteration allowed: its failed reports name an equation and a
    reference position inside the cell; with the default cap it converges and names nothing."""
    failing = Simulation(parse_scene(scene_dict(**QUICK, solver__newton__max_iterations=1)))
    solution = failing.solve()
    assert not solution.completed
    failed = [r for r in failing.equilibrium.seating.stats.reports if not r.converged]
    assert failed and all(" equation at reference (r, z) = (" in r.trace() for r in failed)
    assert all("Rp below the surface, " in r.largest_residual for r in failed)
    converged = Simulation(parse_scene(scene_dict(**QUICK)))
    assert converged.solve().completed
    reports = converged.equilibrium.loading.stats.reports
    assert reports and all(r.largest_residual == "" for r in reports if r.converged)


def test_a_stopped_continuation_names_where_its_last_solve_failed(monkeypatch):
    """Refused above 100 Pa with a located failure and length control giving up: the one-line
    stop names the place."""
    from test_length_control import _run

    from aspiration.solver import continuation, length_control
    from aspiration.solver.driver import RunFailed
    from aspiration.solver.newton import NewtonReport

    run = _run()
    continuation.continue_through(run, [100.0])
    held, solve, knobs = run.scales.stress(100.0), run.eq.solve, run.problem.knobs
    place = "largest residual 1.00e+00 in the pressure equation at reference (r, z) = (1.000, 0.000) Rp"

    def refuse_above_100_Pa(solver=None, *, seating=False, border=None):
        if border is None and not seating and float(knobs.suction.value) > held * (1 + 1e-12):
            return False, [NewtonReport(False, 30, "refused by the test", (1.0,), 0.0, largest_residual=place)]
        return solve(solver, seating=seating, border=border)

    monkeypatch.setattr(run.eq, "solve", refuse_above_100_Pa)
    monkeypatch.setattr(continuation, "follow_length", lambda run, target: length_control.LengthOutcome(False, ""))
    with pytest.raises(
        RunFailed, match=r"\(last Newton: refused by the test; largest residual 1.00e\+00 in the pressure"
    ):
        continuation.continue_through(run, [150.0])
