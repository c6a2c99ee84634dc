"""The fit itself: one or more least-squares passes over the models, and the check by a solve at
the answer."""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
from mpi4py import MPI

from aspiration.model.config import FitParameter, Scene
from aspiration.studies.fit.data import Measured
from aspiration.studies.fit.least_squares import Pass, _at_bound, least_squares_pass
from aspiration.studies.fit.models import CreepModel, ElasticModel, Solves, _with_material

log = logging.getLogger("aspiration")

# The time-rescaling error a fit accepts, by the parameter shift it causes to first order: a
# quarter of the standard error (a bias that adds at most 6% to the mean squared error), or 0.3%
# (below what refining the example's mesh to the default changes: 0.1% in E and beta, 0.7% in
# lambda, docs/fitting.md).
RESCALING_TOLERANCE = (0.25, 3e-3)
MAX_PASSES = 3  # least-squares passes, the anchor lambda moving to the fit after each
# the states a fit's solves must resolve on the fine mouth band: up to the largest measured L and
# this fraction beyond (the residuals of a fit are a few % of L; a solve past that is never read at the answer)
NEEDED_MARGIN = 0.1


# -- the fit ----------------------------------------------------------------------------------
@dataclass
class FitResult:
    scene: Scene
    data: Measured
    fit: Pass
    model: object
    check: dict
    passes: int
    solves: int
    solve_seconds: float
    mouth_band_over_Rp: float  # of the mesh every solve of the fit ran on (Solves may widen it)
    wall_seconds: float
    warnings: list[dict] = field(default_factory=list)  # {message, count}: what the solves warned about

    @property
    def limit(self) -> str | None:
        """Why the answer is not a free minimum, in one phrase; None if it is one."""
        if not self.fit.converged:
            return f"the least squares did not converge ({self.fit.message})"
        for name, p in self.scene.fit.parameters.fitted.items():
            value = self.fit.values[name]
            if _at_bound(value, p.bounds):
                return f"{name} = {value:.5g} is at its bound: widen fit.parameters.{name}.bounds"
        lowest = getattr(self.model, "lowest_E", None)  # elastic fits: where the continuation's reach ends
        E = self.fit.values.get("youngs_modulus_Pa")
        if lowest is not None and E <= lowest * (1 + 1e-6):
            return (
                f"youngs_modulus_Pa = {E:.5g} is the lowest E the continuation over dp/E covers (it stopped at "
                f"dp/E = {self.model.s_range[1]:.4g}): a softer cell would need a larger aspiration than the "
                "solver reached"
            )
        return None

    @property
    def status(self) -> str:
        return "converged" if self.limit is None else "not converged" if not self.fit.converged else "limited"


def fit_scene(scene: Scene, data: Measured, comm: MPI.Comm = MPI.COMM_WORLD) -> FitResult:
    """The fit; its warnings are counted in the result and repeated at the end."""
    from aspiration.io.logs import WarningTally

    tally = WarningTally()
    try:
        with tally:
            result = _fit(scene, data, comm)
        result.warnings = tally.as_list()
        return result
    finally:
        tally.repeat("the fit")


def _fit(scene: Scene, data: Measured, comm: MPI.Comm) -> FitResult:
    start = time.perf_counter()
    fitted, material = scene.fit.parameters.fitted, scene.material
    fixed = {
        n: getattr(material, n)
        for n in ("youngs_modulus_Pa", "beta", "relaxation_time_s")
        if n not in fitted and hasattr(material, n)
    }
    initial = {n: p.initial for n, p in fitted.items()}
    target = data.length_um / scene.pipette.inner_radius_um
    solves = Solves(scene, comm, needed_length=(1 + NEEDED_MARGIN) * target.max())
    fit_once = _fit_elastic if data.kind == "equilibria" else _fit_creep
    while True:
        first = len(solves.bands)
        outcome, model, check, passes = fit_once(scene, data, solves, fitted, fixed, initial, target)
        if len(set(solves.bands[first:])) == 1:
            break
        log.info("the fit repeats with every solve on the %g Rp mouth band", solves.band_over_Rp)
    return FitResult(
        scene,
        data,
        outcome,
        model,
        check,
        passes,
        solves.count,
        solves.seconds,
        solves.band_over_Rp,
        time.perf_counter() - start,
    )


