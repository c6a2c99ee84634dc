"""Exported quantities: one small class each, evaluated on the current state, MPI-safe.

Nodal fields live in the P2 (Q2) space of the quadratic geometry, so that they are also what
the XDMF writer stores. Reductions run over owned dofs only and are allreduced; an empty local
array contributes the neutral element.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import ufl
from mpi4py import MPI

import dolfinx_solver  # noqa: F401
from dolfinx import fem

from aspiration.problem import AspirationProblem
from forms.kinematics import radius
from meshes import Tags


def _owned(space: fem.FunctionSpace, dofs: np.ndarray) -> np.ndarray:
    return dofs[dofs < space.dofmap.index_map.size_local]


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


class SurfaceNodes:
    """Owned dofs of the contact-candidate surface in the scalar quadratic space."""

    def __init__(self, problem: AspirationProblem, space: fem.FunctionSpace):
        facets = problem.geometry.facet_tags.find(int(Tags.CONTACT_SURFACE))
        dim = problem.geometry.mesh.topology.dim - 1
        self.dofs = _owned(space, fem.locate_dofs_topological(space, dim, facets))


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


@dataclass
class ContactState:
    """Contact pressure, penetration and the contact arc on the candidate surface."""

    problem: AspirationProblem
    pressure: NodalField = field(init=False)
    penetration: NodalField = field(init=False)
    angle: NodalField = field(init=False)

    def __post_init__(self):
        x = self.problem.current_position
        self.pressure = NodalField.of(self.problem.contact.pressure(x), self.problem, "contact_pressure")
        self.penetration = NodalField.of(self.problem.contact.penetration(x), self.problem, "penetration")
        self.angle = NodalField.of(self.problem.seal.angle_of(x), self.problem, "seal_angle")
        self._nodes = SurfaceNodes(self.problem, self.pressure.function.function_space).dofs
        self._comm = self.problem.geometry.mesh.comm

    def update(self) -> None:
        for f in (self.pressure, self.penetration, self.angle):
            f.update()

    def max_penetration(self) -> float:
        return global_max(self._comm, self.penetration.function.x.array[self._nodes])

    def arc(self) -> tuple[float, float, float] | None:
        """(first, centroid, last) seal-angle of the nodes in contact, or None without contact."""
        t = self.pressure.function.x.array[self._nodes]
        a = self.angle.function.x.array[self._nodes]
        touching = t > 0
        total = self._comm.allreduce(float(t.sum()))
        if total <= 0:
            return None
        centroid = self._comm.allreduce(float((t * a).sum())) / total
        return global_min(self._comm, a[touching]), centroid, global_max(self._comm, a[touching])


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
