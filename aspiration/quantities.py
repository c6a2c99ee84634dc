"""Exported quantities: one small class each, evaluated on the current state, MPI-safe.

Nodal fields live in the P2 (Q2) space of the quadratic geometry, so that they are also what
the XDMF writer stores. Reductions run over owned dofs only and are allreduced; an empty local
array contributes the neutral element.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import basix
import numpy as np
import ufl
from mpi4py import MPI

import dolfinx_solver  # noqa: F401
import dolfinx.la
from dolfinx import fem

from aspiration.geometry import SURFACE_QUADRATURE_DEGREE
from aspiration.problem import AspirationProblem
from forms.kinematics import radius
from meshes import Tags


def global_max(comm: MPI.Comm, values: np.ndarray) -> float:
    return comm.allreduce(float(values.max()) if values.size else -math.inf, op=MPI.MAX)


def global_min(comm: MPI.Comm, values: np.ndarray) -> float:
    return comm.allreduce(float(values.min()) if values.size else math.inf, op=MPI.MIN)


@dataclass
class NodalField:
    """A UFL expression interpolated into the quadratic nodal space, refreshed on demand."""

    function: fem.Function
    expression: fem.Expression

    @classmethod
    def of(cls, expr, problem: AspirationProblem, name: str, shape: tuple[int, ...] = ()) -> NodalField:
        space = fem.functionspace(problem.geometry.mesh, ("Lagrange", 2, shape) if shape else ("Lagrange", 2))
        return cls(fem.Function(space, name=name), fem.Expression(expr, space.element.interpolation_points))

    def update(self) -> fem.Function:
        self.function.interpolate(self.expression)
        return self.function


@dataclass
class TipDisplacement:
    """u_z of the aspirated tip (the top of the sphere on the axis)."""

    problem: AspirationProblem

    @cached_property
    def _dof(self) -> np.ndarray:
        sub = self.problem.W.sub(0).sub(1)
        collapsed, _ = sub.collapse()
        tip = self.problem.geometry.placement.tip
        dofs = fem.locate_dofs_geometrical(
            (sub, collapsed), lambda x: np.isclose(x[0], tip[0]) & np.isclose(x[1], tip[1], atol=1e-10)
        )[0]
        return dofs[dofs < self.problem.W.dofmap.index_map.size_local * self.problem.W.dofmap.index_map_bs]

    def __call__(self) -> float:
        local = self.problem.w.x.array[self._dof]
        comm = self.problem.geometry.mesh.comm
        found = comm.allreduce(local.size)
        if found != 1:
            raise RuntimeError(f"the aspirated tip is {found} dofs, expected exactly one")
        return comm.allreduce(float(local[0]) if local.size else 0.0)


class ContactState:
    """Contact on the candidate surface, sampled where the contact force is integrated.

    Penetration, contact pressure and seal angle are evaluated at the Gauss points of the
    contact facets (a coarse facet can touch the fillet between its nodes). The nodal
    `pressure_expression` is what the writer stores.
    """

    def __init__(self, problem: AspirationProblem):
        geometry = problem.geometry
        mesh = geometry.mesh
        x = problem.current_position
        contact = problem.contact
        nodal = problem.multiplier.function_space.element.interpolation_points
        self.pressure_expression = fem.Expression(contact.pressure(x), nodal)
        tdim = mesh.topology.dim
        mesh.topology.create_connectivity(tdim - 1, tdim)
        mesh.topology.create_connectivity(tdim, tdim - 1)
        facets = geometry.facet_tags.find(int(Tags.CONTACT_SURFACE))
        pairs = fem.compute_integration_domains(fem.IntegralType.exterior_facet, mesh.topology, facets)
        self._entities = np.asarray(pairs, dtype=np.int32).reshape(-1, 2)
        facet_cell = basix.cell.subentity_types(mesh.basix_cell())[tdim - 1][0]
        points, _ = basix.make_quadrature(facet_cell, SURFACE_QUADRATURE_DEGREE)
        sampled = ufl.as_vector([contact.pressure(x), contact.penetration(x), problem.seal.angle_of(x)])
        self._expression = fem.Expression(sampled, points)
        self._mesh = mesh
        self._values = np.zeros((0, 3))

    def update(self) -> None:
        """Sample the current state (call after every solve)."""
        if self._entities.size:
            self._values = self._expression.eval(self._mesh, self._entities).reshape(-1, 3)

    def max_penetration(self) -> float:
        return global_max(self._mesh.comm, self._values[:, 1])

    def arc(self) -> tuple[float, float, float] | None:
        """(first, centroid, last) seal angle of the points in contact, or None without contact."""
        comm = self._mesh.comm
        t, a = self._values[:, 0], self._values[:, 2]
        total = comm.allreduce(float(t.sum()))
        if total <= 0:
            return None
        touching = t > 0
        centroid = comm.allreduce(float((t * a).sum())) / total
        return global_min(comm, a[touching]), centroid, global_max(comm, a[touching])


class SurfaceAverage:
    """Lumped L2 projection onto the quadratic trace space of the contact surface:
    lambda_i = int t N_i R ds / int N_i R ds over the contact facets, zero elsewhere.

    Each nodal value is a weighted average of t over the node's facets, so it sees the pressure
    at the Gauss points (unlike interpolation at the nodes; that was measured to be worse). On the
    quadratic trace the weights are not all positive: a P2 vertex function is negative on part of
    its edges, so a curved pressure profile gives vertex values below it (t = x^2 on an edge gives
    -0.1 at the vertex where t = 0). docs/robustness.md has what a P1 multiplier, which is a
    positive average, changes.
    """

    def __init__(self, target: fem.Function, source, geometry):
        space = target.function_space
        R = radius(ufl.SpatialCoordinate(geometry.mesh))
        mu = ufl.TestFunction(space)
        weights = fem.assemble_vector(fem.form(mu * R * geometry.ds_contact))
        weights.scatter_reverse(dolfinx.la.InsertMode.add)
        weights.scatter_forward()
        self._inverse_weights = np.divide(1.0, weights.array, out=np.zeros_like(weights.array),
                                          where=weights.array > 0)
        self._moment = fem.form(source * mu * R * geometry.ds_contact)
        self._target = target

    def __call__(self) -> None:
        moment = fem.assemble_vector(self._moment)  # assembled before target is overwritten
        moment.scatter_reverse(dolfinx.la.InsertMode.add)
        moment.scatter_forward()
        self._target.x.array[:] = moment.array * self._inverse_weights


@dataclass
class FluidOutflow:
    """Outward fluid flux through the cell surface (nondimensional volume per second, 2 pi
    dropped), as the discrete mass balance sees it: exactly the rate at which the cell loses
    volume under backward Euler."""

    problem: AspirationProblem

    @cached_property
    def _form(self):
        return fem.form(self.problem.fluid_outflow * self.problem.geometry.ds_outer)

    def __call__(self) -> float:
        return self.problem.geometry.mesh.comm.allreduce(fem.assemble_scalar(self._form))


@dataclass
class VolumeChange:
    """Relative change of cell volume, int (J - 1) R dX / int R dX."""

    problem: AspirationProblem

    @cached_property
    def _forms(self):
        X = ufl.SpatialCoordinate(self.problem.geometry.mesh)
        R, dx = radius(X), self.problem.geometry.dx
        J = ufl.det(self.problem.deformation_gradient)
        return fem.form((J - 1) * R * dx), fem.form(R * dx)

    def __call__(self) -> float:
        comm = self.problem.geometry.mesh.comm
        change, volume = (comm.allreduce(fem.assemble_scalar(f)) for f in self._forms)
        return change / volume

    @cached_property
    def reference_volume(self) -> float:
        """int R dX over the half-disk (the undeformed volume / 2 pi, in Rp^3)."""
        return self.problem.geometry.mesh.comm.allreduce(fem.assemble_scalar(self._forms[1]))


@dataclass
class MaxStretch:
    """The largest principal stretch anywhere in the cell (nodal values)."""

    problem: AspirationProblem

    @cached_property
    def field(self) -> NodalField:
        F = self.problem.deformation_gradient
        C = F.T * F
        # in-plane 2x2 block eigenvalue in closed form, hoop stretch separately
        mean = (C[0, 0] + C[1, 1]) / 2
        radius_ = ufl.sqrt(((C[0, 0] - C[1, 1]) / 2) ** 2 + C[0, 1] ** 2)
        largest = ufl.max_value(mean + radius_, C[2, 2])
        return NodalField.of(ufl.sqrt(largest), self.problem, "max_stretch")

    def __call__(self) -> float:
        values = self.field.update().x.array
        owned = values[: self.field.function.function_space.dofmap.index_map.size_local]
        return global_max(self.problem.geometry.mesh.comm, owned)
