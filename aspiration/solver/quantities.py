"""Exported quantities: one small class each, evaluated on the current state, MPI-safe.

Nodal fields live in the P2 (Q2) space of the quadratic geometry, so that they are also what
the XDMF writer stores. Reductions run over owned dofs only and are allreduced; an empty local
array contributes the neutral element.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import dolfinx_solver  # noqa: F401

import basix
import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from aspiration.model.geometry import SURFACE_QUADRATURE_DEGREE
from aspiration.model.problem import AspirationProblem
from forms.kinematics import radius

# contact from this close to the mouth band's end (Rp) is on the graded mesh beyond it: the 2-3
# mouth elements over which gmsh grades the size up (aspiration.mesh_check)
BAND_EDGE_OVER_RP = 0.25


def outgrew(contact_reach_over_Rp: float, band_over_Rp: float) -> bool:
    """The material on the glass came from within BAND_EDGE_OVER_RP of the fine band's end."""
    return contact_reach_over_Rp > band_over_Rp - BAND_EDGE_OVER_RP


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

    def owned_values(self) -> np.ndarray:
        """The refreshed nodal values this rank owns (ghosts left out, for global reductions)."""
        values = self.update().x.array
        return values[: self.function.function_space.dofmap.index_map.size_local]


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
        return self.of(self.problem.w.x.array)

    def of(self, values: np.ndarray) -> float:
        """The tip's entry of a vector of this rank's dofs, on every rank."""
        local = values[self._dof]
        comm = self.problem.geometry.mesh.comm
        found = comm.allreduce(local.size)
        if found != 1:
            raise RuntimeError(f"the aspirated tip is {found} dofs, expected exactly one")
        return comm.allreduce(float(local[0]) if local.size else 0.0)


class ContactState:
    """Contact on the candidate surface, sampled where the contact force is integrated.

    Penetration, contact pressure, seal angle and where the material came from are evaluated at
    the Gauss points of the contact facets (a coarse facet can touch the fillet between its
    nodes). The nodal `pressure_expression` is what the writer stores.
    """

    def __init__(self, problem: AspirationProblem):
        geometry = problem.geometry
        mesh = geometry.mesh
        x = problem.current_position
        contact = problem.contact
        nodal = fem.functionspace(mesh, ("Lagrange", 2)).element.interpolation_points
        self.pressure_expression = fem.Expression(contact.pressure(x), nodal)
        self._entities = geometry.contact_facets
        tdim = mesh.topology.dim
        facet_cell = basix.cell.subentity_types(mesh.basix_cell())[tdim - 1][0]
        points, _ = basix.make_quadrature(facet_cell, SURFACE_QUADRATURE_DEGREE)
        sampled = ufl.as_vector(
            [contact.pressure(x), contact.penetration(x), problem.seal.angle_of(x), _arc_from_touch(geometry)]
        )
        self._expression = fem.Expression(sampled, points)
        self._mesh = mesh
        self._values = np.zeros((0, 4))

    def update(self) -> None:
        """Sample the current state (call after every solve)."""
        if self._entities.size:
            self._values = self._expression.eval(self._mesh, self._entities).reshape(-1, 4)

    def max_penetration(self) -> float:
        return global_max(self._mesh.comm, self._values[:, 1])

    def touches(self) -> bool:
        """Whether any point is pressed on the glass (collective)."""
        return self._mesh.comm.allreduce(bool(np.any(self._values[:, 0] > 0)), op=MPI.LOR)

    def arc(self, threshold: float = 0.0) -> tuple[float, float, float] | None:
        """(first, centroid, last) seal angle of the points pressed harder than threshold, the
        centroid weighted by the contact pressure; None if there are none."""
        comm = self._mesh.comm
        t, a = self._values[:, 0], self._values[:, 2]
        pressed = t > threshold
        total = comm.allreduce(float(t[pressed].sum()))
        if total <= 0:
            return None
        centroid = comm.allreduce(float((t[pressed] * a[pressed]).sum())) / total
        return global_min(comm, a[pressed]), centroid, global_max(comm, a[pressed])

    def reach(self) -> float:
        """How far from the touch point (reference arc length along the surface, bath side
        positive, in Rp) the material pressed on the glass came from: the mesh must be fine
        there (aspiration.mesh_check). 0 without contact."""
        pressed = self._values[:, 0] > 0
        return max(global_max(self._mesh.comm, self._values[pressed, 3]), 0.0)


