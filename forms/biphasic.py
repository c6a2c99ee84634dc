"""Biphasic mixture (S8)-(S10): solid skeleton + Darcy fluid, written on the reference domain.

Momentum (S8) uses the total stress sigma_s - p I, so its first Piola stress is
P = P_s - p J F^-T. Mass (S9), J'/J - div(k grad p) = 0 in the current configuration, is
multiplied by J and pulled back (grad_x p = F^-T grad_X p, da n = J F^-T N dA):

    int [ (J - J_n)/dt q + k J C^-1 grad_X p . grad_X q ] R dX
      - int_Gamma (k J C^-1 grad_X p . N) q R dA = 0            (backward Euler, first order)

where the boundary term is the outward Darcy flux. k is the permeability times G / Rp^2 (1/s)
when pressures are in units of G, lengths of Rp and time in seconds. In axisymmetry the
gradient of p has no hoop component, so only the in-plane block of C^-1 enters.

Pressure conditions on the free surface (docs/model.md §4: p = -dp on the lumen side, 0 outside, no
flux where the cell touches the pipette) are imposed weakly by Nitsche's method with a weight w
that is 1 on the free surface and 0 in contact: where w = 0 the boundary term drops and the
natural condition (no flux) holds. The same seal indicator as the suction load picks -dp or 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import ufl

from forms._types import Scalar
from forms.kinematics import radius


def in_plane_gradient(p) -> ufl.core.expr.Expr:
    return ufl.grad(p)


def inverse_right_cauchy_green_in_plane(F) -> ufl.core.expr.Expr:
    """The (r, z) block of C^-1 (C is block diagonal in axisymmetry: the hoop entry is apart)."""
    C = F.T * F
    in_plane = ufl.as_matrix([[C[0, 0], C[0, 1]], [C[1, 0], C[1, 1]]])
    return ufl.inv(in_plane)


@dataclass(frozen=True)
class Darcy:
    """Permeability (nondimensional, 1/s) and the time step dt (s)."""

    permeability: Scalar
    dt: Scalar

    def reference_flux(self, F, p) -> ufl.core.expr.Expr:
        """Q = -k J C^-1 grad_X p: the Darcy flux per reference area (pulled back by Piola)."""
        return -self.permeability * ufl.det(F) * inverse_right_cauchy_green_in_plane(F) * in_plane_gradient(p)

    def current_flux(self, F, p) -> ufl.core.expr.Expr:
        """q = -k grad_x p = -k F^-T grad_X p (S10), in the (r, z) plane, for output."""
        Finv_T = ufl.inv(ufl.as_matrix([[F[0, 0], F[0, 1]], [F[1, 0], F[1, 1]]])).T
        return -self.permeability * Finv_T * in_plane_gradient(p)

    def mass_balance(self, F, F_old, p, q, X) -> ufl.core.expr.Expr:
        """Cell integrand of the pulled-back (S9) with backward Euler (multiply by dx)."""
        J, J_old = ufl.det(F), ufl.det(F_old)
        return ((J - J_old) / self.dt * q - ufl.dot(self.reference_flux(F, p), in_plane_gradient(q))) * radius(X)

    def nitsche_pressure(self, F, p, q, target, weight, penalty, N, X) -> ufl.core.expr.Expr:
        """Facet integrand imposing p = target where weight = 1 (symmetric Nitsche, penalty
        gamma k / h given as `penalty`); where weight = 0 the outward flux vanishes. With q = 1
        (a number) it is the outward flux through the boundary that the discrete balance sees."""
        Q = self.reference_flux(F, p)
        grad_q = in_plane_gradient(q) if isinstance(q, ufl.core.expr.Expr) else ufl.as_vector([0.0, 0.0])
        Q_test = -self.permeability * ufl.det(F) * inverse_right_cauchy_green_in_plane(F) * grad_q
        N2 = ufl.as_vector([N[0], N[1]])
        flux_out = ufl.dot(Q, N2)
        # -int (K grad p . n) q = +int (Q . N) q;  -int (K grad q . n)(p - g) = +int (Q_q . N)(p - g)
        return weight * (flux_out * q + ufl.dot(Q_test, N2) * (p - target) + penalty * (p - target) * q) * radius(X)


def total_first_piola(solid_first_piola, F, p) -> ufl.core.expr.Expr:
    """(S8): the mixture's first Piola stress, P_s - p J F^-T."""
    return solid_first_piola - p * ufl.det(F) * ufl.inv(F).T
