"""The study's compressible neo-Hookean solid, (S3)-(S5).

(S4) sigma = kappa (J - 1) I + (G / J)(B - J^(2/3) I) derives from
    W(F) = G/2 (I1 - 3 J^(2/3)) + U(J),   U = kappa/2 (J - 1)^2,
so the isochoric energy is G/2 (I1 - 3 J^(2/3)) = G/2 J^(2/3) (I1bar - 3); forms.solid derives
the mixed u-p form, the stresses and the incompressible limit (S5) from it.
"""

from __future__ import annotations

from dataclasses import dataclass

import ufl

from forms._types import Scalar
from forms.solid import VOLUMETRIC_ENERGIES, MixedSolid, VolumetricEnergy

__all__ = ["VOLUMETRIC_ENERGIES", "NeoHookean", "VolumetricEnergy"]


@dataclass(frozen=True)
class NeoHookean(MixedSolid):
    shear_modulus: Scalar
    inverse_bulk_modulus: Scalar  # 1/kappa; 0 is the incompressible limit (S5)
    volumetric: str = "quadratic"  # a key of VOLUMETRIC_ENERGIES; quadratic is (S4)

    def isochoric_energy(self, F) -> ufl.core.expr.Expr:
        """G/2 (I1 - 3 J^(2/3)), zero at F = I."""
        return self.shear_modulus / 2 * (ufl.tr(F.T * F) - 3 * ufl.det(F) ** (2.0 / 3.0))
