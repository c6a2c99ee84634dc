"""A Mooney-Rivlin solid: the neo-Hookean solid of (S4) with part of its shear modulus carried by
the second invariant (not in the study; labs fit it to cells that stiffen less in stretch).

    W_iso = J^(2/3) [C10 (I1bar - 3) + C01 (I2bar - 3)],   C10 = (1 - s) G/2,  C01 = s G/2,
with I1bar = J^(-2/3) I1 and I2bar = J^(-4/3) I2. The factor J^(2/3) is the one (S4) carries
(G/2 (I1 - 3 J^(2/3)) = G/2 J^(2/3) (I1bar - 3)), so s = 0 is (S4) exactly, and at J = 1 this is
the usual incompressible Mooney-Rivlin solid. G stays the small-strain shear modulus for every s.
"""

from __future__ import annotations

from dataclasses import dataclass

import ufl

from forms._types import Scalar
from forms.solid import MixedSolid


@dataclass(frozen=True)
class MooneyRivlin(MixedSolid):
    shear_modulus: Scalar
    second_invariant_share: Scalar  # s = C01 / (C10 + C01), in [0, 1)
    inverse_bulk_modulus: Scalar  # 1/kappa; 0 is the incompressible limit (S5)
    volumetric: str = "quadratic"

    def isochoric_energy(self, F) -> ufl.core.expr.Expr:
        C, J = F.T * F, ufl.det(F)
        I1, I2 = ufl.tr(C), (ufl.tr(C) ** 2 - ufl.tr(C * C)) / 2
        first = I1 - 3 * J ** (2.0 / 3.0)  # J^(2/3) (I1bar - 3)
        second = I2 * J ** (-2.0 / 3.0) - 3 * J ** (2.0 / 3.0)  # J^(2/3) (I2bar - 3)
        s = self.second_invariant_share
        return self.shear_modulus / 2 * ((1 - s) * first + s * second)
