"""A thick spherical shell A <= rho <= B, quarter annulus in the r-z plane (spec §6 check), and
the solid sphere rho <= B, a quarter disc (the cortical-tension check)."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from mpi4py import MPI

import dolfinx_solver  # noqa: F401
import dolfinx

from meshes._gmsh import Element, generate_and_convert, gmsh_model, set_element_options


class ShellTags(IntEnum):
    """Facet markers; the shell's cells are marked SHELL_CELLS (another dimension)."""

    INNER = 1
    OUTER = 2
    AXIS = 3  # r = 0: u_r = 0
    EQUATOR = 4  # z = 0: u_z = 0 by mirror symmetry


SHELL_CELLS = 1


@dataclass(frozen=True)
class ShellMesh:
    mesh: dolfinx.mesh.Mesh
    facet_tags: dolfinx.mesh.MeshTags
    inner_radius: float
    outer_radius: float


def thick_shell(
    inner_radius: float,
    outer_radius: float,
    *,
    size: float,
    element: Element = "quadrilateral",
    comm: MPI.Comm = MPI.COMM_WORLD,
) -> ShellMesh:
    """Quadratic mesh of the quarter annulus r, z >= 0 between the two radii."""
    a, b = inner_radius, outer_radius
    with gmsh_model("shell", comm) as model:
        if model is not None:
            geo = model.geo
            o = geo.addPoint(0, 0, 0)
            pts = [geo.addPoint(x, z, 0, size) for x, z in ((a, 0), (b, 0), (0, b), (0, a))]
            equator = geo.addLine(pts[0], pts[1])
            outer = geo.addCircleArc(pts[1], o, pts[2])
            axis = geo.addLine(pts[2], pts[3])
            inner = geo.addCircleArc(pts[3], o, pts[0])
            surface = geo.addPlaneSurface([geo.addCurveLoop([equator, outer, axis, inner])])
            geo.synchronize()
            model.addPhysicalGroup(2, [surface], SHELL_CELLS)
            for curve, tag in ((inner, ShellTags.INNER), (outer, ShellTags.OUTER),
                               (axis, ShellTags.AXIS), (equator, ShellTags.EQUATOR)):
                model.addPhysicalGroup(1, [curve], tag)
            set_element_options(element, size_from_points=True)
        data = generate_and_convert(model, comm)
    return ShellMesh(data.mesh, data.facet_tags, a, b)


def solid_sphere(
    radius: float,
    *,
    size: float,
    element: Element = "quadrilateral",
    comm: MPI.Comm = MPI.COMM_WORLD,
) -> ShellMesh:
    """Quadratic mesh of the quarter disc r, z >= 0 of the given radius (no INNER facets)."""
    b = radius
    with gmsh_model("sphere", comm) as model:
        if model is not None:
            geo = model.geo
            o = geo.addPoint(0, 0, 0, size)
            pts = [geo.addPoint(x, z, 0, size) for x, z in ((b, 0), (0, b))]
            equator = geo.addLine(o, pts[0])
            outer = geo.addCircleArc(pts[0], o, pts[1])
            axis = geo.addLine(pts[1], o)
            surface = geo.addPlaneSurface([geo.addCurveLoop([equator, outer, axis])])
            geo.synchronize()
            model.addPhysicalGroup(2, [surface], SHELL_CELLS)
            for curve, tag in ((outer, ShellTags.OUTER), (axis, ShellTags.AXIS), (equator, ShellTags.EQUATOR)):
                model.addPhysicalGroup(1, [curve], tag)
            set_element_options(element, size_from_points=True)
        data = generate_and_convert(model, comm)
    return ShellMesh(data.mesh, data.facet_tags, 0.0, b)
