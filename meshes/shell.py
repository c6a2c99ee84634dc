"""A thick spherical shell A <= rho <= B, quarter annulus in the r-z plane (the docs/model.md §6 check); with
A = 0 the solid sphere, a quarter disc (the cortical-tension check)."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import dolfinx_solver  # noqa: F401

import dolfinx
from mpi4py import MPI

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
    """Quadratic mesh of the quarter annulus r, z >= 0 between the two radii; inner radius 0
    gives the quarter disc (the solid sphere), with no INNER facets."""
    a, b = inner_radius, outer_radius
    with gmsh_model("shell", comm) as model:
        if model is not None:
            geo = model.geo
            o = geo.addPoint(0, 0, 0, size if a == 0 else 0.0)  # the disc's corner, else only the arcs' centre
            if a > 0:
                inner_end, outer_start, outer_end, inner_start = (
                    geo.addPoint(x, z, 0, size) for x, z in ((a, 0), (b, 0), (0, b), (0, a))
                )
            else:
                outer_start, outer_end = (geo.addPoint(x, z, 0, size) for x, z in ((b, 0), (0, b)))
                inner_start = inner_end = o
            equator = geo.addLine(inner_end, outer_start)
            outer = geo.addCircleArc(outer_start, o, outer_end)
            axis = geo.addLine(outer_end, inner_start)
            tagged = [(outer, ShellTags.OUTER), (axis, ShellTags.AXIS), (equator, ShellTags.EQUATOR)]
            loop = [equator, outer, axis]
            if a > 0:
                inner = geo.addCircleArc(inner_start, o, inner_end)
                loop.append(inner)
                tagged.insert(0, (inner, ShellTags.INNER))
            surface = geo.addPlaneSurface([geo.addCurveLoop(loop)])
            geo.synchronize()
            model.addPhysicalGroup(2, [surface], SHELL_CELLS)
            for curve, tag in tagged:
                model.addPhysicalGroup(1, [curve], tag)
            set_element_options(element, size_from_points=True)
        mesh, facet_tags = generate_and_convert(model, comm)
    return ShellMesh(mesh, facet_tags, a, b)
