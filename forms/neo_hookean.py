"""Compressible and incompressible neo-Hookean solid in mixed u-p form, (S3)-(S5).

(S4) sigma = kappa (J - 1) I + (G / J)(B - J^(2/3) I) derives from
    W(F) = G/2 (I1 - 3 J^(2/3)) + kappa/2 (J - 1)^2.
With p = -kappa (J - 1) as an unknown the volumetric part becomes -p (J - 1) - p^2 / (2 kappa):
stationarity in p gives the constraint (J - 1) + p / kappa = 0, and 1/kappa = 0 gives (S5)
exactly. One code path covers every nu in [0, 0.5] with no volumetric locking on a
Taylor-Hood pair.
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
class NeoHookean:
    """Material parameters may be floats or dolfinx Constants (no recompilation on change)."""

    shear_modulus: object
    inverse_bulk_modulus: object  # 1/kappa; 0 is the incompressible limit (S5)

    def isochoric_energy(self, F) -> ufl.core.expr.Expr:
        """The deviatoric-like part G/2 (I1 - 3 J^(2/3)) of W, zero at F = I."""
        J = ufl.det(F)
        return self.shear_modulus / 2 * (ufl.tr(F.T * F) - 3 * J ** (2.0 / 3.0))

    def mixed_energy(self, F, p) -> ufl.core.expr.Expr:
        """The u-p Hu-Washizu-type density whose first variations give (S4)/(S5)."""
        J = ufl.det(F)
        return self.isochoric_energy(F) - p * (J - 1) - self.inverse_bulk_modulus / 2 * p**2

    def first_piola(self, F, p) -> ufl.core.expr.Expr:
        F = ufl.variable(F)
        return ufl.diff(self.mixed_energy(F, p), F)

    def compressible_energy(self, F) -> ufl.core.expr.Expr:
        """(S4) as a displacement-only energy, for a solid whose pressure is not an unknown (the
        skeleton of the biphasic mixture, where p is the fluid pressure). Needs 1/kappa > 0."""
        J = ufl.det(F)
        return self.isochoric_energy(F) + (J - 1) ** 2 / (2 * self.inverse_bulk_modulus)

    def compressible_first_piola(self, F) -> ufl.core.expr.Expr:
        F = ufl.variable(F)
        return ufl.diff(self.compressible_energy(F), F)

    def cauchy_stress(self, F, p) -> ufl.core.expr.Expr:
        """(S4) with kappa (J - 1) replaced by -p: (G / J)(B - J^(2/3) I) - p I."""
        J = ufl.det(F)
        B = F * F.T
        return self.shear_modulus / J * (B - J ** (2.0 / 3.0) * ufl.Identity(3)) - p * ufl.Identity(3)

    def pressure_constraint(self, F, p) -> ufl.core.expr.Expr:
        """d(mixed_energy)/dp = -[(J - 1) + p / kappa]."""
        return -(ufl.det(F) - 1) - self.inverse_bulk_modulus * p
