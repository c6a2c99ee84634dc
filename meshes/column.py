"""A cylindrical column r <= a, 0 <= z <= h in the r-z plane (the confined-compression check)."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import dolfinx_solver  # noqa: F401

import dolfinx
from mpi4py import MPI

from meshes._gmsh import Element, generate_and_convert, gmsh_model, set_element_options


class ColumnTags(IntEnum):
    AXIS = 1
    SIDE = 2
    BOTTOM = 3
    TOP = 4


COLUMN_CELLS = 1


@dataclass(frozen=True)
class ColumnMesh:
    mesh: dolfinx.mesh.Mesh
    facet_tags: dolfinx.mesh.MeshTags
    radius: float
    height: float


def column(
    radius: float,
    height: float,
    *,
    layers: int,
    progression: float = 1.0,
    element: Element = "quadrilateral",
    comm: MPI.Comm = MPI.COMM_WORLD,
) -> ColumnMesh:
    """Structured quadratic mesh with `layers` elements in z, graded toward the top by
    `progression` (> 1 refines at z = h), and one element across the radius."""
    with gmsh_model("column", comm) as model:
        if model is not None:
            geo = model.geo
            p = [geo.addPoint(x, z, 0) for x, z in ((0, 0), (radius, 0), (radius, height), (0, height))]
            bottom, side = geo.addLine(p[0], p[1]), geo.addLine(p[1], p[2])
            top, axis = geo.addLine(p[2], p[3]), geo.addLine(p[3], p[0])
            surface = geo.addPlaneSurface([geo.addCurveLoop([bottom, side, top, axis])])
            geo.mesh.setTransfiniteCurve(bottom, 2)
            geo.mesh.setTransfiniteCurve(top, 2)
            geo.mesh.setTransfiniteCurve(side, layers + 1, "Progression", 1 / progression)
            geo.mesh.setTransfiniteCurve(axis, layers + 1, "Progression", progression)
            geo.mesh.setTransfiniteSurface(surface)
            if element == "quadrilateral":
                geo.mesh.setRecombine(2, surface)
            geo.synchronize()
            model.addPhysicalGroup(2, [surface], COLUMN_CELLS)
            for curve, tag in (
                (axis, ColumnTags.AXIS),
                (side, ColumnTags.SIDE),
                (bottom, ColumnTags.BOTTOM),
                (top, ColumnTags.TOP),
            ):
                model.addPhysicalGroup(1, [curve], tag)
            set_element_options(element, size_from_points=True)
        mesh, facet_tags = generate_and_convert(model, comm)
    return ColumnMesh(mesh, facet_tags, radius, height)
