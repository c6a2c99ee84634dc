"""The pipette wall outline in micrometres, for viewing next to fields.xdmf.

The wall is the profile of forms/contact.py's PipetteProfile scaled by Rp: in the r-z plane it
occupies Rp <= r <= Ro = Rp + wall, z >= 0, with the inner mouth edge rounded by a fillet of
radius rf centred at (Rp + rf, rf), and the outer edge by an outer fillet of radius ro centred at
(Ro - ro, ro) when pipette.outer_corner_radius_um is set (else sharp). The cell is in z < 0
(its tip is aspirated into z > 0).
The outline is cut off at a height of HEIGHT_OVER_RP Rp above the mouth.

pipette.csv: columns r_um,z_um, a closed polygon (the first point repeated at the end).
pipette.vtk: legacy ASCII VTK polydata, one closed polyline, points (r_um, z_um, 0): the same
coordinates as the mesh in fields.xdmf (r first, z second, um), so ParaView overlays them as is.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

from aspiration.config import Pipette, Scene

log = logging.getLogger("aspiration")

HEIGHT_OVER_RP = 4.0
FILLET_SEGMENTS = 32


def pipette_outline(pipette: Pipette, height_over_Rp: float = HEIGHT_OVER_RP) -> list[tuple[float, float]]:
    """The wall outline (r_um, z_um) of the pipette, cut off height_over_Rp Rp above the mouth."""
    p = pipette
    return wall_outline(p.inner_radius_um, p.wall_um, p.corner_um, p.outer_corner_radius_um,
                        height_over_Rp * p.inner_radius_um)


def wall_outline(rp: float, wall: float, rf: float, outer_rf: float | None, height: float) -> list[tuple[float, float]]:
    """The wall outline in order: down the bore from the top, around the mouth fillet, out along
    the end face, around the outer fillet (or the sharp outer corner when outer_rf is None), up
    the outer wall; the closing edge across the top is implied. Any length unit."""
    ro = rp + wall
    # the mouth fillet from (Rp, rf) (angle pi, tangent to the bore) to (Rp + rf, 0) (3 pi/2)
    points = [(rp, height), *_arc((rp + rf, rf), rf, math.pi, (rp, rf), (rp + rf, 0.0))]
    if outer_rf is None:
        points.append((ro, 0.0))
    else:  # from (Ro - ro, 0) (3 pi/2, tangent to the end face) to (Ro, ro) (2 pi, tangent to the outside)
        arc = _arc((ro - outer_rf, outer_rf), outer_rf, 1.5 * math.pi, (ro - outer_rf, 0.0), (ro, outer_rf))
        points += arc[1:] if arc[0] == points[-1] else arc  # rf + ro = wall: the fillets meet, no flat face
    return [*points, (ro, height)]


def _arc(centre, radius, start_angle, first, last) -> list[tuple[float, float]]:
    """A quarter circle counter-clockwise from start_angle, with its end points given exactly
    (cos/sin round-off would put them off the straight edges they join)."""
    angles = [start_angle + 0.5 * math.pi * k / FILLET_SEGMENTS for k in range(1, FILLET_SEGMENTS)]
    return [first, *((centre[0] + radius * math.cos(a), centre[1] + radius * math.sin(a)) for a in angles), last]


def write_pipette_outline(out_dir: Path, scene: Scene, comm) -> None:
    """Write pipette.csv and pipette.vtk into out_dir (rank 0 only)."""
    if comm.rank != 0:
        return
    out_dir = Path(out_dir)
    points = pipette_outline(scene.pipette)
    closed = [*points, points[0]]
    lines = ["r_um,z_um", *(f"{r!r},{z!r}" for r, z in closed)]
    (out_dir / "pipette.csv").write_text("\n".join(lines) + "\n")
    n = len(points)
    vtk = [
        "# vtk DataFile Version 3.0",
        f"pipette wall outline (r_um, z_um, 0), Rp = {scene.pipette.inner_radius_um:g} um",
        "ASCII",
        "DATASET POLYDATA",
        f"POINTS {n} double",
        *(f"{r!r} {z!r} 0" for r, z in points),
        f"LINES 1 {n + 2}",
        " ".join(map(str, [n + 1, *range(n), 0])),
    ]
    (out_dir / "pipette.vtk").write_text("\n".join(vtk) + "\n")
    log.debug("wrote the pipette outline (%d points) to %s", n, out_dir)
