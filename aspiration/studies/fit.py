"""`aspirate fit CONFIG`: material parameters from a measured aspiration curve, by least squares
on L with finite-element solves (docs/fitting.md).

The CSV's columns say what was measured: equilibria (`pressure_Pa,length_um`: a neo-Hookean
cell, E fitted) or creep under one suction step (`time_s,length_um`: a viscoelastic cell, any
of E, beta, lambda). Inside, lengths are L/Rp, suctions s = dp/E and times theta = t/lambda;
units appear in the config, the CSV and fit.json only.

Structure exploited so that a fit costs few solves (each checked by a solve at the answer,
fit.json "check", and in tests/test_fit.py):
(a) Elastic. In units of E the problem depends on s = dp/E alone (nu fixed), so one continuation
    over s, seated at the tare of the stiffest cell allowed, gives the tip displacement g(s) for
    every E: L(dp; E) = g(dp/E) - g(tare/E) (elastic equilibria do not depend on the path).
(b) Viscoelastic. With time in units of lambda the problem depends on t/lambda alone but for the
    ramp: one solve per (E, beta) gives f(theta) for every lambda, and dL/dlambda =
    -f'(theta) t/lambda^2 without another solve. A ramp of duration r acts, to first order, as a
    step at its middle, so f is solved with the ramp r/lambda_a of an anchor lambda_a and read at
    theta = (t - r/2)/lambda + r/(2 lambda_a). A solve with the real ramp at the fitted lambda
    checks it; while the rescaling error would move the parameters by more than a quarter of
    their standard error (or 0.3%), the anchor moves to the fitted lambda and the fit repeats.
"""

from __future__ import annotations

import csv
import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mpi4py import MPI

from aspiration.model.config import ELASTIC_MODELS, FitParameter, Hold, Ramp, Scene, read_text

log = logging.getLogger("aspiration")

COLUMNS = {"creep": ("time_s", "length_um"), "equilibria": ("pressure_Pa", "length_um")}
RESULT_FILES = ("fit.json", "fit.csv", "fit.png")
PER_DECADE = 8  # requested states per decade of dp/E in the elastic continuation (PCHIP in log s)
MIN_INCREMENT = 1e-3  # the smallest dp/E step of the elastic continuation
SATURATION = 50.0  # solves run to 50 (1 + beta) lambda, then flat (on the example L at half that is 2e-6 Rp off)
# The time-rescaling error a fit accepts, by the parameter shift it causes to first order: a
# quarter of the standard error (a bias that adds at most 6% to the mean squared error), or 0.3%
# (below what refining the example's mesh to the default changes: 0.1% in E and beta, 0.7% in
# lambda, docs/fitting.md).
RESCALING_TOLERANCE = (0.25, 3e-3)
MAX_PASSES = 3  # least-squares passes, the anchor lambda moving to the fit after each
MAX_DATA_BYTES = 64 << 20  # a measured curve is kilobytes; past this it is not one


class DataError(ValueError):
    """A data file that cannot be fitted; str() is one line."""


class FitFailed(RuntimeError):
    """The fit could not be carried out; str() is one line."""


# -- data -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Measured:
    kind: str  # "creep" or "equilibria"
    x: np.ndarray  # time_s or pressure_Pa
    length_um: np.ndarray
    source: str

    @property
    def x_name(self) -> str:
        return COLUMNS[self.kind][0]


