"""The sliding correction: Newton's straight steps put back on the curved lip, and kept out of it.

A Newton step moves a node that is pressed on the glass along the linearised gap, i.e. along
the tangent of the wall. On a rounding of radius rf a tangential move d lifts it off by about
d^2 / (2 rf), and the penalty eps = penalty_factor G / h turns that into a residual
eps d^2 / (2 rf), far above the contact pressure (docs/design.md measures 2.5e-3 Rp of lift
against 5e-4 Rp of penetration on a 30 Pa step): the step is damped to a fraction and the
contact front advances little per iteration. After each trial step, every node of the contact
surface that was pressed and is predicted to stay pressed is moved along the wall normal back
to its linearised gap. The correction is O(|du|^2), so Newton keeps its quadratic rate.

A node the step brings into contact is the opposite case: the linearised step does not see the
glass there and drives it in as deep as the free surface would go, where the penalty answers
with a residual jump of the same kind. Such a node is put back at the depth of the deepest
pressed node (at least the contact law's onset depth, band / eps), to be pressed by the next
iteration's tangent. Both change the iterates, not the equations: the converged state is the
same (tests/test_sliding.py).
"""

from __future__ import annotations

import dolfinx_solver  # noqa: F401

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from aspiration.model.problem import AspirationProblem
from meshes import Tags


class SlidingCorrection:
    """Nodal gap and wall normal on the contact surface, and the correction of a trial step."""

    def __init__(self, problem: AspirationProblem):
        self.w = problem.w
        mesh = problem.geometry.mesh
        V, to_mixed = problem.W.sub(0).collapse()
        contact = problem.contact
        x = problem.current_position
        gap = contact.profile.gap(x)
        # grad_x g by the chain rule: an Expression's JIT signature, unlike a form's, keeps a
        # ufl.variable's process-wide label count, so every build would compile anew
        normal = ufl.inv(ufl.grad(x)).T * ufl.grad(gap)
        onset = contact.smoothing / contact.penalty  # the penetration where the penalty is fully stiff
        sampled = ufl.as_vector([gap, normal[0], normal[1], onset])
        # Lagrange interpolation points are the dofs, in the cell's dof order
        self._expression = fem.Expression(sampled, V.element.interpolation_points)
        # every local contact facet, ghosts included (Geometry.contact_facets has the owned ones
        # only), so that each node this rank owns is found in a cell it has
        fdim = mesh.topology.dim - 1
        facets = problem.geometry.facet_tags.find(int(Tags.CONTACT_SURFACE))
        mesh.topology.create_connectivity(fdim, fdim + 1)
        facet_cells = mesh.topology.connectivity(fdim, fdim + 1)
        cells = [facet_cells.links(f) for f in facets]
        self._cells = np.unique(np.concatenate(cells)).astype(np.int32) if cells else np.zeros(0, np.int32)
        nodes = fem.locate_dofs_topological(V, fdim, facets)
        # where each surface node first appears among the cells' dofs, as an index into eval's values
        cell_dofs, first = np.unique(V.dofmap.list[self._cells].ravel(), return_index=True)
        self._where = first[np.searchsorted(cell_dofs, nodes)]
        to_mixed = np.asarray(to_mixed).reshape(-1, 2)
        self._dofs = to_mixed[nodes]  # (node, component) -> dof of the mixed unknown
        self._owned = self._dofs < self.w.x.index_map.size_local * self.w.x.block_size
        self.gap0 = self.normal0 = self.u0 = self.depth = np.zeros(0)

    def _sample(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Gap, wall normal and onset depth at the surface nodes."""
        if not self._cells.size:
            return np.zeros(0), np.zeros((0, 2)), np.zeros(0)
        values = self._expression.eval(self.w.function_space.mesh, self._cells).reshape(-1, 4)[self._where]
        return values[:, 0], values[:, 1:3], values[:, 3]

    def begin(self) -> None:
        """Record the iterate a step starts from."""
        self.gap0, self.normal0, onset = self._sample()
        deepest = self.w.function_space.mesh.comm.allreduce(-float(self.gap0.min(initial=0.0)), op=MPI.MAX)
        self.depth = np.maximum(deepest, onset)
        self.u0 = self.w.x.array[self._dofs]

    def apply(self) -> int:
        """Correct the trial iterate in place; how many nodes moved."""
        array = self.w.x.array
        linearised = self.gap0 + np.sum(self.normal0 * (array[self._dofs] - self.u0), axis=1)
        gap, normal, _ = self._sample()
        pressed = (self.gap0 < 0) & (linearised < 0)
        entering = (self.gap0 >= 0) & (gap < -self.depth)
        target = np.where(pressed, linearised, -self.depth)
        shift = (target - gap)[:, None] * normal
        moved = (pressed | entering)[:, None] & self._owned
        array[self._dofs[moved]] += shift[moved]
        self.w.x.scatter_forward()  # collective: every rank calls it, moved nodes or not
        return int(moved.any(axis=1).sum())
