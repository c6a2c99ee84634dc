"""A weak axial spring that holds the cell while it seats against the lip (spec §3).

Nothing but contact resists the rigid axial motion of the cell, so before contact forms the
tangent is singular. The driver seats the cell with this spring and relaxes it to zero; the
loading problem does not contain it.
"""

from __future__ import annotations

import ufl


def axial_spring_energy(stiffness, u) -> ufl.core.expr.Expr:
    """k/2 u_z^2 per reference area (multiply by R ds)."""
    return stiffness / 2 * u[1] ** 2
