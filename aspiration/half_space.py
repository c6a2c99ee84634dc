"""The classic half-space formulas the labs use today, (S1) and (S2), for comparison."""

from __future__ import annotations

import math

import numpy as np

WALL_FACTOR = 2.1  # Phi in (S1)-(S2)
# Average normal adult chondrocyte, spec §1 (Sato standard linear solid fit)
AVERAGE_CELL = {"k1_Pa": 240.0, "k2_Pa": 160.0, "tau_s": 33.0}


def sato_length_over_Rp(time_s, pressure_Pa: float, k1_Pa: float, k2_Pa: float, tau_s: float,
                        wall_factor: float = WALL_FACTOR) -> np.ndarray:
    """(S1): L/Rp = Phi dp / (pi k1) (1 - k2 / (k1 + k2) exp(-t / tau))."""
    t = np.asarray(time_s, dtype=float)
    return wall_factor * pressure_Pa / (math.pi * k1_Pa) * (1 - k2_Pa / (k1_Pa + k2_Pa) * np.exp(-t / tau_s))


def theret_length_over_Rp(pressure_Pa, youngs_modulus_Pa: float, wall_factor: float = WALL_FACTOR) -> np.ndarray:
    """(S2): L/Rp = 3 Phi dp / (2 pi E)."""
    return 3 * wall_factor * np.asarray(pressure_Pa, dtype=float) / (2 * math.pi * youngs_modulus_Pa)
