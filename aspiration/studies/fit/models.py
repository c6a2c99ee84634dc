"""The finite-element models of a fit: the elastic continuation over dp/E and the creep curve
rescaled in time (the structure the package docstring describes)."""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
from mpi4py import MPI

from aspiration.model.config import Hold, Ramp, Scene
from aspiration.studies.fit.data import FitFailed, Measured

log = logging.getLogger("aspiration")

PER_DECADE = 8  # requested states per decade of dp/E in the elastic continuation (PCHIP in log s)
MIN_INCREMENT = 1e-3  # the smallest dp/E step of the elastic continuation
SATURATION = 50.0  # solves run to 50 (1 + beta) lambda, then flat (on the example L at half that is 2e-6 Rp off)


# -- finite-element solves --------------------------------------------------------------------
class Solves:
    """Solves of scene variants on one mesh (the fit changes the material and loading only),
    counted and timed. Nothing is written: the states come back in memory.

    A solve whose contact, at a state the data need (L/Rp up to needed_length), came from the
    end of the fine mouth band is repeated on a wider band, by `aspirate run`'s rule
    (aspiration.mesh_check): the coarse mesh beyond the band would be on the lip, up to 2% in L
    (docs/robustness.md). Later solves keep the wider band; a fit whose solves came from more
    than one band repeats itself on the last (aspiration.studies.fit.fitting)."""

    def __init__(self, scene: Scene, comm: MPI.Comm, needed_length: float = math.inf):
        from aspiration.model.wall import cell_placement

        self.scene, self.comm, self.needed_length = scene, comm, needed_length
        self.largest_band = cell_placement(scene).largest_band
        self.geometry = self._build()
        self.count, self.seconds, self.widenings = 0, 0.0, 0
        self.bands: list[float] = []  # the band of each solve's states handed back
        self.stop_reason: str | None = None  # why the last solve stopped before its loading ended
        self.warned: set[str] = set()  # what the solves warned about, shared so that each warns once

    def _build(self):
        from aspiration.model.geometry import build_geometry

        return build_geometry(self.scene, self.comm)

    @property
    def band_over_Rp(self) -> float:
        return self.scene.mesh.mouth_band_over_Rp

    def states(self, scene: Scene, stop_length: float = math.inf) -> tuple[list, bool]:
        """The converged states, and whether the loading was completed. A solve stops early when
        it fails or when L passes stop_length (beyond it the data have no use for the curve)."""
        while True:
            states, completed = self._solve(scene.model_copy(update={"mesh": self.scene.mesh}), stop_length)
            if not self._widen(states):
                self.bands.append(self.band_over_Rp)
                return states, completed

    def _widen(self, states: list) -> bool:
        """Move to a wider band if the states the data need had the band's end on the glass."""
        from aspiration.mesh_check import MAX_WIDENINGS, refined, wider_band
        from aspiration.solver.quantities import outgrew

        reach = max((s.contact_reach for s in states if s.length <= self.needed_length), default=0.0)
        band = self.band_over_Rp
        if not outgrew(reach, band) or band >= self.largest_band or self.widenings == MAX_WIDENINGS:
            return False
        wider = wider_band(reach, band, self.largest_band)
        log.info(
            "the material on the glass came from %.2f Rp beyond the touch point, the end of the %g Rp mouth band: "
            "the fit solves on a %g Rp band from here on",
            reach,
            band,
            wider,
        )
        self.scene, self.widenings = refined(self.scene, 0, wider), self.widenings + 1
        self.geometry = self._build()
        return True

    def _solve(self, scene: Scene, stop_length: float) -> tuple[list, bool]:
        from aspiration.api import Simulation, StopSolve

        start = time.perf_counter()
        simulation = Simulation(scene, geometry=self.geometry)
        simulation.equilibrium.warned = self.warned  # each warning once per fit, not once per solve
        simulation.equilibrium.used_length = self.needed_length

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
