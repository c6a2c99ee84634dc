"""The scene's pipette wall and cell in units of Rp, without dolfinx: the mesh, the mesh check,
the pipette outline and the plots all take them from here."""

from __future__ import annotations

from typing import TYPE_CHECKING

from meshes import CellPlacement, PipetteWall, place_cell

if TYPE_CHECKING:
    from aspiration.model.config import Pipette, Scene


def pipette_wall(pipette: Pipette) -> PipetteWall:
    """The pipette's wall in units of Rp."""
    rp = pipette.inner_radius_um
    return PipetteWall(
        1.0 + pipette.wall_um / rp, pipette.corner_um / rp, pipette.outer_corner_um / rp, pipette.fillet_exponent
    )


def cell_radius(scene: Scene) -> float:
    """The cell's radius in units of Rp."""
    return scene.cell.diameter_um / 2 / scene.pipette.inner_radius_um


def cell_placement(scene: Scene) -> CellPlacement:
    """Where the scene's undeformed cell rests on its pipette, without meshing it."""
    return place_cell(cell_radius(scene), pipette_wall(scene.pipette))
