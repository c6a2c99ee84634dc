"""Nondimensionalisation: lengths by the pipette inner radius Rp, stresses by the shear modulus G.

Units live only at the edges (config and outputs); everything in between is nondimensional.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from aspiration.model.config import Scene


@dataclass(frozen=True)
class Scales:
    length_um: float  # Rp
    stress_Pa: float  # G
    youngs_over_shear: float  # E / G = 2 (1 + nu)

    @classmethod
    def of(cls, scene: Scene) -> Scales:
        nu = scene.material.poissons_ratio
        return cls(scene.pipette.inner_radius_um, scene.material.shear_modulus_Pa, 2 * (1 + nu))

    def length(self, value_um: float) -> float:
        return value_um / self.length_um

    def stress(self, value_Pa: float) -> float:
        return value_Pa / self.stress_Pa

    def to_um(self, length: float) -> float:
        return length * self.length_um

    def to_Pa(self, stress: float) -> float:
        return stress * self.stress_Pa

    def tension(self, value_N_per_m: float) -> float:
        """A surface tension in units of G Rp."""
        return value_N_per_m / (self.stress_Pa * self.length_um * 1e-6)

    def from_E(self, value_over_E: float) -> float:
        """A quantity given in units of E (per Rp where needed), in units of G."""
        return value_over_E * self.youngs_over_shear

    def to_over_E(self, stress: float) -> float:
        return stress / self.youngs_over_shear
