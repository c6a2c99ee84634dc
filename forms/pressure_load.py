"""Follower pressure on the current surface, and the seal that limits the suction (docs/model.md §3).

A surface pressure q acts as the traction t = -q n on the current surface. Its virtual work
-int q n . v da is written on the reference surface with Nanson's formula n da = J F^-T N dA,
so UFL's derivative carries the rotating normal and the area change into the tangent exactly.
Suction is q = -dp chi(x): t = dp n pulls the lumen-side surface into the pipette.

The seal. The lumen-side surface is the part of the surface between the axis and the contact
with the fillet. Measured around the fillet centre c, the angle of the pipette profile runs
monotonically from the bore through the fillet to the end face, so a ray from c at angle
theta_s splits the current surface into a lumen side and a bath side. Any theta_s inside the
contact arc gives the same free-surface loading (inside the arc the contact pressure absorbs
whatever is applied), so the driver keeps theta_s and the smoothing band inside the contact
arc of the last converged state. The indicator chi is a C2 quintic step of half-width w in
angle: exactly 1 or 0 outside the band, so the free surface sees no smoothing error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import ufl

from forms._types import Scalar
from forms.kinematics import area_vector, in_plane, radius

# Angles are measured from the fillet's mid direction (225 deg, pointing down and into the
# lumen-bath corner), positive toward the end face. The branch cut then points into the glass.
_MID = (-(0.5**0.5), -(0.5**0.5))


def _angle_from_mid(dr, dz, atan2):
    return atan2(_MID[0] * dz - _MID[1] * dr, _MID[0] * dr + _MID[1] * dz)


def angle_of_point(fillet_centre: tuple[float, float], point: tuple[float, float]) -> float:
    """The seal-angle coordinate of a fixed point, in floats (same convention as Seal.angle_of)."""
    return _angle_from_mid(point[0] - fillet_centre[0], point[1] - fillet_centre[1], math.atan2)


def follower_pressure_work(pressure, F, v, X, N) -> ufl.core.expr.Expr:
    """Residual density of a surface pressure on the current surface: q (J F^-T N) . v R."""
    return pressure * ufl.dot(area_vector(F, N), in_plane(v)) * radius(X)


def smooth_step(t) -> ufl.core.expr.Expr:
    """C2 quintic step: 0 for t <= -1, 1 for t >= 1."""
    y = (t + 1) / 2
    ramp = y**3 * (10 - 15 * y + 6 * y**2)
    return ufl.conditional(ufl.le(t, -1.0), 0.0, ufl.conditional(ufl.ge(t, 1.0), 1.0, ramp))


@dataclass(frozen=True)
class Seal:
    """The seal ray: fillet centre (r, z), its angle theta_s and half-width w (radians)."""

    fillet_centre: tuple[Scalar, Scalar]
    angle: Scalar
    half_width: Scalar

    def angle_of(self, x) -> ufl.core.expr.Expr:
        """Angle of the current point x around the fillet centre, 0 at 225 deg."""
        return _angle_from_mid(x[0] - self.fillet_centre[0], x[1] - self.fillet_centre[1], ufl.atan2)

    def lumen_indicator(self, x) -> ufl.core.expr.Expr:
        """chi(x): 1 on the lumen side of the seal, 0 on the bath side."""
        return 1 - smooth_step((self.angle_of(x) - self.angle) / self.half_width)


def suction_work(suction, seal: Seal, x, F, v, X, N, free=1.0) -> ufl.core.expr.Expr:
    """Residual density of the suction dp on the lumen side: a pressure -dp chi(x) free(x)."""
    return follower_pressure_work(-suction * seal.lumen_indicator(x) * free, F, v, X, N)
