"""The solver driver: seat the cell under the tare pressure, then continue through the pressures.

Seating (spec §3). Only contact holds the cell axially, so the first Newton step from the
undeformed sphere is singular. The cell is seated under the tare pressure with a weak axial
spring and a soft penalty; the spring is relaxed decade by decade and then removed (the loading
residual does not contain it), and the penalty is raised to its working value. Each solve starts
from the last. The tare state that results defines L = 0.

Loading. The suction dp is continued toward each requested pressure by `StepController`.
The contact multiplier is updated after every accepted state (augmented Lagrangian along the
continuation, see forms.contact), so the penalty only carries the change of contact pressure
over one step. Every converged state is checked before it is accepted:
- the seal band must lie inside the contact arc (see forms.pressure_load); the seal follows the
  contact-pressure centroid, and the state is re-solved if the band it used was outside;
- the penetration must stay below its tolerance; if it does not, the multiplier catches up at
  the same load (up to two Uzawa passes); a state still above it is accepted with a warning,
  and its penetration is in the CSV.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from aspiration.config import Scene
from aspiration.newton import NewtonReport, NewtonSolver
from aspiration.problem import AspirationProblem
from aspiration.quantities import ContactState, MaxStretch, SurfaceAverage, TipDisplacement, VolumeChange
from aspiration.scales import Scales
from aspiration.stepping import StepController, StepTooSmall

log = logging.getLogger("aspiration")

MAX_SEAL_RESOLVES = 3
MAX_UZAWA_PASSES = 2


class RunFailed(RuntimeError):
    """The continuation stopped; str() names the state reached."""


@dataclass(frozen=True)
class State:
    """One converged equilibrium, nondimensional."""

    step: int
    suction: float  # dp / G
    length: float  # L / Rp, from the tare state
    iterations: int
    requested: bool
    penetration: float
    seal_radius: float
    volume_change: float
    max_stretch: float
    newton: tuple[NewtonReport, ...] = field(repr=False, default=())


class Equilibrium:
    """Solves for one equilibrium at the current knobs, with the acceptance checks above."""

    def __init__(self, problem: AspirationProblem, scene: Scene, jit_options: dict | None = None):
        self.problem = problem
        self.scene = scene
        settings, lin = scene.solver.newton, scene.solver.linear_solver
        self.loading = NewtonSolver(problem.residual, problem.w, problem.bcs, prefix="aspiration_load_",
                                    settings=settings, linear_solver=lin, jit_options=jit_options)
        self.seating = NewtonSolver(problem.seating_residual, problem.w, problem.bcs, prefix="aspiration_seat_",
                                    settings=settings, linear_solver=lin, jit_options=jit_options)
        self.contact = ContactState(problem)
        self.tip = TipDisplacement(problem)
        self.volume = VolumeChange(problem)
        self.stretch = MaxStretch(problem)
        self.max_penetration = scene.solver.contact.max_penetration_over_Rp
        self.augmented = scene.solver.contact.augmented
        # lambda <- nodal averages of the contact pressure over the contact facets
        self._update_multiplier = SurfaceAverage(
            problem.multiplier, problem.contact.pressure(problem.current_position), problem.geometry
        )

    def solve(self, solver: NewtonSolver | None = None, *, seating: bool = False) -> tuple[bool, list[NewtonReport]]:
        """Newton, then the seal and penetration checks; False leaves the start state intact.

        While seating, the cell may not touch yet and the soft penalty may sink in."""
        solver = solver or self.loading
        start = (self.problem.w.x.array.copy(), self.problem.multiplier.x.array.copy())
        knobs = self.problem.knobs
        saved_seal = float(knobs.seal_angle.value)
        reports: list[NewtonReport] = []
        uzawa_passes = 0
        for _ in range(MAX_SEAL_RESOLVES + MAX_UZAWA_PASSES + 1):
            report = solver.solve()
            reports.append(report)
            if not report.converged:
                break
            self.contact.update()
            if self._seal_needs_resolve(seating):
                log.debug("re-solving with the seal at %.2f deg", math.degrees(float(knobs.seal_angle.value)))
                continue
            if seating or self.penetration_ok():
                return True, reports
            if self.augmented and uzawa_passes < MAX_UZAWA_PASSES:
                uzawa_passes += 1  # let the multiplier catch up at this load, then re-solve
                self.accept()
                continue
            log.warning("penetration %.2e Rp exceeds solver.contact.max_penetration_over_Rp = %.1e: accepted and "
                        "flagged; refine the mouth or raise the penalty", self.contact.max_penetration(),
                        self.max_penetration)
            return True, reports
        self.problem.w.x.array[:], self.problem.multiplier.x.array[:] = start
        self.problem.w.x.scatter_forward()
        knobs.seal_angle.value = saved_seal
        return False, reports

    def _seal_needs_resolve(self, seating: bool) -> bool:
        """Move the seal toward the contact centroid, keeping its band inside the contact arc;
        re-solve if the band used for this solve was not inside the arc."""
        arc = self.contact.arc()
        if arc is None:
            if seating:
                return False
            raise RunFailed("the cell lost contact with the pipette (no contact pressure anywhere)")
        first, centroid, last = arc
        knobs = self.problem.knobs
        used, half = float(knobs.seal_angle.value), float(knobs.seal_half_width.value)
        if last - first >= 2 * half:
            new = min(max(centroid, first + half), last - half)
        else:  # the arc is narrower than the band: centre it, nothing better exists
            new = 0.5 * (first + last)
        knobs.seal_angle.value = new
        inside = first <= used - half and used + half <= last
        return not inside and abs(new - used) > 1e-3 * half

    def penetration_ok(self) -> bool:
        return self.contact.max_penetration() <= self.max_penetration

    def accept(self) -> None:
        """Augmented-Lagrangian update after an accepted state: lambda <- contact pressure."""
        if self.augmented:
            self._update_multiplier()

    def seal_radius(self) -> float:
        """Radius of the seal point on the fillet."""
        theta = float(self.problem.knobs.seal_angle.value)
        rf = self.problem.geometry.corner_radius
        cr, cz = self.problem.geometry.fillet_centre
        direction = math.radians(225.0) + theta  # seal angles are measured from 225 deg
        return cr + rf * math.cos(direction)


class AspirationRun:
    """Seat, then step through the requested pressures; `on_state` receives each State."""

    def __init__(self, scene: Scene, problem: AspirationProblem, equilibrium: Equilibrium, on_state):
        self.scene = scene
        self.scales = Scales.of(scene)
        self.problem = problem
        self.eq = equilibrium
        self.on_state = on_state
        self.tare_tip = 0.0
        self.step = 0
        self.states: list[State] = []
        self._previous: tuple[np.ndarray, float] | None = None  # (state, suction) before the last step

    def _record(self, reports, requested: bool) -> State:
        eq = self.eq
        state = State(
            step=self.step,
            suction=float(self.problem.knobs.suction.value),
            length=eq.tip() - self.tare_tip,
            iterations=sum(r.iterations for r in reports),
            requested=requested,
            penetration=max(eq.contact.max_penetration(), 0.0),
            seal_radius=eq.seal_radius(),
            volume_change=eq.volume(),
            max_stretch=eq.stretch(),
            newton=tuple(reports),
        )
        self.states.append(state)
        self.on_state(state)  # outputs see the contact pressure of this state
        eq.accept()
        self.step += 1
        return state

    def seat(self) -> State:
        knobs, cfg, sc = self.problem.knobs, self.scene.solver.seating, self.scales
        working_penalty = float(knobs.penalty.value)
        knobs.suction.value = sc.stress(self.scene.loading.tare_pressure_Pa)
        knobs.penalty.value = sc.from_E(cfg.soft_penalty_E_per_Rp)
        reports: list[NewtonReport] = []
        for k in cfg.spring_E_per_Rp:
            knobs.spring.value = sc.from_E(k)
            ok, rs = self.eq.solve(self.eq.seating, seating=True)
            reports += rs
            if not ok:
                raise RunFailed(f"seating failed with the axial spring at {k:g} E/Rp ({rs[-1].reason})")
        for penalty in _geometric_ladder(float(knobs.penalty.value), working_penalty):
            knobs.penalty.value = penalty
            ok, rs = self.eq.solve(self.eq.loading, seating=True)
            reports += rs
            if not ok:
                raise RunFailed(f"seating failed without the spring at penalty {sc.to_over_E(penalty):.3g} E/Rp")
        ok, rs = self.eq.solve(self.eq.loading)  # the tare itself, with the penetration checks
        reports += rs
        if not ok:
            raise RunFailed(f"the tare state did not converge at the working penalty ({rs[-1].reason})")
        self.tare_tip = self.eq.tip()
        return self._record(reports, requested=True)

    def load(self) -> None:
        sc = self.scales
        controller = StepController.start(self.scene.solver.stepping)
        for target_Pa in self.scene.loading.pressures_Pa:
            target = sc.stress(target_Pa)
            self._continue_to(target, controller)

    def _continue_to(self, target: float, controller: StepController) -> None:
        knobs, sc = self.problem.knobs, self.scales
        while True:
            current = float(knobs.suction.value)
            remaining = sc.to_over_E(target - current)
            if abs(remaining) < 1e-14:
                return
            increment = controller.propose(remaining)
            knobs.suction.value = current + sc.from_E(increment)
            accepted = self.problem.w.x.array.copy()
            self._predict(current, float(knobs.suction.value))
            ok, reports = self.eq.solve()
            if not ok:
                self.problem.w.x.array[:] = accepted
                knobs.suction.value = current
                try:
                    controller.failed(increment)
                except StepTooSmall as exc:
                    raise RunFailed(
                        f"continuation stopped at dp = {sc.to_Pa(current):.4g} Pa (dp/E = {sc.to_over_E(current):.4g}, "
                        f"L/Rp = {self.states[-1].length:.4g}) on the way to {sc.to_Pa(target):.4g} Pa: {exc} "
                        f"(last Newton: {reports[-1].reason})"
                    ) from None
                log.debug("step to dp/E=%.4g failed (%s): increment cut to %.3g",
                          sc.to_over_E(current) + increment, reports[-1].reason, controller.increment)
                continue
            self._previous = (accepted, current)
            controller.succeeded(sum(r.iterations for r in reports))
            self._record(reports, requested=math.isclose(float(knobs.suction.value), target, rel_tol=1e-12))


    def _predict(self, current: float, new: float) -> None:
        """Secant predictor: extrapolate the last two accepted states to the new suction."""
        if self._previous is None:
            return
        before, suction_before = self._previous
        if suction_before == current:
            return
        w = self.problem.w.x.array
        w += (w - before) * ((new - current) / (current - suction_before))
        self.problem.w.x.scatter_forward()


def _geometric_ladder(start: float, stop: float, ratio: float = math.sqrt(10.0)) -> list[float]:
    """start, start*ratio, ... up to and including stop."""
    values = [start]
    while values[-1] * ratio < stop * (1 - 1e-9):
        values.append(values[-1] * ratio)
    if not math.isclose(values[-1], stop):
        values.append(stop)
    return values


def timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    result = fn(*args, **kwargs)
    return result, time.perf_counter() - t0
