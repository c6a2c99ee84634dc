"""The half-space estimates (S1) and (S2) a fit is reported beside."""

from __future__ import annotations

import logging
import math

import numpy as np

from aspiration.model.config import Scene
from aspiration.model.half_space import WALL_FACTOR, sato_length_over_Rp, theret_modulus_Pa, viscoelastic_parameters
from aspiration.studies.fit.data import Measured

log = logging.getLogger("aspiration")


# -- the classic half-space estimates (S1), (S2) ----------------------------------------------
def creep_step_Pa(scene: Scene) -> float:
    """dp of (S1): the first ramp's change of suction from the tare, from which L is measured."""
    return scene.loading.protocol[0].ramp_to_Pa - scene.loading.tare_pressure_Pa


def classic_estimates(scene: Scene, data: Measured) -> dict:
    Rp = scene.pipette.inner_radius_um
    L = data.length_um / Rp
    if data.kind == "equilibria":
        dp = data.x - scene.loading.tare_pressure_Pa  # L is measured from the tare
        slope = float(dp @ L / (dp @ dp))
        E = theret_modulus_Pa(1.0, slope)  # slope: L/Rp per Pa
        return {"theret": {"what": "(S2) through the origin, dp counted from the tare", "youngs_modulus_Pa": E}}
    step = creep_step_Pa(scene)
    classic = {
        "theret": {
            "what": "(S2) at the last length, dp the step above the tare",
            "youngs_modulus_Pa": theret_modulus_Pa(step, L[-1]) if L[-1] > 0 else None,
        }
    }
    if len(L) > 3:  # three parameters and a scatter
        classic["sato"] = _sato_fit(data.x, L, step)
    return classic


def _sato_fit(t: np.ndarray, L: np.ndarray, step_Pa: float) -> dict:
    """(S1) by least squares, t from the start of the step; with the standard-linear-solid
    equivalents: E = 3 k1 / 2, beta = k2 / k1, lambda = tau k1 / (k1 + k2) (creep time
    tau = lambda (1 + beta))."""
    from scipy.optimize import least_squares

    scale = WALL_FACTOR * step_Pa / math.pi
    k1 = scale / max(L[-1], 1e-12)
    k12 = scale / max(L[0], 1e-12)
    tau = float(t[np.argmax(L >= L[0] + 0.63 * (L[-1] - L[0]))]) or float(t[-1]) / 3
    x0 = np.log([k1, max(k12 - k1, 0.05 * k1), max(tau, 1e-3)])

    def residuals(x):
        k1, k2, tau = np.exp(x)
        return sato_length_over_Rp(t, step_Pa, k1, k2, tau) - L

    k1, k2, tau = np.exp(least_squares(residuals, x0, method="lm").x)
    return {
        "what": "(S1) fitted to the data, t from the start of the step",
        "k1_Pa": k1,
        "k2_Pa": k2,
        "tau_s": tau,
        **viscoelastic_parameters(k1, k2, tau),
    }


def classic_curve(classic: dict, scene: Scene, data: Measured, x: np.ndarray) -> np.ndarray:
    """L/Rp of the classic fit at x (times or pressures); NaN where there is none."""
    from aspiration.model.half_space import sato_length_over_Rp, theret_length_over_Rp

    if data.kind == "equilibria":
        return theret_length_over_Rp(x - scene.loading.tare_pressure_Pa, classic["theret"]["youngs_modulus_Pa"])
    sato = classic.get("sato")
    if sato is None:
        return np.full_like(x, np.nan, dtype=float)
    return sato_length_over_Rp(x, creep_step_Pa(scene), sato["k1_Pa"], sato["k2_Pa"], sato["tau_s"])
