"""Cortical tension: a constant isotropic tension gamma in the cell's surface (not in the spec).

The cortex under the membrane carries a tension that the spec's bulk models (S4)-(S10) leave
out. Its energy is gamma times the current surface area; in axisymmetry (2 pi dropped) the
current area per unit reference arc length is r |F2 T|, with r = R + u_r the current radius
(the hoop stretch r/R times the weight R), T the unit tangent of the reference boundary and F2
the in-plane (r, z) block of F, so F2 T is the stretched tangent. The first variation of this
energy is the Laplace pressure 2 gamma H on the current surface; UFL's derivative gives it and
its exact tangent (the rotating normal and the change of curvature), as for the suction.
"""

from __future__ import annotations

import ufl

from forms.kinematics import current_position


def current_area_density(u, X, N) -> ufl.core.expr.Expr:
    """r |F2 T|: the current surface area per reference arc length (multiply by ds, not R ds:
    r already carries the axisymmetric weight)."""
    tangent = ufl.as_vector([-N[1], N[0]])  # its sign does not matter: only |F2 T| enters
    stretched = tangent + ufl.grad(u) * tangent  # F2 T
    return current_position(u, X)[0] * ufl.sqrt(ufl.dot(stretched, stretched))


def surface_energy(tension, u, X, N) -> ufl.core.expr.Expr:
    """gamma r |F2 T| per reference arc length: gamma in units of G Rp."""
    return tension * current_area_density(u, X, N)


def free_sphere_stretch(energy, inverse_bulk: float, tension: float, radius: float) -> float:
    """The homogeneous stretch l of a free sphere under the tension alone (floats): the Laplace
    pressure 2 gamma / (l Rc) equals -U'(l^3), so (S4) gives kappa (1 - l^3) = 2 gamma / (l Rc).
    The root nearest 1 (the branch continued from gamma = 0); l = 1 if incompressible. `energy`
    is a forms.neo_hookean.VolumetricEnergy. Raises ValueError if the tension crushes the sphere
    ((S4)'s pressure is bounded by kappa: no root for 2 gamma / (kappa Rc) > 0.47)."""
    if inverse_bulk == 0 or tension == 0:
        return 1.0

    def imbalance(stretch):
        return energy.pressure(stretch**3, inverse_bulk) - 2 * tension / (stretch * radius)

    grid = [1.0 - 0.005 * k for k in range(200)]
    for upper, lower in zip(grid, grid[1:]):
        if imbalance(lower) >= 0:
            return _bisect(imbalance, lower, upper)
    raise ValueError(f"a surface tension of {tension:g} G Rp crushes the sphere of radius {radius:g} Rp: "
                     "no homogeneous equilibrium with l > 0.005")


def _bisect(f, lower: float, upper: float) -> float:
    """The root of f in [lower, upper] with f(lower) >= 0 > f(upper), to round-off."""
    for _ in range(60):
        middle = 0.5 * (lower + upper)
        lower, upper = (middle, upper) if f(middle) >= 0 else (lower, middle)
    return 0.5 * (lower + upper)
