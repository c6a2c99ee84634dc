"""Compressible and incompressible neo-Hookean solid in mixed u-p form, (S3)-(S5).

(S4) sigma = kappa (J - 1) I + (G / J)(B - J^(2/3) I) derives from
    W(F) = G/2 (I1 - 3 J^(2/3)) + U(J),   U = kappa/2 (J - 1)^2.
With p = -U'(J) = -kappa (J - 1) as an unknown the volumetric part becomes -p (J - 1) - Phi(p),
Phi = p^2 / (2 kappa): stationarity in p gives the constraint (J - 1) + p / kappa = 0, and
1/kappa = 0 gives (S5) exactly. One code path covers every nu in [0, 0.5] with no volumetric
locking on a Taylor-Hood pair.

U is a choice (`material.volumetric`, VOLUMETRIC_ENERGIES): "quadratic" is (S4); "log" is
U = kappa/4 (J^2 - 1 - 2 ln J), equal to (S4) to second order in J - 1 but with a barrier,
U -> infinity as J -> 0 (the pressure needed to squeeze material flat grows without bound).
Any convex U fits the same mixed form through its Legendre transform: the coupling -p (J - 1)
stays as it is (so the stress is (G/J)(B - J^(2/3) I) - p I for every U, and p keeps its
meaning), and Phi is the complementary energy with Phi'(p) = 1 - Jhat(p), Jhat = (U')^-1(-p) the
volume ratio at which U' = -p. The constraint becomes J - Jhat(p) = 0. Writing U = kappa/2 g(J)^2
with a nonlinear g instead (e.g. g = ln J) puts -p g''(J) dJ^2 into the displacement tangent;
with g concave that term is negative in tension, in the modes the P1 pressure does not control,
and the aspirated tip blows up (docs/robustness.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import ufl


def lame_from_young(youngs_modulus: float, poissons_ratio: float) -> tuple[float, float]:
    """(S3): G = E / (2 (1 + nu)) and 1/kappa = 3 (1 - 2 nu) / E (0 when incompressible)."""
    shear = youngs_modulus / (2.0 * (1.0 + poissons_ratio))
    inverse_bulk = 3.0 * (1.0 - 2.0 * poissons_ratio) / youngs_modulus
    return shear, inverse_bulk


@dataclass(frozen=True)
class VolumetricEnergy:
    """U(J) through what the forms need of it; b = 1/kappa (functions of (J, b) or (p, b))."""

    energy: object  # U(J); needs b > 0
    pressure: object  # -U'(J), the p on the constraint; needs b > 0
    compliance: object  # Phi'(p) = 1 - Jhat(p); well defined at b = 0 (Jhat = 1, (S5))


VOLUMETRIC_ENERGIES = {
    # (S4): U = kappa/2 (J - 1)^2, Jhat = 1 - p / kappa
    "quadratic": VolumetricEnergy(energy=lambda J, b: (J - 1) ** 2 / (2 * b),
                                  pressure=lambda J, b: -(J - 1) / b,
                                  compliance=lambda p, b: b * p),
    # U = kappa/4 (J^2 - 1 - 2 ln J), U' = kappa/2 (J - 1/J), Jhat = sqrt(1 + (p/kappa)^2) - p/kappa > 0
    "log": VolumetricEnergy(energy=lambda J, b: (J**2 - 1 - 2 * ufl.ln(J)) / (4 * b),
                            pressure=lambda J, b: -(J - 1 / J) / (2 * b),
                            compliance=lambda p, b: 1 + b * p - ufl.sqrt(1 + (b * p) ** 2)),
}


@dataclass(frozen=True)
class NeoHookean:
    """Material parameters may be floats or dolfinx Constants (no recompilation on change)."""

    shear_modulus: object
    inverse_bulk_modulus: object  # 1/kappa; 0 is the incompressible limit (S5)
    volumetric: str = "quadratic"  # a key of VOLUMETRIC_ENERGIES; quadratic is (S4)

    @property
    def _volumetric(self) -> VolumetricEnergy:
        return VOLUMETRIC_ENERGIES[self.volumetric]

    def isochoric_energy(self, F) -> ufl.core.expr.Expr:
        """The deviatoric-like part G/2 (I1 - 3 J^(2/3)) of W, zero at F = I."""
        J = ufl.det(F)
        return self.shear_modulus / 2 * (ufl.tr(F.T * F) - 3 * J ** (2.0 / 3.0))

    def coupled_energy(self, F, p) -> ufl.core.expr.Expr:
        """The part of the mixed density -p (J - 1) - Phi(p) + isochoric that depends on F: the
        same for every U, so the first Piola stress is (S4)/(S5) with kappa (J - 1) -> -p."""
        J = ufl.det(F)
        return self.isochoric_energy(F) - p * (J - 1)

    def first_piola(self, F, p) -> ufl.core.expr.Expr:
        F = ufl.variable(F)
        return ufl.diff(self.coupled_energy(F, p), F)

    def compressible_energy(self, F) -> ufl.core.expr.Expr:
        """(S4) as a displacement-only energy, for a solid whose pressure is not an unknown (the
        skeleton of the biphasic mixture, where p is the fluid pressure). Needs 1/kappa > 0."""
        return self.isochoric_energy(F) + self._volumetric.energy(ufl.det(F), self.inverse_bulk_modulus)

    def compressible_first_piola(self, F) -> ufl.core.expr.Expr:
        F = ufl.variable(F)
        return ufl.diff(self.compressible_energy(F), F)

    def constrained_pressure(self, F) -> ufl.core.expr.Expr:
        """The p that satisfies the constraint at F, -U'(J): -kappa (J - 1) for (S4). Needs 1/kappa > 0."""
        return self._volumetric.pressure(ufl.det(F), self.inverse_bulk_modulus)

    def cauchy_stress(self, F, p) -> ufl.core.expr.Expr:
        """(S4) with kappa (J - 1) replaced by -p: (G / J)(B - J^(2/3) I) - p I."""
        J = ufl.det(F)
        B = F * F.T
        return self.shear_modulus / J * (B - J ** (2.0 / 3.0) * ufl.Identity(3)) - p * ufl.Identity(3)

    def pressure_constraint(self, F, p) -> ufl.core.expr.Expr:
        """d(mixed density)/dp = -[(J - 1) + Phi'(p)]: -[(J - 1) + p / kappa] for (S4)."""
        return -(ufl.det(F) - 1) - self._volumetric.compliance(p, self.inverse_bulk_modulus)
