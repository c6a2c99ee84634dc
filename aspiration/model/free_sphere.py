"""The free sphere under cortical tension alone: the closed form behind the seating start of a
tense cell, the up-front check of the tension, and its verification test (floats only)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from aspiration.model.config import Scene


def free_sphere_stretch_of(scene: Scene) -> float:
    """The stretch l of the scene's cell, free, under its cortical tension alone."""
    from aspiration.model.scales import Scales
    from aspiration.model.wall import cell_radius
    from forms.solid import VOLUMETRIC_ENERGIES

    material, scales = scene.material, Scales.of(scene)
    return free_sphere_stretch(
        VOLUMETRIC_ENERGIES[material.volumetric],
        material.inverse_bulk_over_shear,
        scales.tension(material.cortical_tension_N_per_m),
        cell_radius(scene),
    )


def free_sphere_stretch(energy, inverse_bulk: float, tension: float, radius: float) -> float:
    """The homogeneous stretch l of a free sphere under the tension alone (floats): the Laplace
    pressure 2 gamma / (l Rc) equals -U'(l^3), so (S4) gives kappa (1 - l^3) = 2 gamma / (l Rc).
    The root nearest 1 (the branch continued from gamma = 0); l = 1 if incompressible. `energy`
    is a forms.solid.VolumetricEnergy. Raises ValueError if the tension crushes the sphere
    ((S4)'s pressure is bounded by kappa: no root for 2 gamma / (kappa Rc) > 0.47)."""
    if inverse_bulk == 0 or tension == 0:
        return 1.0

    def imbalance(stretch):
        return energy.pressure(stretch**3, inverse_bulk) - 2 * tension / (stretch * radius)

    grid = [1.0 - 0.005 * k for k in range(200)]
    for upper, lower in zip(grid, grid[1:]):
        if imbalance(lower) >= 0:
            return _bisect(imbalance, lower, upper)
    raise ValueError(
        f"a surface tension of {tension:g} G Rp crushes the sphere of radius {radius:g} Rp: "
        "no homogeneous equilibrium with l > 0.005"
    )


def _bisect(f, lower: float, upper: float) -> float:
    """The root of f in [lower, upper] with f(lower) >= 0 > f(upper), to round-off."""
    for _ in range(60):
        middle = 0.5 * (lower + upper)
        lower, upper = (middle, upper) if f(middle) >= 0 else (lower, middle)
    return 0.5 * (lower + upper)
