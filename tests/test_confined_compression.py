"""docs/model.md §6: biphasic confined-compression creep against the series solution, with the forms of
forms/biphasic.py on a column mesh from meshes/ (small-strain limit of the large-deformation
model)."""

from __future__ import annotations

import math

import dolfinx_solver  # noqa: F401

import numpy as np
import pytest
import ufl
from conftest import lame_from_young
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from aspiration.model.config import NewtonSettings
from aspiration.model.geometry import cell_size
from aspiration.model.problem import taylor_hood_space
from aspiration.solver.newton import NewtonSolver
from forms.biphasic import Darcy, total_first_piola
from forms.equilibrium import stress_power
from forms.kinematics import deformation_gradient, radius
from forms.neo_hookean import NeoHookean
from meshes import ColumnTags, column

pytestmark = pytest.mark.mpi

NU, HEIGHT, K = 0.4, 1.0, 1.0
G, INV_KAPPA = lame_from_young(2 * (1 + NU), NU)  # G = 1
H_A = 1 / INV_KAPPA + 4 * G / 3  # aggregate modulus
SIGMA0 = 1e-4 * H_A  # small strain


def series(t_hat, terms=200):
    """u(h, t) / (sigma0 h / H_A) for t_hat = H_A k t / h^2 (docs/model.md §6)."""
    n = np.arange(terms)[:, None] + 0.5
    return 1 - 2 * np.sum(np.exp(-(n**2) * math.pi**2 * np.atleast_1d(t_hat)) / (n**2 * math.pi**2), axis=0)


@pytest.mark.parametrize("element", ["quadrilateral", "triangle"])
def test_confined_compression_creep_follows_the_series(element):
    col = column(0.05, HEIGHT, layers=40, progression=1.08, element=element)
    mesh, tags = col.mesh, col.facet_tags
    W = taylor_hood_space(mesh)
    w, w_old = fem.Function(W), fem.Function(W)
    u, p = ufl.split(w)
    v, q = ufl.TestFunctions(W)
    X = ufl.SpatialCoordinate(mesh)
    F = deformation_gradient(u, X)
    F_old = deformation_gradient(ufl.split(w_old)[0], X)
    N = ufl.FacetNormal(mesh)
    dx = ufl.Measure("dx", mesh, metadata={"quadrature_degree": 4})
    ds = ufl.Measure("ds", mesh, subdomain_data=tags, metadata={"quadrature_degree": 4})
    dt = fem.Constant(mesh, 1.0)
    darcy = Darcy(K, dt)
    solid = NeoHookean(G, INV_KAPPA)
    penalty = 50 * K / cell_size(mesh)
    residual = (
        stress_power(total_first_piola(solid.compressible_first_piola(F), F, p), v, X) * dx
        + SIGMA0 * v[1] * radius(X) * ds(int(ColumnTags.TOP))  # compressive total traction
        + darcy.mass_balance(F, F_old, p, q, X) * dx
        + darcy.nitsche_pressure(F, p, q, 0.0, 1.0, penalty, N, X) * ds(int(ColumnTags.TOP))  # drained top
    )
    fdim = mesh.topology.dim - 1
    bcs = []
    for tag, component in ((ColumnTags.AXIS, 0), (ColumnTags.SIDE, 0), (ColumnTags.BOTTOM, 1)):
        sub = W.sub(0).sub(component)
        bcs.append(
            fem.dirichletbc(PETSc.ScalarType(0), fem.locate_dofs_topological(sub, fdim, tags.find(int(tag))), sub)
        )
    solver = NewtonSolver(residual, w, bcs, prefix="confined_", settings=NewtonSettings(rtol=1e-9, atol=1e-13))
    top = fem.locate_dofs_geometrical(
        (W.sub(0).sub(1), W.sub(0).sub(1).collapse()[0]), lambda x: np.isclose(x[1], HEIGHT) & np.isclose(x[0], 0.0)
    )[0]
    owned = top[top < W.dofmap.index_map.size_local * W.dofmap.index_map_bs]

    scale = HEIGHT**2 / (H_A * K)  # t = t_hat * scale
    times = scale * np.geomspace(1e-4, 2.0, 600)
    t_prev, computed = 0.0, []
    for t in times:
        dt.value = t - t_prev
        report = solver.solve()
        assert report.converged, report.reason
        w_old.x.array[:] = w.x.array
        settlement = -MPI.COMM_WORLD.allreduce(float(w.x.array[owned[0]]) if owned.size else 0.0)
        computed.append(settlement / (SIGMA0 * HEIGHT / H_A))
        t_prev = t
    t_hat = times / scale
    window = (t_hat > 0.01) & (t_hat < 2.0)
    error = np.abs(np.array(computed) - series(t_hat)) / series(t_hat)
    assert np.max(error[window]) < 0.01, np.max(error[window])