def _arc_from_touch(geometry) -> ufl.core.expr.Expr:
    """Reference arc length on the sphere from the point that first touched the lip (the sizes
    enter as Constants, so that another cell reuses the compiled expression)."""
    place, mesh = geometry.placement, geometry.mesh
    radius, centre, touch = (
        fem.Constant(mesh, v) for v in (place.cell_radius, place.centre_z, place.touch_polar_angle)
    )
    X = ufl.SpatialCoordinate(mesh)
    return radius * (ufl.atan2(X[0], X[1] - centre) - touch)


class SurfaceFolds:
    """Whether the deformed contact surface crosses itself: a fold, where the lip tucks the surface
    layer under itself (a crease). The model has no self-contact, so such a state has the cell
    passing through itself and is not an answer. The surface is followed through its facets'
    ends and midpoints, in the order of their reference polar angle on the sphere."""

    def __init__(self, problem: AspirationProblem):
        geometry = problem.geometry
        mesh = geometry.mesh
        self._entities = geometry.contact_facets
        X, x = ufl.SpatialCoordinate(mesh), problem.current_position
        # the centre as a Constant: a literal would make each cell size its own compiled form
        centre_z = fem.Constant(mesh, geometry.placement.centre_z)
        polar = ufl.atan2(X[0], X[1] - centre_z)
        self._expression = fem.Expression(ufl.as_vector([polar, x[0], x[1]]), np.array([[0.0], [0.5], [1.0]]))
        self._mesh = mesh

    def __call__(self) -> bool:
        local = (
            self._expression.eval(self._mesh, self._entities).reshape(-1, 3)
            if self._entities.size
            else np.zeros((0, 3))
        )
        gathered = np.vstack(self._mesh.comm.allgather(local))
        _, first = np.unique(np.round(gathered[:, 0], 12), return_index=True)  # shared ends once
        points = gathered[first][np.argsort(gathered[first, 0]), 1:]
        return polyline_crosses_itself(points)


def polyline_crosses_itself(points: np.ndarray) -> bool:
    """True if two non-adjacent segments of the polyline through `points` (N, 2) intersect."""
    a, b = points[:-1], points[1:]
    d = b - a

    def cross(u, v):
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

    # segment i against segment j: both straddle each other's line
    ab_c = cross(d[:, None, :], a[None, :, :] - a[:, None, :])
    ab_d = cross(d[:, None, :], b[None, :, :] - a[:, None, :])
    cd_a = cross(d[None, :, :], a[:, None, :] - a[None, :, :])
    cd_b = cross(d[None, :, :], b[:, None, :] - a[None, :, :])
    crossing = (ab_c * ab_d < 0) & (cd_a * cd_b < 0)
    apart = np.abs(np.subtract.outer(np.arange(len(d)), np.arange(len(d)))) > 1
    return bool(np.any(crossing & apart))


@dataclass
class FluidOutflow:
    """Outward fluid flux through the cell surface (nondimensional volume per second, 2 pi
    dropped), as the discrete mass balance sees it: exactly the rate at which the cell loses
    volume under backward Euler."""

    problem: AspirationProblem

    def __post_init__(self):  # built (and compiled) with the problem, as every quantity's form is
        self._form = fem.form(self.problem.fluid_outflow * self.problem.geometry.ds_outer)

    def __call__(self) -> float:
        return self.problem.geometry.mesh.comm.allreduce(fem.assemble_scalar(self._form))


@dataclass
class VolumeChange:
    """Relative change of cell volume, int (J - 1) R dX / int R dX."""

    problem: AspirationProblem

    def __post_init__(self):
        X = ufl.SpatialCoordinate(self.problem.geometry.mesh)
        R, dx = radius(X), self.problem.geometry.dx
        J = ufl.det(self.problem.deformation_gradient)
        self._forms = fem.form((J - 1) * R * dx), fem.form(R * dx)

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

    def __post_init__(self):
        F = self.problem.deformation_gradient
        C = F.T * F
        # in-plane 2x2 block eigenvalue in closed form, hoop stretch separately
        mean = (C[0, 0] + C[1, 1]) / 2
        radius_ = ufl.sqrt(((C[0, 0] - C[1, 1]) / 2) ** 2 + C[0, 1] ** 2)
        largest = ufl.max_value(mean + radius_, C[2, 2])
        self.field = NodalField.of(ufl.sqrt(largest), self.problem, "max_stretch")

    def __call__(self) -> float:
        return global_max(self.problem.geometry.mesh.comm, self.field.owned_values())


@dataclass
class SmallestVolumeRatio:
    """The smallest J = det F anywhere in the cell (nodal values): how hard the lip squeezes."""

    problem: AspirationProblem

    def __post_init__(self):
        self.field = NodalField.of(ufl.det(self.problem.deformation_gradient), self.problem, "volume_ratio")

    def __call__(self) -> float:
        return global_min(self.problem.geometry.mesh.comm, self.field.owned_values())
