"""Axisymmetric kinematics in the r-z plane: 3x3 tensors with the hoop component (docs/model.md §4).

Coordinates are (r, z) = (x[0], x[1]); vectors are (u_r, u_z). The hoop stretch r/R enters
F as its (2, 2) entry, so det F is the true volume ratio J.
"""

from __future__ import annotations

import ufl


def radius(X) -> ufl.core.expr.Expr:
    """The reference radial coordinate R, the weight of every axisymmetric integral."""
    return X[0]


AXIS_TOLERANCE = 1e-12


def hoop_strain(u, X) -> ufl.core.expr.Expr:
    """u_r / R, and its limit du_r/dr on the axis (u_r = 0 there): quadrature points never sit
    on the axis, but fields interpolated at the nodes for output do."""
    R = radius(X)
    off_axis = ufl.gt(R, AXIS_TOLERANCE)
    # u enters linearly, outside the conditionals: FFCx cannot factor arguments inside them
    inverse_radius = ufl.conditional(off_axis, 1 / ufl.max_value(R, AXIS_TOLERANCE), 0.0)
    on_axis = ufl.conditional(off_axis, 0.0, 1.0)
    return u[0] * inverse_radius + on_axis * ufl.grad(u)[0, 0]


def displacement_gradient(u, X) -> ufl.core.expr.Expr:
    """3x3 grad u in cylindrical coordinates for a torsion-free axisymmetric field."""
    g = ufl.grad(u)
    return ufl.as_matrix([[g[0, 0], g[0, 1], 0.0], [g[1, 0], g[1, 1], 0.0], [0.0, 0.0, hoop_strain(u, X)]])


def deformation_gradient(u, X) -> ufl.core.expr.Expr:
    return ufl.Identity(3) + displacement_gradient(u, X)


def current_position(u, X) -> ufl.core.expr.Expr:
    """x = X + u in the r-z plane."""
    return X + u


def in_plane(v) -> ufl.core.expr.Expr:
    """A 2-vector (r, z) as a 3-vector (r, z, theta=0)."""
    return ufl.as_vector([v[0], v[1], 0.0])


def area_vector(F, N) -> ufl.core.expr.Expr:
    """Nanson's formula: n da = J F^-T N dA (3-vector, per reference area incl. the hoop)."""
    return ufl.det(F) * ufl.inv(F).T * in_plane(N)
