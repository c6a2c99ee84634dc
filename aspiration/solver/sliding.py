"""The sliding correction: Newton's straight steps put back on the curved lip.

A Newton step moves a node that is pressed on the glass along the linearised gap, i.e. along
the tangent of the wall. On a rounding of radius rf a tangential move d lifts it off by about
d^2 / (2 rf), and the penalty eps = penalty_factor G / h turns that into a residual
eps d^2 / (2 rf), far above the contact pressure (docs/design.md measures 2.5e-3 Rp of lift
against 5e-4 Rp of penetration on a 30 Pa step): the step is damped to a fraction and the
contact front advances little per iteration. After each trial step, every node of the contact
surface that was pressed and is predicted to stay pressed is moved along the wall normal back
to its linearised gap. The correction is O(|du|^2), so Newton keeps its quadratic rate; it
changes the iterates, not the equations, so the converged state is the same.
"""

from __future__ import annotations

import dolfinx_solver  # noqa: F401

import numpy as np
import ufl
from dolfinx import fem

from aspiration.model.problem import AspirationProblem
from meshes import Tags


class SlidingCorrection:
    """Nodal gap and wall normal on the contact surface, and the correction of a trial step."""

    def __init__(self, problem: AspirationProblem):
        self.w = problem.w
        mesh = problem.geometry.mesh
        V, to_mixed = problem.W.sub(0).collapse()
        gap, normal = problem.contact.profile.gap_and_normal(problem.current_position)
        # Lagrange interpolation points are the dofs, in the cell's dof order
        self._expression = fem.Expression(ufl.as_vector([gap, normal[0], normal[1]]), V.element.interpolation_points)
        fdim = mesh.topology.dim - 1
        facets = problem.geometry.facet_tags.find(int(Tags.CONTACT_SURFACE))
        mesh.topology.create_connectivity(fdim, fdim + 1)
        cells = np.unique(np.concatenate([mesh.topology.connectivity(fdim, fdim + 1).links(f) for f in facets]))
        self._cells = cells.astype(np.int32)
        nodes = fem.locate_dofs_topological(V, fdim, facets)
        # where each surface node is first found among the cells' dofs: (cell index, local dof)
        cell_dofs = np.array([V.dofmap.cell_dofs(c) for c in self._cells])
        flat = {node: k for k, node in reversed(list(enumerate(cell_dofs.ravel())))}
        self._where = np.array([flat[n] for n in nodes], dtype=np.int64)
        to_mixed = np.asarray(to_mixed).reshape(-1, 2)
        self._dofs = to_mixed[nodes]  # (node, component) -> dof of the mixed unknown
        self._owned = self._dofs < self.w.x.index_map.size_local * self.w.x.block_size
        self.gap0 = self.normal0 = self.u0 = np.zeros(0)

    def _sample(self) -> tuple[np.ndarray, np.ndarray]:
        if not self._cells.size:
            return np.zeros(0), np.zeros((0, 2))
        values = self._expression.eval(self.w.function_space.mesh, self._cells).reshape(-1, 3)[self._where]
        return values[:, 0], values[:, 1:]

    def begin(self) -> None:
        """Record the iterate a step starts from."""
        self.gap0, self.normal0 = self._sample()
        self.u0 = self.w.x.array[self._dofs]

    def apply(self) -> int:
        """Put the pressed nodes of the trial iterate back at their linearised gap; how many moved."""
        array = self.w.x.array
        linearised = self.gap0 + np.sum(self.normal0 * (array[self._dofs] - self.u0), axis=1)
        pressed = (self.gap0 < 0) & (linearised < 0)
        gap, normal = self._sample()
        shift = (linearised - gap)[:, None] * normal
        moved = pressed[:, None] & self._owned
        array[self._dofs[moved]] += shift[moved]
        self.w.x.scatter_forward()  # collective: every rank calls it, pressed nodes or not
        return int(pressed.sum())
