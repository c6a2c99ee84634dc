"""The compressible upper-convected Maxwell mode (S6)-(S7), integrated in the reference frame.

Pull the Maxwell stress back with the deformation, S = F^-1 tau F^-T. Then
F (dS/dt) F^T is exactly the upper-convected derivative tau^del = tau' - L tau - tau L^T, and
F^-1 D^d F^-T = -(1/2) J^(-2/3) d/dt(Cbar^-1) with Cbar^-1 = J^(2/3) C^-1, so (S7) becomes an
ODE in the reference configuration that contains only C:

    dS/dt + S / lambda = -Gv J^(-2/3) d/dt(Cbar^-1).

S depends on the motion only through C, so a superposed rigid rotation Q of a step rotates
tau = F S F^T into Q tau Q^T exactly: the scheme is incrementally objective for any step.

Time step (exponential midpoint rule, second order): with a = exp(-dt / lambda),
b = lambda (1 - a) / dt and the forcing rate taken as its midpoint value,

    S_{n+1} = a S_n - Gv b m (Cbar^-1_{n+1} - Cbar^-1_n),   m = (J_n^(-2/3) + J_{n+1}^(-2/3)) / 2.

Its local error comes from the change of the forcing rate f within a step: expanding the
exponential weight, |S_exact - S_{n+1}| ~ dt^3 |df/dt| / (12 lambda), which the driver
estimates from the rates of two consecutive steps.

Stress relaxation at fixed F is exact (S_{n+1} = a S_n); for dt << lambda, b -> 1 and the mode
is neo-Hookean with modulus Gv: tau = Gv (B - J^(2/3) I) when J stays 1. S_{n+1} is a UFL
expression of the unknown displacement, so the Newton tangent that UFL derives is the exact
linearisation of the update.
"""

from __future__ import annotations

from dataclasses import dataclass

import ufl

from forms._types import Scalar


def isochoric_inverse_cauchy_green(F) -> ufl.core.expr.Expr:
    """Cbar^-1 = J^(2/3) (F^T F)^-1."""
    return ufl.det(F) ** (2.0 / 3.0) * ufl.inv(F.T * F)


@dataclass(frozen=True)
class MaxwellMode:
    """Modulus Gv = beta G and relaxation time lambda (floats or Constants); dt is the step."""

    shear_modulus: Scalar
    relaxation_time: Scalar

    def forcing_rate(self, F_old, F_new, dt) -> ufl.core.expr.Expr:
        """The step's constant forcing -Gv m (Cbar^-1_{n+1} - Cbar^-1_n) / dt."""
        m = (ufl.det(F_old) ** (-2.0 / 3.0) + ufl.det(F_new) ** (-2.0 / 3.0)) / 2
        increment = isochoric_inverse_cauchy_green(F_new) - isochoric_inverse_cauchy_green(F_old)
        return -self.shear_modulus * m * increment / dt

    def updated_pullback(self, S_old, F_old, F_new, dt) -> ufl.core.expr.Expr:
        """S_{n+1} from S_n over a step dt from F_old to F_new (the scheme above)."""
        a = ufl.exp(-dt / self.relaxation_time)
        return a * S_old + self.relaxation_time * (1 - a) * self.forcing_rate(F_old, F_new, dt)

    @staticmethod
    def cauchy_stress(S, F) -> ufl.core.expr.Expr:
        """tau_v = F S F^T, the term added to the elastic Cauchy stress in (S6)."""
        return F * S * F.T

    @staticmethod
    def first_piola(S, F) -> ufl.core.expr.Expr:
        """J tau_v F^-T = J F S: what the Maxwell mode adds to the first Piola stress."""
        return ufl.det(F) * F * S
