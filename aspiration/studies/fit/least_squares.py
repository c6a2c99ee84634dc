"""Bounded least squares on L, standard errors and the scatter."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from aspiration.model.config import FitParameter
from aspiration.studies.fit.data import FitFailed

log = logging.getLogger("aspiration")


# -- least squares ----------------------------------------------------------------------------
@dataclass
class Pass:
    values: dict[str, float]
    stderr: dict[str, float]
    residuals: np.ndarray  # L/Rp, model - data
    jacobian: np.ndarray
    evaluations: int
    converged: bool
    message: str


def least_squares_pass(
    model,
    target: np.ndarray,
    fitted: dict[str, FitParameter],
    fixed: dict[str, float],
    start: dict[str, float],
    settings,
    rp_um: float,
) -> Pass:
    """Bounded trust-region least squares (scipy's trf, which backs off from undefined points);
    target and residuals in L/Rp, logged in um (rp_um)."""
    from scipy.optimize import least_squares

    names = list(fitted)
    lower = np.array([fitted[n].bounds[0] for n in names])
    upper = np.array([fitted[n].bounds[1] for n in names])

    def values(x):
        return {**fixed, **dict(zip(names, map(float, x)))}

    def residuals(x):
        r = model.lengths(values(x)) - target
        log.info(
            "  %s: rms %.4g um",
            ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, x)),
            rp_um * math.sqrt(np.mean(r**2)) if np.all(np.isfinite(r)) else math.nan,
        )
        return r

    x0 = np.clip([start[n] for n in names], lower, upper)
    try:
        result = least_squares(
            residuals,
            x0,
            jac=lambda x: model.jacobian(values(x), names),
            bounds=(lower, upper),
            method="trf",
            x_scale="jac",
            xtol=settings.tolerance,
            ftol=settings.tolerance,
            max_nfev=settings.max_evaluations,
        )
    except ValueError as exc:
        if "not finite" not in str(exc):
            raise
        raise FitFailed(
            "the model is undefined at the initial values (a solve did not reach the data's lengths): "
            "start closer, e.g. from the (S1)/(S2) estimates"
        ) from None
    stderr = standard_errors(result.jac, result.fun)
    return Pass(
        values(result.x),
        dict(zip(names, stderr)),
        result.fun,
        result.jac,
        result.nfev,
        result.status > 0,
        result.message,
    )


def standard_errors(jacobian: np.ndarray, residuals: np.ndarray) -> np.ndarray:
    """sqrt(diag(sigma^2 (J^T J)^-1)), sigma^2 = |r|^2 / (n - p)."""
    n, p = jacobian.shape
    sigma2 = float(residuals @ residuals) / max(n - p, 1)
    return np.sqrt(np.clip(np.diag(sigma2 * np.linalg.pinv(jacobian.T @ jacobian)), 0.0, None))


def scatter(residuals: np.ndarray, parameters: int) -> float:
    return math.sqrt(float(residuals @ residuals) / max(len(residuals) - parameters, 1))


def _at_bound(value: float, bounds: list[float]) -> bool:
    lower, upper = bounds
    return bool(min(value - lower, upper - value) <= 1e-6 * (upper - lower))
