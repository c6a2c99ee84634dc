"""Frictionless contact with the rigid pipette wall (docs/model.md §3): its gap, and a penalty.

The gap. The wall occupies 1 <= r <= Ro, z >= 0 (units of Rp), both edges of its end rounded by
quarter superellipses |p|^n + |q|^n = s^n (meshes.pipette: curvature-continuous for n > 2,
a circle for n = 2). Near a rounding, with (p, q) >= 0 the distances from its centre c toward
the two faces it joins, the signed distance is taken to first order, g = f / |grad f| with
f = ||(p, q)||_n - s: it is zero on the rounding, its gradient is the unit normal there, and
on the faces it equals their exact distance. Elsewhere g = max(-z, 1 - r, r - Ro), the exact
distance to the end face, the bore and the outside. The pieces join with a continuous gap,
normal and (for n > 2) curvature.

The contact law. A penalty per reference area, derived from the potential
Ramp(-eps g) / eps (Ramp' = ramp, a C1 max(s, 0)), so the tangent is symmetric and exact, the
rotation of the contact normal around the rounding included. eps = penalty_factor G / h with h
the cell size: the penetration t h / (penalty_factor G) of a contact pressure t falls with the
mesh, so the constraint is consistent in the limit, without a multiplier to carry between states.
"""

from __future__ import annotations

from dataclasses import dataclass

import ufl

from forms._types import Scalar


@dataclass(frozen=True)
class RoundedEdgeGap:
    """The UFL gap of one rounding: centre (r, z), size s, direction of its radial face (-1: the
    bore, at smaller r; +1: the outside), superellipse exponent n."""

    centre: tuple[Scalar, Scalar]
    size: Scalar
    toward_r: float
    exponent: Scalar

    def contains(self, r, z):
        """The quadrant of the rounding: between its two faces, below its centre."""
        cr, cz = self.centre
        beside = ufl.lt(r, cr) if self.toward_r < 0 else ufl.gt(r, cr)
        return ufl.And(beside, ufl.lt(z, cz))

    def distance(self, r, z):
        cr, cz = self.centre
        return superellipse_distance(self.toward_r * (r - cr), cz - z, self.size, self.exponent)


def superellipse_distance(p, q, size, n):
    """f / |grad f| with f = (p^n + q^n)^(1/n) - s, for p, q >= 0 (q = 0: exactly p - s)."""
    norm = (p**n + q**n) ** (1.0 / n)
    weight = norm ** (1.0 - n)  # d norm / dp = p^(n-1) norm^(1-n)
    return (norm - size) / ufl.sqrt((p ** (n - 1) * weight) ** 2 + (q ** (n - 1) * weight) ** 2)


@dataclass(frozen=True)
class PipetteProfile:
    """The wall's outer radius Ro and its two roundings (units of Rp)."""

    outer_radius: Scalar
    mouth: RoundedEdgeGap
    outer: RoundedEdgeGap

    def gap(self, x) -> ufl.core.expr.Expr:
        """Signed distance from the current point x to the wall (positive outside)."""
        r, z = x[0], x[1]
        faces = ufl.max_value(ufl.max_value(-z, 1 - r), r - self.outer_radius)
        gap = ufl.conditional(self.mouth.contains(r, z), self.mouth.distance(r, z), faces)
        return ufl.conditional(self.outer.contains(r, z), self.outer.distance(r, z), gap)


def smooth_ramp(s, band) -> ufl.core.expr.Expr:
    """max(s, 0) with a C1 cubic onset: 2 s^2/b - s^3/b^2 on [0, b], exactly s beyond."""
    onset = 2 * s**2 / band - s**3 / band**2
    return ufl.conditional(ufl.le(s, 0.0), 0.0, ufl.conditional(ufl.lt(s, band), onset, s))


def smooth_ramp_integral(s, band) -> ufl.core.expr.Expr:
    """The antiderivative of smooth_ramp that vanishes for s <= 0."""
    onset = 2 * s**3 / (3 * band) - s**4 / (4 * band**2)
    beyond = s**2 / 2 - band**2 / 12
    return ufl.conditional(ufl.le(s, 0.0), 0.0, ufl.conditional(ufl.lt(s, band), onset, beyond))


@dataclass(frozen=True)
class PenaltyContact:
    """Penalty eps (G/Rp; a constant or a cell field) and onset band (G, in contact pressure)."""

    profile: PipetteProfile
    penalty: Scalar
    smoothing: Scalar

    def penetration(self, x) -> ufl.core.expr.Expr:
        return -self.profile.gap(x)

    def pressure(self, x) -> ufl.core.expr.Expr:
        """Contact pressure per reference area."""
        return smooth_ramp(self.penalty * self.penetration(x), self.smoothing)

    def energy(self, x) -> ufl.core.expr.Expr:
        """Potential per reference area (multiply by R ds) whose variation is the contact force."""
        return smooth_ramp_integral(self.penalty * self.penetration(x), self.smoothing) / self.penalty


def free_surface_weight(contact_pressure, onset) -> ufl.core.expr.Expr:
    """1 on the free surface, 0 in contact: a C2 step in the contact pressure over [0, onset]."""
    from forms.pressure_load import smooth_step

    return 1 - smooth_step(2 * contact_pressure / onset - 1)
