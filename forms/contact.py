"""Frictionless contact with the rigid pipette (spec §2-§3): exact gap, smooth penalty.

The pipette wall is the convex strip 1 <= r <= Ro, z >= 0 whose inner mouth edge is rounded by
a fillet of radius rf centred at (1 + rf, rf). Its signed distance g(x) (positive outside) is:
    fillet zone (r < 1 + rf and z < rf):  |x - c| - rf
    elsewhere:                             max(-z, 1 - r, r - Ro)
An optional outer fillet of radius ro (not in the spec: its wall has a sharp outer corner)
rounds the outer edge the same way, centred at (Ro - ro, ro):
    outer fillet zone (r > Ro - ro and z < ro):  |x - c_o| - ro
(the zones are disjoint when rf + ro <= Ro - 1, which the config requires; with ro > (Ro - 1) / 2
the inner distance jumps inside the glass, at r = Ro - ro, which only a deep iterate sees). The result is exact
outside the wall (where the force vanishes anyway), continuous with a continuous normal across
the zone boundaries, and the exact depth for shallow penetration.

The contact pressure per reference area is t_N = ramp(lambda + eps d): d = -g the penetration,
eps the penalty stiffness and lambda a multiplier field (augmented Lagrangian). The driver
updates lambda <- ramp(lambda + eps d) (projected on the surface) after each accepted state,
so along a continuation the penalty only carries the change of contact pressure over one step
and the penetration stays far below t_N / eps. With lambda = 0 this is a plain penalty. ramp is max(s, 0) made C1 by a
cubic onset over a band s_b: zero for s <= 0 (no force at zero gap out of contact), exactly s
beyond the band (so the Uzawa fixed point has no smoothing bias). The residual derives from the
potential Ramp(lambda + eps d) / eps with Ramp' = ramp, so the contact tangent is symmetric and
exact, including the rotation of the contact normal around the fillet.
"""

from __future__ import annotations

from dataclasses import dataclass

import ufl


@dataclass(frozen=True)
class PipetteProfile:
    """Pipette of inner radius 1, mouth fillet radius rf and outer radius Ro (units of Rp); an
    outer fillet of radius ro (None: the sharp outer corner of spec §2) rounds the other edge."""

    corner_radius: object
    outer_radius: object
    outer_corner_radius: object = None

    @property
    def fillet_centre(self) -> tuple[object, object]:
        return (1 + self.corner_radius, self.corner_radius)

    @property
    def outer_fillet_centre(self) -> tuple[object, object]:
        return (self.outer_radius - self.outer_corner_radius, self.outer_corner_radius)

    def gap(self, x) -> ufl.core.expr.Expr:
        """Signed distance from the current point x to the wall (positive outside)."""
        r, z = x[0], x[1]
        strip = ufl.max_value(ufl.max_value(-z, 1 - r), r - self.outer_radius)
        cr, cz = self.fillet_centre
        gap = ufl.conditional(ufl.And(ufl.lt(r, cr), ufl.lt(z, cz)), _arc_distance(r, z, cr, cz, self.corner_radius),
                              strip)
        if self.outer_corner_radius is None:
            return gap
        # the same construction mirrored: the zones are disjoint (config: rf + ro <= wall)
        orr, oz = self.outer_fillet_centre
        return ufl.conditional(ufl.And(ufl.gt(r, orr), ufl.lt(z, oz)),
                               _arc_distance(r, z, orr, oz, self.outer_corner_radius), gap)


def _arc_distance(r, z, cr, cz, radius) -> ufl.core.expr.Expr:
    """Signed distance to a fillet of the given radius centred at (cr, cz): |x - c| - radius."""
    return ufl.sqrt((r - cr) ** 2 + (z - cz) ** 2) - radius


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
class AugmentedLagrangianContact:
    """Penalty eps (G/Rp), onset band (G, in contact pressure), multiplier lambda (G; field or 0)."""

    profile: PipetteProfile
    penalty: object
    smoothing: object
    multiplier: object = 0.0

    def penetration(self, x) -> ufl.core.expr.Expr:
        return -self.profile.gap(x)

    def _trial(self, x) -> ufl.core.expr.Expr:
        return self.multiplier + self.penalty * self.penetration(x)

    def pressure(self, x) -> ufl.core.expr.Expr:
        """Contact pressure per reference area; also the multiplier's update."""
        return smooth_ramp(self._trial(x), self.smoothing)

    def energy(self, x) -> ufl.core.expr.Expr:
        """Potential per reference area (multiply by R ds) whose variation is the contact force."""
        return smooth_ramp_integral(self._trial(x), self.smoothing) / self.penalty