def read_data(path: Path) -> Measured:
    """The CSV as numbers, with one line naming the row and the fix for anything unusable.
    Lines starting with '#' are comments."""
    text = read_text(
        path,
        MAX_DATA_BYTES,
        DataError,
        missing="no such file (fit.data: a relative path is relative to the config file's folder)",
    )
    lines = [
        (n, line) for n, line in enumerate(text.splitlines(), 1) if line.strip() and not line.lstrip().startswith("#")
    ]
    if not lines:
        raise DataError(
            f"{path}: empty file: give a header time_s,length_um (creep) or pressure_Pa,length_um "
            "(equilibria), then one row per point"
        )
    names = [c.strip() for c in next(csv.reader([lines[0][1]]))]
    kind = _kind(names, path)
    if len(lines) == 1:
        raise DataError(f"{path}: no rows below the header '{lines[0][1].strip()}': give one row per point")
    wanted = [names.index(c) for c in COLUMNS[kind]]
    table = np.array([_row(path, n, line, names, wanted) for n, line in lines[1:]])
    data = Measured(kind, table[:, 0], table[:, 1], str(path))
    _check_rows(data, [n for n, _ in lines[1:]])
    return data


def _kind(names: list[str], path: Path) -> str:
    found = [kind for kind, columns in COLUMNS.items() if all(c in names for c in columns)]
    if len(found) == 1:
        return found[0]
    if found:
        raise DataError(
            f"{path}: has both time_s and pressure_Pa columns: keep time_s (creep) or pressure_Pa (equilibria)"
        )
    raise DataError(
        f"{path}: missing columns: need time_s,length_um (creep) or pressure_Pa,length_um "
        f"(equilibria); the header has {','.join(names)}"
    )


def _row(path: Path, number: int, line: str, names: list[str], wanted: list[int]) -> list[float]:
    fields = next(csv.reader([line]))
    if len(fields) != len(names):
        raise DataError(f"{path} line {number}: {len(fields)} values for {len(names)} columns ({','.join(names)})")
    values = []
    for i in wanted:
        raw = fields[i].strip()
        try:
            value = float(raw)
        except ValueError:
            raise DataError(f"{path} line {number}: {names[i]} = {raw!r} is not a number") from None
        if not math.isfinite(value):
            raise DataError(f"{path} line {number}: {names[i]} = {raw} must be a finite number")
        values.append(value)
    return values


def _check_rows(data: Measured, numbers: list[int]) -> None:
    where = lambda i: f"{data.source} line {numbers[i]}"  # noqa: E731
    for i, L in enumerate(data.length_um):
        if L < 0:
            raise DataError(
                f"{where(i)}: length_um = {L:g} is negative: L is measured from the tare state "
                "(drop the row or shift the lengths)"
            )
    if data.kind == "equilibria":
        for i, p in enumerate(data.x):
            if p <= 0:
                raise DataError(f"{where(i)}: pressure_Pa = {p:g} must be > 0 (suction below the bath)")
        return
    for i, t in enumerate(data.x):
        if t < 0:
            raise DataError(f"{where(i)}: time_s = {t:g} is negative: time 0 is the start of the suction ramp")
        if i and t <= data.x[i - 1]:
            raise DataError(
                f"{where(i)}: time_s = {t:g} does not increase (the row before has {data.x[i - 1]:g}): "
                "give the rows in time order, each time once"
            )


def check_data(data: Measured, scene: Scene) -> None:
    """What a valid CSV must also agree with in the scene."""
    model, fitted = scene.material.model, scene.fit.parameters.fitted
    if data.kind == "creep" and model != "viscoelastic":
        raise DataError(
            f"fit.data: {data.source} is a creep curve (time_s) but material.model = '{model}' has no "
            "time dependence: use model: viscoelastic with loading.protocol"
        )
    if data.kind == "equilibria" and model not in ELASTIC_MODELS:
        raise DataError(
            f"fit.data: {data.source} holds equilibria (pressure_Pa) but material.model = '{model}': "
            "use model: neo-hookean or mooney-rivlin, or a time_s,length_um creep curve"
        )
    if len(data.x) <= len(fitted):
        raise DataError(
            f"fit.data: {data.source} has {len(data.x)} rows for {len(fitted)} parameters: "
            "give more rows than parameters (the scatter needs at least one left over)"
        )
    if data.kind == "creep" and data.x[-1] > scene.loading.duration_s * (1 + 1e-12):
        raise DataError(
            f"fit.data: time_s = {data.x[-1]:g} in {data.source} is after the end of loading.protocol "
            f"({scene.loading.duration_s:g} s): lengthen the hold"
        )
    tare = scene.loading.tare_pressure_Pa
    if data.kind == "equilibria" and data.x.min() < tare:
        raise DataError(
            f"fit.data: pressure_Pa = {data.x.min():g} in {data.source} is below loading.tare_pressure_Pa "
            f"= {tare:g}: L is measured from the tare state"
        )