def _fit_elastic(scene, data, solves, fitted, fixed, initial, target):
    model = ElasticModel(scene, data, solves, fitted["youngs_modulus_Pa"].bounds)
    bounds = fitted["youngs_modulus_Pa"].bounds
    if model.lowest_E > bounds[0]:  # the continuation did not reach the largest dp / lower bound
        log.info(
            "the search for youngs_modulus_Pa stays above %.4g Pa, the lowest E the continuation covers "
            "(its lower bound is %.4g Pa)",
            model.lowest_E,
            bounds[0],
        )
        fitted = {
            "youngs_modulus_Pa": FitParameter.model_construct(
                initial=initial["youngs_modulus_Pa"], bounds=[model.lowest_E, bounds[1]]
            )
        }
    outcome = least_squares_pass(model, target, fitted, fixed, initial, scene.fit, scene.pipette.inner_radius_um)
    return outcome, model, _check_elastic(scene, data, solves, model, outcome), 1


def _check_elastic(scene, data, solves, model, outcome) -> dict:
    """A direct solve at the fitted E (seated at the real tare) against the continuation."""
    E = outcome.values["youngs_modulus_Pa"]
    pressures = sorted(set(map(float, data.x[data.x > scene.loading.tare_pressure_Pa])))
    if not pressures:
        return {}
    variant = _with_material(scene, youngs_modulus_Pa=E)
    variant = variant.model_copy(update={"loading": scene.loading.model_copy(update={"pressures_Pa": pressures})})
    states, _ = solves.states(variant)
    direct = np.array([s.length for s in states if s.requested][1:])
    interpolated = model.lengths(outcome.values, np.array(pressures[: len(direct)]))
    error = float(np.max(np.abs(direct - interpolated))) if len(direct) else math.nan
    return {
        "what": "a direct solve at the fitted E, seated at the real tare, against the continuation over dp/E",
        "max_error_um": error * scene.pipette.inner_radius_um,
        "points": len(direct),
        "dp_over_E_range": [float(v) for v in model.s_range],
        "lowest_youngs_modulus_Pa": model.lowest_E,
    }


def _fit_creep(scene, data, solves, fitted, fixed, initial, target):
    lam_fitted = "relaxation_time_s" in fitted
    anchor = initial["relaxation_time_s"] if lam_fitted else fixed["relaxation_time_s"]
    lowest = fitted["relaxation_time_s"].bounds[0] if lam_fitted else anchor
    bounds = {n: p.bounds for n, p in fitted.items()}
    cache: dict = {}
    start, passes = initial, 0
    while True:
        passes += 1
        model = CreepModel(scene, data, solves, anchor, lowest, scene.fit.derivative_step, bounds, cache)
        outcome = least_squares_pass(model, target, fitted, fixed, start, scene.fit, scene.pipette.inner_radius_um)
        check = _check_creep(scene, data, solves, model, outcome, cache, lowest, bounds)
        if not lam_fitted or check["accepted"] or passes == MAX_PASSES:
            return outcome, model, check, passes
        log.info(
            "time rescaling error %.3g um would shift the parameters by %s: the anchor moves to lambda = %.5g s "
            "and the fit repeats",
            check["max_error_um"],
            ", ".join(f"{v:+.3g}" for v in check["parameter_shift"].values()),
            outcome.values["relaxation_time_s"],
        )
        anchor, start = outcome.values["relaxation_time_s"], outcome.values


def _check_creep(scene, data, solves, model, outcome, cache, lowest, bounds) -> dict:
    """The curve solved with the ramp at the fitted lambda (exact: no rescaling) against the fit,
    and the parameter shift its difference d would cause, -(J^T J)^-1 J^T d (one Gauss-Newton
    step). The solve is also the first of the next pass, if there is one (same cache)."""
    values = outcome.values
    lam = values["relaxation_time_s"]
    exact = CreepModel(scene, data, solves, lam, lowest, scene.fit.derivative_step, bounds, cache)
    difference = exact.lengths(values) - model.lengths(values)
    shift = -np.linalg.pinv(outcome.jacobian) @ np.nan_to_num(difference)
    names = list(outcome.stderr)
    of_stderr, relative = RESCALING_TOLERANCE
    allowed = [max(of_stderr * outcome.stderr[n], relative * abs(values[n])) for n in names]
    return {
        "what": "a solve with the ramp at the fitted lambda (no rescaling) against the fitted curve",
        "anchor_relaxation_time_s": model.anchor_s,
        "ramp_over_relaxation_time": scene.loading.protocol[0].over_s / lam,
        "max_error_um": float(np.nanmax(np.abs(difference))) * scene.pipette.inner_radius_um,
        "parameter_shift": dict(zip(names, map(float, shift))),
        "accepted": bool(np.all(np.abs(shift) <= allowed)),
    }
