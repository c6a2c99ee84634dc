"""Weak equilibrium in the reference configuration: the stress power of a first Piola stress."""

from __future__ import annotations

import ufl

from forms.kinematics import displacement_gradient, radius


def stress_power(P, v, X) -> ufl.core.expr.Expr:
    """P : grad(v) R, the internal virtual work density of the axisymmetric body."""
    return ufl.inner(P, displacement_gradient(v, X)) * radius(X)


def mixed_solid_work(material, F, p, v, q, X, least_squares: float = 0.0) -> ufl.core.expr.Expr:
    """A u-p solid (any forms.solid.MixedSolid): stress power plus the volumetric constraint (times dx).

    least_squares > 0 adds the variation of least_squares/2 c^2, c = (J - 1) + Phi'(p) the
    constraint's pointwise residual: consistent, since it vanishes wherever c = 0 as in the
    continuum, it holds J between the P1 pressure's nodes (a Stokes grad-div term's analogue)."""
    work = stress_power(material.first_piola(F, p), v, X) + material.pressure_constraint(F, p) * q * radius(X)
    if least_squares > 0:
        F, p = ufl.variable(F), ufl.variable(p)
        c = material.pressure_constraint(F, p)
        work += least_squares * c * (stress_power(ufl.diff(c, F), v, X) + ufl.diff(c, p) * q * radius(X))
    return work