def data_path(config: Path, scene: Scene) -> Path:
    """fit.data, relative to the folder of the config file (the two travel together)."""
    path = Path(scene.fit.data).expanduser()
    return path if path.is_absolute() else config.parent / path


# -- finite-element solves --------------------------------------------------------------------
class Solves:
    """Solves of scene variants on one mesh (the fit changes the material and loading only),
    counted and timed. Nothing is written: the states come back in memory."""

    def __init__(self, scene: Scene, comm: MPI.Comm):
        from aspiration.model.geometry import build_geometry

        self.geometry = build_geometry(scene, comm)
        self.count, self.seconds = 0, 0.0
        self.stop_reason: str | None = None  # why the last solve stopped before its loading ended

    def states(self, scene: Scene, stop_length: float = math.inf) -> tuple[list, bool]:
        """The converged states, and whether the loading was completed. A solve stops early when
        it fails or when L passes stop_length (beyond it the data have no use for the curve)."""
        from aspiration.api import Simulation, StopSolve

        start = time.perf_counter()
        simulation = Simulation(scene, geometry=self.geometry)
        simulation.equilibrium.warned_penetration = self.count > 0  # the penetration warning once per fit

        def on_state(state):
            if state.length > stop_length:
                raise StopSolve(f"L/Rp = {state.length:.3f}, past what the data can use")

        solution = simulation.solve(on_state)
        if solution.status == "interrupted":
            raise KeyboardInterrupt(solution.message)
        self.stop_reason = solution.message if solution.status == "failed" else None  # the caller says what it means
        if solution.status == "stopped":
            log.debug("  solve stopped at %s", solution.message)
        self.count += 1
        self.seconds += time.perf_counter() - start
        return solution.states, solution.completed


def _overshoot_length(data: Measured, scene: Scene) -> float:
    """L/Rp past which no parameters within the bounds can be near the data."""
    return 2 * data.length_um.max() / scene.pipette.inner_radius_um + 0.1


def _with_material(scene: Scene, **material) -> Scene:
    """A scene variant without re-validation: beta = 0 (no Maxwell mode) is a valid fit value."""
    return scene.model_copy(
        update={
            "material": scene.material.model_copy(update=material),
            "fit": None,
            "output": scene.output.model_copy(update={"fields": False, "times_s": None}),
        }
    )


