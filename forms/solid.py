"""A hyperelastic solid in mixed u-p form: an isochoric energy plus a volumetric energy U(J).

A solid model is a subclass of `MixedSolid` that writes one thing, its isochoric energy W_iso(F)
(zero and stationary at F = I, shear modulus G at small strain). Everything else is derived
here, once for every model:

    W(F) = W_iso(F) + U(J).
With p = -U'(J) as an unknown the volumetric part becomes -p (J - 1) - Phi(p), Phi the
complementary energy of U with Phi'(p) = 1 - Jhat(p), Jhat = (U')^-1(-p): stationarity in p is
the constraint J - Jhat(p) = 0, and 1/kappa = 0 gives the incompressible limit (S5) exactly. One
code path covers every nu in [0, 0.5] with no volumetric locking on a Taylor-Hood pair. The first
Piola stress P = dW/dF comes from UFL's derivative of the energy, and the Cauchy stress is
sigma = P F^T / J, so no stress is written twice.

U is a choice (`material.volumetric`, VOLUMETRIC_ENERGIES): "quadratic" is (S4),
U = kappa/2 (J - 1)^2; "log" is U = kappa/4 (J^2 - 1 - 2 ln J), equal to (S4) to second order in
J - 1 but with a barrier, U -> infinity as J -> 0. Any convex U fits the same mixed form through
its Legendre transform: the coupling -p (J - 1) stays as it is, so p keeps its meaning. Writing
U = kappa/2 g(J)^2 with a nonlinear g instead (e.g. g = ln J) puts -p g''(J) dJ^2 into the
displacement tangent; with g concave that term is negative in tension, in the modes the P1
pressure does not control, and the aspirated tip blows up (docs/robustness.md).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import ufl

from forms._types import Scalar, ScalarFunction


@dataclass(frozen=True)
class VolumetricEnergy:
    """U(J) through what the forms need of it; b = 1/kappa (functions of (J, b) or (p, b))."""

    energy: ScalarFunction  # U(J); needs b > 0
    pressure: ScalarFunction  # -U'(J), the p on the constraint; needs b > 0
    compliance: ScalarFunction  # Phi'(p) = 1 - Jhat(p); well defined at b = 0 (Jhat = 1, (S5))


VOLUMETRIC_ENERGIES = {
    # (S4): U = kappa/2 (J - 1)^2, Jhat = 1 - p / kappa
    "quadratic": VolumetricEnergy(
        energy=lambda J, b: (J - 1) ** 2 / (2 * b), pressure=lambda J, b: -(J - 1) / b, compliance=lambda p, b: b * p
    ),
    # U = kappa/4 (J^2 - 1 - 2 ln J), U' = kappa/2 (J - 1/J), Jhat = sqrt(1 + (p/kappa)^2) - p/kappa > 0
    "log": VolumetricEnergy(
        energy=lambda J, b: (J**2 - 1 - 2 * ufl.ln(J)) / (4 * b),
        pressure=lambda J, b: -(J - 1 / J) / (2 * b),
        compliance=lambda p, b: 1 + b * p - ufl.sqrt(1 + (b * p) ** 2),
    ),
}


class MixedSolid(ABC):
    """What the forms need of a solid, derived from `isochoric_energy`. Subclasses are frozen
    dataclasses with the fields `inverse_bulk_modulus` (1/kappa, 0 = incompressible) and
    `volumetric` (a key of VOLUMETRIC_ENERGIES) besides their own moduli. Parameters may be
    floats or dolfinx Constants (changed without recompiling)."""

    inverse_bulk_modulus: Scalar
    volumetric: str

    @abstractmethod
    def isochoric_energy(self, F) -> ufl.core.expr.Expr:
        """W_iso(F): zero and stationary at F = I."""

    @property
    def _volumetric(self) -> VolumetricEnergy:
        return VOLUMETRIC_ENERGIES[self.volumetric]

    def coupled_energy(self, F, p) -> ufl.core.expr.Expr:
        """The part of the mixed density W_iso - p (J - 1) - Phi(p) that depends on F: the same
        for every U."""
        return self.isochoric_energy(F) - p * (ufl.det(F) - 1)

    def first_piola(self, F, p) -> ufl.core.expr.Expr:
        F = ufl.variable(F)
        return ufl.diff(self.coupled_energy(F, p), F)

    def cauchy_stress(self, F, p) -> ufl.core.expr.Expr:
        """sigma = P F^T / J of the mixed form (with p on the constraint, the model's own)."""
        return self.first_piola(F, p) * F.T / ufl.det(F)

    def pressure_constraint(self, F, p) -> ufl.core.expr.Expr:
        """d(mixed density)/dp = -[(J - 1) + Phi'(p)]: -[(J - 1) + p / kappa] for (S4)."""
        return -(ufl.det(F) - 1) - self._volumetric.compliance(p, self.inverse_bulk_modulus)

    def compressible_energy(self, F) -> ufl.core.expr.Expr:
        """W as a displacement-only energy, for a solid whose pressure is not an unknown (the
        skeleton of the biphasic mixture, where p is the fluid pressure). Needs 1/kappa > 0."""
        return self.isochoric_energy(F) + self._volumetric.energy(ufl.det(F), self.inverse_bulk_modulus)

    def compressible_first_piola(self, F) -> ufl.core.expr.Expr:
        F = ufl.variable(F)
        return ufl.diff(self.compressible_energy(F), F)

    def constrained_pressure(self, F) -> ufl.core.expr.Expr:
        """The p that satisfies the constraint at F, -U'(J): -kappa (J - 1) for (S4). Needs 1/kappa > 0."""
        return self._volumetric.pressure(ufl.det(F), self.inverse_bulk_modulus)
