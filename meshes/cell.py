"""The cell: a half-disk in the r-z plane resting in the pipette mouth (docs/model.md §2).

All lengths are in units of the pipette inner radius Rp. The pipette wall (meshes.pipette)
occupies 1 <= r <= Ro, z >= 0, with its mouth edge rounded. The sphere of radius Rc is centred
on the axis and touches the rounded mouth edge.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from enum import IntEnum

import dolfinx_solver  # noqa: F401

import dolfinx
from mpi4py import MPI

from meshes._gmsh import Element, generate_and_convert, gmsh_model, grade_sizes, set_element_options
from meshes.pipette import PipetteWall


class Tags(IntEnum):
    """Facet markers of the cell mesh (its cells are marked CELL_MARKER, another dimension)."""

    AXIS = 1
    CONTACT_SURFACE = 2  # the part of the surface that can reach the pipette
    FREE_SURFACE = 3  # the rest: always bath-side, never in contact


CELL_MARKER = 1
LAST_CONTACT_ANGLE = math.radians(170.0)  # the contact-candidate surface ends here at the latest


@dataclass(frozen=True)
class CellPlacement:
    """Where the undeformed sphere sits relative to the pipette."""

    cell_radius: float
    centre_z: float  # sphere centre on the axis (below the mouth plane)
    touch_point: tuple[float, float]  # where the sphere touches the mouth edge

    @property
    def touch_polar_angle(self) -> float:
        """Polar angle of the touch point seen from the sphere centre, from +z (radians)."""
        r, z = self.touch_point
        return math.atan2(r, z - self.centre_z)

    @property
    def largest_band(self) -> float:
        """The arc length from the touch point to LAST_CONTACT_ANGLE: no band can be wider."""
        return self.cell_radius * (LAST_CONTACT_ANGLE - self.touch_polar_angle)

    @property
    def tip(self) -> tuple[float, float]:
        """The aspirated tip: the top of the sphere on the axis."""
        return (0.0, self.centre_z + self.cell_radius)


@functools.lru_cache(maxsize=64)  # the mesh check and each attempt of a run place the same cell
def place_cell(cell_radius: float, wall: PipetteWall) -> CellPlacement:
    """Centre the sphere on the axis so that it rests on the mouth edge of the wall."""
    centre_z, touch = wall.touch(cell_radius)
    return CellPlacement(cell_radius, centre_z, touch)


@dataclass(frozen=True)
class CellMesh:
    mesh: dolfinx.mesh.Mesh
    facet_tags: dolfinx.mesh.MeshTags
    placement: CellPlacement
    contact_arc_end: float  # polar angle where the contact-candidate surface ends (radians)


def cell_in_pipette(
    cell_radius: float,
    wall: PipetteWall,
    *,
    mouth_size: float = 0.07,
    bulk_size: float = 0.7,
    tongue_size: float | None = None,
    mouth_band: float = 1.0,
    contact_margin: float = 2.0,
    surface_size: float | None = None,
    surface_depth: float = 0.1,
    element: Element = "triangle",
    comm: MPI.Comm = MPI.COMM_WORLD,
) -> CellMesh:
    """Quadratic mesh of the half-disk r >= 0 of the sphere, graded toward the pipette mouth.

    mouth_size: element size along the surface from the touch point to mouth_band (arc length,
    in Rp) beyond it on the bath side: the material that slides over the lip as the cell is
    aspirated. tongue_size: near the tip (default 2x mouth); bulk_size: far away.
    contact_margin: arc length beyond the touch point still tagged as able to reach the
    pipette; everything from the tip to there is CONTACT_SURFACE.
    surface_size: a finer size on the surface of the mouth band, graded to mouth_size over
    surface_depth below it: the layer the lip squeezes and stretches as it slides over it.
    """
    place = place_cell(cell_radius, wall)
    tongue_size = 2.0 * mouth_size if tongue_size is None else tongue_size
    alpha_end = min(place.touch_polar_angle + contact_margin / cell_radius, LAST_CONTACT_ANGLE)
    alpha_band = min(place.touch_polar_angle + min(mouth_band, contact_margin) / cell_radius, alpha_end)
    with gmsh_model("cell", comm) as model:
        if model is not None:
            band, top = _build_cell_geometry(model, place, alpha_band, alpha_end)
            refined: list[tuple] = [(1, band, mouth_size), (0, top, tongue_size)]
            if surface_size is not None and surface_size < mouth_size:
                refined.append((1, band, surface_size, 0.0, (mouth_size - surface_size) / surface_depth))
            grade_sizes(model, refined, bulk_size)
            set_element_options(element)
        mesh, facet_tags = generate_and_convert(model, comm)
    return CellMesh(mesh, facet_tags, place, alpha_end)


def _build_cell_geometry(model, place: CellPlacement, alpha_band: float, alpha_end: float) -> tuple[int, int]:
    """Half-disk with the surface split at the touch point, at the end of the mouth band and
    at alpha_end; returns the gmsh tags of the mouth-band curve and of the tip point."""
    geo = model.geo
    rc, zc = place.cell_radius, place.centre_z

    def on_sphere(alpha):
        return geo.addPoint(rc * math.sin(alpha), zc + rc * math.cos(alpha), 0.0)

    centre = geo.addPoint(0.0, zc, 0.0)
    top = geo.addPoint(0.0, zc + rc, 0.0)
    bottom = geo.addPoint(0.0, zc - rc, 0.0)
    touch = geo.addPoint(*place.touch_point, 0.0)
    beyond_band = alpha_end - alpha_band > 1e-9  # else the band ends where the contact surface does
    band_end = on_sphere(alpha_band)
    split = on_sphere(alpha_end) if beyond_band else band_end
    band = geo.addCircleArc(touch, centre, band_end)
    contact_arcs = [geo.addCircleArc(top, centre, touch), band]
    if beyond_band:
        contact_arcs.append(geo.addCircleArc(band_end, centre, split))
    free_arc = geo.addCircleArc(split, centre, bottom)
    axis = geo.addLine(bottom, top)
    surface = geo.addPlaneSurface([geo.addCurveLoop([*contact_arcs, free_arc, axis])])
    geo.synchronize()
    model.addPhysicalGroup(2, [surface], CELL_MARKER, name="cell")
    model.addPhysicalGroup(1, [axis], Tags.AXIS, name="axis")
    model.addPhysicalGroup(1, contact_arcs, Tags.CONTACT_SURFACE, name="contact_surface")
    model.addPhysicalGroup(1, [free_arc], Tags.FREE_SURFACE, name="free_surface")
    return band, top
