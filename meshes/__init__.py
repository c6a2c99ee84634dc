"""gmsh geometry for the aspiration problem, in units of the pipette inner radius Rp.

This package knows nothing of forms or configs: it turns numbers into tagged dolfinx meshes.
"""

from meshes.cell import CellMesh, CellPlacement, Tags, cell_in_pipette, place_cell
from meshes.column import ColumnMesh, ColumnTags, column
from meshes.pipette import PipetteWall, RoundedEdge, superellipse_size
from meshes.shell import ShellMesh, ShellTags, thick_shell

__all__ = [
    "CellMesh",
    "ColumnMesh",
    "ColumnTags",
    "CellPlacement",
    "ShellMesh",
    "ShellTags",
    "Tags",
    "cell_in_pipette",
    "column",
    "place_cell",
    "PipetteWall",
    "RoundedEdge",
    "superellipse_size",
    "thick_shell",
]