# -- (a) elastic: one continuation over dp/E --------------------------------------------------
class ElasticModel:
    """L(dp; E) = g(dp/E) - g(tare/E), g from one continuation over s = dp/E (see the module)."""

    def __init__(self, scene: Scene, data: Measured, solves: Solves, bounds: list[float]):
        from scipy.interpolate import PchipInterpolator

        from aspiration.model.scales import Scales

        lowest, highest = bounds
        self.pressures, self.tare = data.x, scene.loading.tare_pressure_Pa
        s0, s_max = self.tare / highest, data.x.max() / lowest
        grid = np.geomspace(s0, s_max, max(2, math.ceil(PER_DECADE * math.log10(s_max / s0)) + 1))[1:]
        # at E = highest, the tare is the smallest tare/E any E in the bounds has
        variant = _with_material(scene, youngs_modulus_Pa=highest)
        # near a limit point the continuation can crawl for thousands of states: the fit stops
        # at steps of 1e-3 E instead and uses the curve up to there
        stepping = scene.solver.stepping.model_copy(
            update={"min_increment": max(scene.solver.stepping.min_increment, MIN_INCREMENT)}
        )
        variant = variant.model_copy(
            update={
                "loading": scene.loading.model_copy(update={"pressures_Pa": [float(s * highest) for s in grid]}),
                "solver": scene.solver.model_copy(update={"stepping": stepping}),
            }
        )
        states, _ = solves.states(variant, _overshoot_length(data, scene))
        if len(states) < 3:
            raise FitFailed(f"the continuation over dp/E stopped after {len(states)} states: see the log")
        scales = Scales.of(variant)
        s = np.array([scales.to_over_E(st.suction) for st in states])
        self.s_range = (s[0], s[-1])
        self._g = PchipInterpolator(np.log(s), np.array([st.length for st in states]))
        # below this E the largest suction needs s beyond the continuation
        self.lowest_E = max(lowest, data.x.max() / s[-1] * (1 + 1e-9))
        ended = f"where it stopped ({solves.stop_reason})" if solves.stop_reason else "as planned"
        log.info(
            "continuation over dp/E: %d states from %.4g to %.4g, %s; it covers E >= %.4g Pa",
            len(states),
            s[0],
            s[-1],
            ended,
            self.lowest_E,
        )

    def _g_at(self, s: np.ndarray, derivative: int = 0) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        inside = (s >= self.s_range[0] * (1 - 1e-12)) & (s <= self.s_range[1] * (1 + 1e-12))
        values = self._g(np.log(np.clip(s, *self.s_range)), derivative)
        return np.where(inside, values, np.nan)

    def lengths(self, values: dict, pressures: np.ndarray | None = None) -> np.ndarray:
        E = values["youngs_modulus_Pa"]
        p = self.pressures if pressures is None else pressures
        return self._g_at(p / E) - self._g_at(self.tare / E)

    def jacobian(self, values: dict, names: list[str]) -> np.ndarray:
        """d/dE of g(ln dp - ln E) is -g'(ln s) / E, with g' the slope in ln s."""
        E = values["youngs_modulus_Pa"]
        slope = -(self._g_at(self.pressures / E, 1) - self._g_at(self.tare / E, 1)) / E
        return slope[:, None]


# -- (b) viscoelastic: one solve per (E, beta), any lambda by rescaling time ------------------
@dataclass
class CreepCurve:
    """f(theta): L/Rp against t/lambda from one solve. Flat past a completed solve (the creep has
    settled by then), undefined past an incomplete one."""

    theta: np.ndarray
    length: np.ndarray
    complete: bool
    _spline: object = field(init=False, repr=False)

    def __post_init__(self):
        from scipy.interpolate import PchipInterpolator

        # a step (over_s: 0) is a continuation at theta = 0: keep the last state at each time
        last = np.r_[np.diff(self.theta) > 0, True]
        self.theta, self.length = self.theta[last], self.length[last]
        self._spline = PchipInterpolator(self.theta, self.length) if len(self.theta) > 1 else None

    def __call__(self, theta: np.ndarray, derivative: int = 0) -> np.ndarray:
        if self._spline is None:
            return np.full_like(theta, np.nan)
        end = self.theta[-1]
        values = self._spline(np.clip(theta, 0.0, end), derivative)
        past = theta > end * (1 + 1e-12)
        if derivative:
            values = np.where(past | (theta < 0), 0.0, values)
        return np.where(past & (not self.complete), np.nan, values)


