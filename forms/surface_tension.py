"""Cortical tension: a constant isotropic tension gamma in the cell's surface (not in the study).

The cortex under the membrane carries a tension that the study's bulk models (S4)-(S10) leave
out. Its energy is gamma times the current surface area; in axisymmetry (2 pi dropped) the
current area per unit reference arc length is r |F2 T|, with r = R + u_r the current radius
(the hoop stretch r/R times the weight R), T the unit tangent of the reference boundary and F2
the in-plane (r, z) block of F, so F2 T is the stretched tangent. The first variation of this
energy is the Laplace pressure 2 gamma H on the current surface; UFL's derivative gives it and
its exact tangent (the rotating normal and the change of curvature), as for the suction.
"""

from __future__ import annotations

import ufl

from forms.kinematics import current_position


def current_area_density(u, X, N) -> ufl.core.expr.Expr:
    """r |F2 T|: the current surface area per reference arc length (multiply by ds, not R ds:
    r already carries the axisymmetric weight)."""
    tangent = ufl.as_vector([-N[1], N[0]])  # its sign does not matter: only |F2 T| enters
    stretched = tangent + ufl.grad(u) * tangent  # F2 T
    return current_position(u, X)[0] * ufl.sqrt(ufl.dot(stretched, stretched))


def surface_energy(tension, u, X, N) -> ufl.core.expr.Expr:
    """gamma r |F2 T| per reference arc length: gamma in units of G Rp."""
    return tension * current_area_density(u, X, N)
