"""Weak equilibrium in the reference configuration: the stress power of a first Piola stress."""

from __future__ import annotations

import ufl

from forms.kinematics import displacement_gradient, radius


def stress_power(P, v, X) -> ufl.core.expr.Expr:
    """P : grad(v) R, the internal virtual work density of the axisymmetric body."""
    return ufl.inner(P, displacement_gradient(v, X)) * radius(X)


def mixed_solid_work(material, F, p, v, q, X) -> ufl.core.expr.Expr:
    """A u-p solid (any forms.solid.MixedSolid): stress power plus the volumetric constraint (times dx)."""
    return stress_power(material.first_piola(F, p), v, X) + material.pressure_constraint(F, p) * q * radius(X)