class CreepModel:
    """L(t; E, beta, lambda) = f_{E,beta}((t - r/2)/lambda + r/(2 lambda_a)) (see the module)."""

    def __init__(
        self,
        scene: Scene,
        data: Measured,
        solves: Solves,
        anchor_s: float,
        lowest_relaxation_s: float,
        derivative_step: float,
        bounds: dict[str, list[float]],
        cache: dict,
    ):
        ramp = scene.loading.protocol[0]
        self.scene, self.solves, self.cache = scene, solves, cache
        self.times, self.suction_Pa, self.ramp_s = data.x, ramp.ramp_to_Pa, ramp.over_s
        self.anchor_s, self.ramp_theta = anchor_s, ramp.over_s / anchor_s
        self.longest_theta = self.theta(data.x.max(), lowest_relaxation_s)
        self.stop_length = _overshoot_length(data, scene)
        self.h, self.bounds = derivative_step, bounds

    def theta(self, t, relaxation_s: float):
        """After the ramp, the ramp's middle lines up, but never before the end of the solved
        ramp (for lambda > lambda_a that would read the solved ramp's steep rise); within the
        ramp, the same fraction of it (a ramp short against lambda is nearly elastic)."""
        t = np.asarray(t, dtype=float)
        after = np.maximum((t - self.ramp_s / 2) / relaxation_s + self.ramp_theta / 2, self.ramp_theta)
        if self.ramp_s == 0:
            return after
        return np.where(t < self.ramp_s, self.ramp_theta * t / self.ramp_s, after)

    def theta_rate(self, t, relaxation_s: float):
        """d theta / d lambda."""
        t = np.asarray(t, dtype=float)
        shifted = (t - self.ramp_s / 2) / relaxation_s + self.ramp_theta / 2
        moving = (t >= self.ramp_s) & (shifted > self.ramp_theta)
        return np.where(moving, -(t - self.ramp_s / 2) / relaxation_s**2, 0.0)

    def curve(self, youngs_Pa: float, beta: float) -> CreepCurve:
        key = (float(youngs_Pa), float(beta), self.ramp_theta)
        if key not in self.cache:
            self.cache[key] = self._solve(youngs_Pa, beta)
        return self.cache[key]

    def _solve(self, youngs_Pa: float, beta: float) -> CreepCurve:
        """Time in units of lambda: the FE scene has lambda = 1 s and the ramp r / lambda_a."""
        end = max(min(self.longest_theta, SATURATION * (1 + beta)), 2 * self.ramp_theta, 1e-6)
        protocol = [Ramp(ramp_to_Pa=self.suction_Pa, over_s=self.ramp_theta), Hold(hold_s=end - self.ramp_theta)]
        variant = _with_material(self.scene, youngs_modulus_Pa=youngs_Pa, beta=beta, relaxation_time_s=1.0)
        variant = variant.model_copy(update={"loading": self.scene.loading.model_copy(update={"protocol": protocol})})
        t0 = time.perf_counter()
        states, complete = self.solves.states(variant, self.stop_length)
        ended = (
            f", stopped at {states[-1].time:.4g} lambda ({self.solves.stop_reason})" if self.solves.stop_reason else ""
        )
        log.info(
            "solve %d: E = %.5g Pa, beta = %.5g (ramp %.3g lambda, to %.3g lambda): %d states, %.1f s%s",
            self.solves.count,
            youngs_Pa,
            beta,
            self.ramp_theta,
            end,
            len(states),
            time.perf_counter() - t0,
            ended,
        )
        return CreepCurve(np.array([s.time for s in states]), np.array([s.length for s in states]), complete)

    def lengths(self, values: dict, times: np.ndarray | None = None) -> np.ndarray:
        t = self.times if times is None else times
        curve = self.curve(values["youngs_modulus_Pa"], values["beta"])
        return curve(self.theta(t, values["relaxation_time_s"]))

    def jacobian(self, values: dict, names: list[str]) -> np.ndarray:
        """dL/dlambda from the slope of f; dL/dE and dL/dbeta by one forward difference each."""
        base = self.lengths(values)
        columns = []
        for name in names:
            if name == "relaxation_time_s":
                lam = values[name]
                slope = self.curve(values["youngs_modulus_Pa"], values["beta"])(self.theta(self.times, lam), 1)
                columns.append(slope * self.theta_rate(self.times, lam))
                continue
            scale = values[name] if name == "youngs_modulus_Pa" else max(values[name], 1.0)
            step = self.h * scale
            if values[name] + step > self.bounds[name][1]:
                step = -step  # stay inside the box: the model may not exist beyond it
            shifted = {**values, name: values[name] + step}
            columns.append((self.lengths(shifted) - base) / step)
        return np.column_stack(columns)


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
    solves = Solves(scene, comm)
    if data.kind == "equilibria":
        outcome, model, check, passes = _fit_elastic(scene, data, solves, fitted, fixed, initial, target)
    else:
        outcome, model, check, passes = _fit_creep(scene, data, solves, fitted, fixed, initial, target)
    return FitResult(
        scene, data, outcome, model, check, passes, solves.count, solves.seconds, time.perf_counter() - start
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


# -- the classic half-space estimates (S1), (S2) ----------------------------------------------
def creep_step_Pa(scene: Scene) -> float:
    """dp of (S1): the first ramp's change of suction from the tare, from which L is measured."""
    return scene.loading.protocol[0].ramp_to_Pa - scene.loading.tare_pressure_Pa


def classic_estimates(scene: Scene, data: Measured) -> dict:
    from aspiration.model.half_space import WALL_FACTOR

    Rp = scene.pipette.inner_radius_um
    L = data.length_um / Rp
    if data.kind == "equilibria":
        dp = data.x - scene.loading.tare_pressure_Pa  # L is measured from the tare
        slope = float(dp @ L / (dp @ dp))
        E = 3 * WALL_FACTOR / (2 * math.pi * slope)
        return {"theret": {"what": "(S2) through the origin, dp counted from the tare", "youngs_modulus_Pa": E}}
    step = creep_step_Pa(scene)
    classic = {
        "theret": {
            "what": "(S2) at the last length, dp the step above the tare",
            "youngs_modulus_Pa": 3 * WALL_FACTOR * step / (2 * math.pi * L[-1]) if L[-1] > 0 else None,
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

    from aspiration.model.half_space import WALL_FACTOR, sato_length_over_Rp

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
        "youngs_modulus_Pa": 1.5 * k1,
        "beta": k2 / k1,
        "relaxation_time_s": tau * k1 / (k1 + k2),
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


# -- outputs ----------------------------------------------------------------------------------
def summary(result: FitResult, classic: dict) -> dict:
    from aspiration.io.outputs import versions

    Rp = result.scene.pipette.inner_radius_um
    fit, fitted = result.fit, result.scene.fit.parameters.fitted
    r_um = fit.residuals * Rp
    return {
        "status": result.status,
        "message": result.limit or fit.message,
        "model": result.scene.material.model,
        "data": {"path": result.data.source, "kind": result.data.kind, "points": len(r_um)},
        "parameters": {
            n: {
                "value": fit.values[n],
                "stderr": fit.stderr[n],
                "initial": p.initial,
                "bounds": p.bounds,
                "at_bound": _at_bound(fit.values[n], p.bounds),
            }
            for n, p in fitted.items()
        },
        "fixed": {n: v for n, v in result.scene.material.model_dump().items() if n not in fitted and n != "model"},
        "correlation": _correlation(fit.jacobian),
        "residual": {
            "rms_um": float(np.sqrt(np.mean(r_um**2))),
            "max_abs_um": float(np.max(np.abs(r_um))),
            "sigma_um": scatter(r_um, len(fitted)),
            "sum_of_squares_um2": float(r_um @ r_um),
            "degrees_of_freedom": len(r_um) - len(fitted),
        },
        "classic": classic,
        "check": result.check,
        "warnings": result.warnings,
        "cost": {
            "passes": result.passes,
            "evaluations": fit.evaluations,
            "solves": result.solves,
            "solve_s": result.solve_seconds,
            "wall_time_s": result.wall_seconds,
        },
        "inputs": result.scene.model_dump(mode="json"),
        "versions": versions(),
    }


def _at_bound(value: float, bounds: list[float]) -> bool:
    lower, upper = bounds
    return bool(min(value - lower, upper - value) <= 1e-6 * (upper - lower))


def _correlation(jacobian: np.ndarray) -> list[list[float]]:
    cov = np.linalg.pinv(jacobian.T @ jacobian)
    d = np.sqrt(np.clip(np.diag(cov), 1e-300, None))
    return (cov / np.outer(d, d)).round(6).tolist()


def dense_curve(result: FitResult) -> tuple[np.ndarray, np.ndarray]:
    """The fitted model on a fine grid of the data's range, L/Rp."""
    x = result.data.x
    if result.data.kind == "equilibria":
        grid = np.linspace(result.scene.loading.tare_pressure_Pa, x.max(), 200)
        return grid, result.model.lengths(result.fit.values, grid)
    # from the first measured time: within the ramp the rescaled curve is only approximate
    grid = np.linspace(x.min(), x.max(), 400)
    return grid, result.model.lengths(result.fit.values, grid)


def write_outputs(out: Path, result: FitResult, classic: dict, comm: MPI.Comm) -> None:
    from aspiration.io.outputs import write_json

    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
        _write_csv(out / "fit.csv", result, classic)
        _plot(out / "fit.png", result, classic)
    write_json(out / "fit.json", summary(result, classic), comm)


def _write_csv(path: Path, result: FitResult, classic: dict) -> None:
    Rp, data = result.scene.pipette.inner_radius_um, result.data
    model = (data.length_um / Rp + result.fit.residuals) * Rp
    half_space = classic_curve(classic, result.scene, data, data.x) * Rp
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow([data.x_name, "length_um", "fit_length_um", "residual_um", "half_space_length_um"])
        for row in zip(data.x, data.length_um, model, model - data.length_um, half_space):
            writer.writerow([f"{v:.10g}" for v in row])


def _plot(path: Path, result: FitResult, classic: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    Rp, data = result.scene.pipette.inner_radius_um, result.data
    grid, fitted = dense_curve(result)
    fig, (top, bottom) = plt.subplots(
        2, 1, figsize=(6.4, 5.6), sharex=True, height_ratios=[3, 1], constrained_layout=True
    )
    top.plot(data.x, data.length_um, "o", ms=3, mfc="none", color="0.3", label="data")
    top.plot(grid, fitted * Rp, "-", color="C0", label="finite elements, " + _parameter_label(result))
    half_space = "(S1) Sato" if data.kind == "creep" else "(S2) Theret"
    top.plot(
        grid,
        classic_curve(classic, result.scene, data, grid) * Rp,
        "--",
        color="C1",
        label=f"half space {half_space}, " + _classic_label(classic, data),
    )
    top.set_ylabel("aspiration length L (µm)")
    top.legend(fontsize=8, loc="lower right")
    top.set_title(f"{Path(data.source).name}: {result.status}", fontsize=10)
    bottom.axhline(0.0, color="0.6", lw=0.8)
    bottom.plot(data.x, result.fit.residuals * Rp, ".", ms=3, color="C0")
    bottom.set_ylabel("fit − data (µm)")
    bottom.set_xlabel("time (s)" if data.kind == "creep" else "suction dp (Pa)")
    fig.savefig(path, dpi=130)
    plt.close(fig)


def _parameter_label(result: FitResult) -> str:
    v = result.fit.values
    text = f"E = {v['youngs_modulus_Pa']:.4g} Pa"
    if "beta" in v:
        text += f", beta = {v['beta']:.3g}, lambda = {v['relaxation_time_s']:.3g} s"
    return text


def _classic_label(classic: dict, data: Measured) -> str:
    if data.kind == "equilibria":
        return f"E = {classic['theret']['youngs_modulus_Pa']:.4g} Pa"
    s = classic.get("sato")
    return f"k1 = {s['k1_Pa']:.3g}, k2 = {s['k2_Pa']:.3g} Pa, tau = {s['tau_s']:.3g} s" if s else "too few points"
