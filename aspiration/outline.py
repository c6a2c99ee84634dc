"""The pipette wall outline in micrometres, for viewing next to fields.xdmf.

The wall is the profile of forms/contact.py's PipetteProfile scaled by Rp: in the r-z plane it
occupies Rp <= r <= Ro = Rp + wall, z >= 0, with the inner mouth edge rounded by a fillet of
radius rf centred at (Rp + rf, rf). The cell is in z < 0 (its tip is aspirated into z > 0).
The outline is cut off at a height of HEIGHT_OVER_RP Rp above the mouth.

pipette.csv: columns r_um,z_um, a closed polygon (the first point repeated at the end).
pipette.vtk: legacy ASCII VTK polydata, one closed polyline, points (r_um, z_um, 0): the same
coordinates as the mesh in fields.xdmf (r first, z second, um), so ParaView overlays them as is.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

from aspiration.config import Scene

log = logging.getLogger("aspiration")

HEIGHT_OVER_RP = 4.0
FILLET_SEGMENTS = 32


def pipette_outline(scene: Scene) -> list[tuple[float, float]]:
    """The wall outline (r_um, z_um) in order: down the bore from the top, around the fillet,
    out along the end face, up the outer wall; the closing edge across the top is implied."""
    rp = scene.pipette.inner_radius_um
    rf = scene.pipette.corner_um
    ro = rp + scene.pipette.wall_um
    height = HEIGHT_OVER_RP * rp
    cr, cz = rp + rf, rf
    points = [(rp, height)]
    # the fillet from (Rp, rf) (angle pi, tangent to the bore) to (Rp + rf, 0) (angle 3pi/2,
    # tangent to the end face)
    for k in range(FILLET_SEGMENTS + 1):
        angle = math.pi + 0.5 * math.pi * k / FILLET_SEGMENTS
        points.append((cr + rf * math.cos(angle), cz + rf * math.sin(angle)))
    points[1] = (rp, rf)  # exact end points (cos/sin round-off)
    points[-1] = (cr, 0.0)
    points += [(ro, 0.0), (ro, height)]
    return points


def write_pipette_outline(out_dir: Path, scene: Scene, comm) -> None:
    """Write pipette.csv and pipette.vtk into out_dir (rank 0 only)."""
    if comm.rank != 0:
        return
    out_dir = Path(out_dir)
    points = pipette_outline(scene)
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
