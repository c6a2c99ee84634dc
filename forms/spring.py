"""A weak axial spring that holds the cell while it seats against the lip (docs/model.md §3, §7).

Nothing but contact resists the rigid axial motion of the cell, so before contact forms the
tangent is singular. The driver seats the cell with this spring and relaxes it to zero; the
loading problem does not contain it.
"""

from __future__ import annotations

import ufl


def axial_spring_energy(stiffness, u, anchor=None) -> ufl.core.expr.Expr:
    """k/2 (u_z - anchor)^2 per reference area (multiply by R ds); the anchor is the axial
    displacement the spring holds the surface at (none: the reference position)."""
    extension = u[1] if anchor is None else u[1] - anchor
    return stiffness / 2 * extension**2
