"""Where a failed Newton solve's residual is largest: the equation and the node, for its trace (-v).

A trace of residual norms says that a solve failed; the largest entry of the last residual says
where: on the lip, at the tip, in the pressure equation of a crushed layer. The residual's
entries are the mixed unknown's dofs; each sub-space (displacement, pressure) is collapsed once
to find its nodes' reference positions (lengths in Rp).
"""

from __future__ import annotations

import math

import numpy as np
from dolfinx import fem

from meshes import CellPlacement

# the equations of the u-p mixed space (aspiration.model.problem.taylor_hood_space), per sub-space and component
TAYLOR_HOOD_EQUATIONS = (("radial momentum", "axial momentum"), ("pressure",))


class ResidualLocation:
    """Call with the residual's owned entries (collective): one line naming the largest entry's
    equation and its node's reference position (r, z)."""

    def __init__(
        self,
        W: fem.FunctionSpace,
        placement: CellPlacement | None = None,
        equations: tuple[tuple[str, ...], ...] = TAYLOR_HOOD_EQUATIONS,
    ):
        self.comm = W.mesh.comm
        self.placement = placement
        owned = W.dofmap.index_map.size_local * W.dofmap.index_map_bs
        self._rows: list[tuple[str, np.ndarray, np.ndarray]] = []  # (equation, mixed dofs, node positions)
        for sub, names in enumerate(equations):
            V, to_mixed = W.sub(sub).collapse()
            dofs = np.asarray(to_mixed).reshape(-1, len(names))
            positions = V.tabulate_dof_coordinates()[:, :2]
            for component, name in enumerate(names):
                mine = dofs[:, component] < owned
                self._rows.append((name, dofs[mine, component], positions[mine]))

    def __call__(self, residual: np.ndarray) -> str:
        size = np.nan_to_num(np.abs(residual), nan=np.inf)  # a non-finite entry is the place to look
        best: tuple[float, str, tuple[float, float]] = (-1.0, "", (0.0, 0.0))
        for name, dofs, positions in self._rows:
            if len(dofs):
                k = int(np.argmax(size[dofs]))
                if size[dofs[k]] > best[0]:
                    best = (float(size[dofs[k]]), name, (float(positions[k, 0]), float(positions[k, 1])))
        value, name, (r, z) = max(self.comm.allgather(best), key=lambda entry: entry[0])
        line = f"largest residual {value:.2e} in the {name} equation at reference (r, z) = ({r:.3f}, {z:.3f}) Rp"
        return line + ("" if self.placement is None else f", {self._on_the_cell(r, z)}")

    def _on_the_cell(self, r: float, z: float) -> str:
        """Depth below the reference sphere's surface and arc from the touch point (negative: toward the tip)."""
        place = self.placement
        depth = place.cell_radius - math.hypot(r, z - place.centre_z)
        arc = place.cell_radius * (math.atan2(r, z - place.centre_z) - place.touch_polar_angle)
        return f"{depth:.3f} Rp below the surface, {arc:+.3f} Rp of arc from the touch point"
