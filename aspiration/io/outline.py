"""The pipette wall outline in micrometres, for viewing next to fields.xdmf.

The wall is meshes.pipette's PipetteWall (the profile forms.contact's gap describes), as
aspiration.model.wall builds it, scaled by Rp: in the r-z plane it occupies Rp <= r <= Ro =
Rp + wall, z >= 0, both edges of its end rounded. The cell is in z < 0 (its tip is aspirated
into z > 0).
The outline is cut off at a height of HEIGHT_OVER_RP Rp above the mouth.

pipette.csv: columns r_um,z_um, a closed polygon (the first point repeated at the end).
pipette.vtk: legacy ASCII VTK polydata, one closed polyline, points (r_um, z_um, 0): the same
coordinates as the mesh in fields.xdmf (r first, z second, um), so ParaView overlays them as is.
"""

from __future__ import annotations

import logging
from pathlib import Path

from aspiration.model.config import Pipette, Scene
from aspiration.model.wall import pipette_wall

log = logging.getLogger("aspiration")

HEIGHT_OVER_RP = 4.0
FILLET_SEGMENTS = 32  # points per rounding


def pipette_outline(pipette: Pipette, height_over_Rp: float = HEIGHT_OVER_RP) -> list[tuple[float, float]]:
    """The wall outline (r_um, z_um) of the pipette, cut off height_over_Rp Rp above the mouth: down
    the bore, around the mouth rounding, along the end face, around the outer rounding, up the
    outside (the closing edge across the top is implied)."""
    rp = pipette.inner_radius_um
    outline = pipette_wall(pipette).outline(height_over_Rp, FILLET_SEGMENTS)
    return [(float(r) * rp, float(z) * rp) for r, z in outline]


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
