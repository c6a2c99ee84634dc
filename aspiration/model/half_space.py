"""The classic half-space formulas the labs use today, (S1) and (S2), for comparison."""

from __future__ import annotations

import math

import numpy as np

WALL_FACTOR = 2.1  # Phi in (S1)-(S2)
THERET_SLOPE = 3 * WALL_FACTOR / (2 * math.pi)  # (S2): L/Rp = THERET_SLOPE dp / E
# Average normal adult chondrocyte, docs/model.md §1 (Sato standard linear solid fit)
AVERAGE_CELL = {"k1_Pa": 240.0, "k2_Pa": 160.0, "tau_s": 33.0}


def sato_length_over_Rp(
    time_s, pressure_Pa: float, k1_Pa: float, k2_Pa: float, tau_s: float, wall_factor: float = WALL_FACTOR
) -> np.ndarray:
    """(S1): L/Rp = Phi dp / (pi k1) (1 - k2 / (k1 + k2) exp(-t / tau))."""
    t = np.asarray(time_s, dtype=float)
    return wall_factor * pressure_Pa / (math.pi * k1_Pa) * (1 - k2_Pa / (k1_Pa + k2_Pa) * np.exp(-t / tau_s))


def theret_length_over_Rp(pressure_Pa, youngs_modulus_Pa: float, wall_factor: float = WALL_FACTOR) -> np.ndarray:
    """(S2): L/Rp = 3 Phi dp / (2 pi E)."""
    return 3 * wall_factor * np.asarray(pressure_Pa, dtype=float) / (2 * math.pi * youngs_modulus_Pa)


def theret_modulus_Pa(pressure_Pa: float, length_over_Rp: float) -> float:
    """(S2) solved for E: the Young's modulus at which suction pressure_Pa draws length_over_Rp."""
    return THERET_SLOPE * pressure_Pa / length_over_Rp


RAMP_PIECES = 64  # a ramp enters the superposition as this many small steps


def sato_history_length_over_Rp(
    time_s, history_s, history_Pa, k1_Pa: float, k2_Pa: float, tau_s: float, wall_factor: float = WALL_FACTOR
) -> np.ndarray:
    """(S1) for a suction history by superposition (the standard linear solid is linear): L/Rp
    = Phi / pi sum_i dp_i J(t - t_i), with the creep compliance J of (S1). The history is piecewise
    linear through (history_s, history_Pa), L measured from its first suction; a ramp is cut
    into RAMP_PIECES steps at the middles of its pieces, a zero-length segment is a step."""
    t = np.asarray(time_s, dtype=float)
    steps_t, steps_dp = [], []
    for t0, t1, p0, p1 in zip(history_s[:-1], history_s[1:], history_Pa[:-1], history_Pa[1:]):
        if p1 == p0:
            continue
        pieces = 1 if t1 == t0 else RAMP_PIECES
        steps_t += list(t0 + (np.arange(pieces) + 0.5) * (t1 - t0) / pieces)
        steps_dp += [(p1 - p0) / pieces] * pieces
    if not steps_t:
        return np.zeros_like(t)
    elapsed = t[:, None] - np.array(steps_t)[None, :]
    compliance = np.where(
        elapsed >= 0, (1 - k2_Pa / (k1_Pa + k2_Pa) * np.exp(-np.maximum(elapsed, 0) / tau_s)) / k1_Pa, 0.0
    )
    return wall_factor / math.pi * compliance @ np.array(steps_dp)


def standard_linear_solid(youngs_modulus_Pa: float, beta: float, relaxation_time_s: float) -> dict:
    """(S1)'s k1, k2, tau of the viscoelastic model (S6)-(S7) (docs/model.md §1): E = 3 k1 / 2,
    beta = k2 / k1, lambda = tau k1 / (k1 + k2)."""
    k1 = 2 * youngs_modulus_Pa / 3
    return {"k1_Pa": k1, "k2_Pa": beta * k1, "tau_s": relaxation_time_s * (1 + beta)}


def viscoelastic_parameters(k1_Pa: float, k2_Pa: float, tau_s: float) -> dict:
    """The viscoelastic model's E, beta, lambda from (S1)'s k1, k2, tau: standard_linear_solid
    inverted."""
    return {
        "youngs_modulus_Pa": 1.5 * k1_Pa,
        "beta": k2_Pa / k1_Pa,
        "relaxation_time_s": tau_s * k1_Pa / (k1_Pa + k2_Pa),
    }
