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
import signal
from dataclasses import dataclass, field, replace

import numpy as np
from mpi4py import MPI

from aspiration.config import Ramp, Scene
from aspiration.newton import NewtonReport, NewtonSolver
from aspiration.problem import AspirationProblem
from aspiration.quantities import (
    ContactState,
    FluidOutflow,
    MaxStretch,
    SurfaceAverage,
    TipDisplacement,
    VolumeChange,
)
from aspiration.scales import Scales
from aspiration.stepping import StepController, StepTooSmall, TimeController

log = logging.getLogger("aspiration")

MAX_SEAL_RESOLVES = 3
MAX_UZAWA_PASSES = 2
MIN_PENALTY_RATIO = 1.05  # the seating penalty steps are cut down to this before seating gives up


class RunFailed(RuntimeError):
    """The continuation stopped; str() names the state reached."""


class StopRequested(KeyboardInterrupt):
    """Raised between steps after `request_stop` (from a signal handler)."""


_stop = {"requested": False}


def request_stop() -> None:
    """Ask the running continuation to stop after the state it is solving. Safe in a signal
    handler: raising there instead would surface inside PETSc's callbacks as a PETSc error."""
    _stop["requested"] = True


def clear_stop() -> None:
    _stop["requested"] = False


class StopOnSignals:
    """`with StopOnSignals() as stop:` Ctrl-C or SIGTERM asks the continuation to stop after its
    state (request_stop) and sets stop.asked; a second Ctrl-C raises KeyboardInterrupt at once.
    The previous handlers come back, and the request is cleared, on leaving."""

    def __init__(self):
        self.asked = False

    def __call__(self, signum, frame):
        if signum == signal.SIGINT and frame is not None and self.asked:
            raise KeyboardInterrupt  # a second Ctrl-C does not wait
        self.asked = True
        request_stop()

    def __enter__(self) -> StopOnSignals:
        self.previous = {s: signal.signal(s, self) for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def __exit__(self, *exc) -> None:
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)
        clear_stop()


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
    time: float | None = None  # protocol time (s); None in equilibrium runs
    fluid_outflow: float | None = None  # biphasic: volume / s leaving through the surface (Rp^3 / s, 2 pi dropped)
    fluid_expelled: float | None = None  # biphasic: its time integral since the tare (Rp^3, 2 pi dropped)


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
        self.outflow = FluidOutflow(problem) if problem.fluid_outflow is not None else None
        self.max_penetration = scene.solver.contact.max_penetration_over_Rp
        self.augmented = scene.solver.contact.augmented
        self.warned_penetration = False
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
        tried_seals: list[float] = []
        for _ in range(MAX_SEAL_RESOLVES + MAX_UZAWA_PASSES + 1):
            report = solver.solve()
            reports.append(report)
            if not report.converged:
                break
            self.contact.update()
            arc = self.contact.arc()
            if not seating and arc is None:
                # a cell under suction cannot float free: Newton found the spurious rigid-motion
                # branch (a fast release overshot it out of the mouth), so this step failed
                reports[-1] = replace(report, converged=False, reason="lost contact with the pipette")
                solver.reject()
                break
            tried_seals.append(float(knobs.seal_angle.value))
            # while seating the seal only shapes the path: it need not settle on a narrow arc
            settle = not seating or len(tried_seals) <= MAX_SEAL_RESOLVES
            if self._seal_needs_resolve(arc, tried_seals) and settle:
                log.debug("re-solving with the seal at %.2f deg", math.degrees(float(knobs.seal_angle.value)))
                continue
            if seating or self.penetration_ok():
                return True, reports
            if self.augmented and uzawa_passes < MAX_UZAWA_PASSES:
                uzawa_passes += 1  # let the multiplier catch up at this load, then re-solve
                self.accept()
                continue
            (log.warning if not self.warned_penetration else log.debug)(
                "penetration %.2e Rp exceeds solver.contact.max_penetration_over_Rp = %.1e: accepted (the CSV has "
                "it per state); refine the mouth or raise the penalty", self.contact.max_penetration(),
                self.max_penetration)
            self.warned_penetration = True
            return True, reports
        if reports[-1].converged:
            log.info("the seal did not settle: it moved between %s deg", ", ".join(
                f"{math.degrees(a):.2f}" for a in tried_seals[-3:]))
        self.problem.w.x.array[:], self.problem.multiplier.x.array[:] = start
        self.problem.w.x.scatter_forward()
        knobs.seal_angle.value = saved_seal
        return False, reports

    def _seal_needs_resolve(self, arc: tuple[float, float, float] | None, tried: list[float]) -> bool:
        """Move the seal toward the contact centroid, keeping its band inside the contact arc;
        re-solve if the band used for this solve was not inside the arc. A seal that comes back
        to one tried before (a 2-cycle: the arc moves with the seal) goes to the middle instead."""
        if arc is None:  # while seating only: solve() fails a loading step that loses contact
            return False
        first, centroid, last = arc
        knobs = self.problem.knobs
        used, half = float(knobs.seal_angle.value), float(knobs.seal_half_width.value)
        if last - first >= 2 * half:
            new = min(max(centroid, first + half), last - half)
        else:  # the arc is narrower than the band: centre it, nothing better exists
            new = 0.5 * (first + last)
        if any(abs(new - old) <= 1e-3 * half for old in tried[:-1]):
            new = 0.5 * (new + used)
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
    """Seat, then follow the loading; `on_state` receives each accepted State.

    Equilibrium scenes continue the suction through `pressures_Pa`; time-dependent scenes follow
    `protocol` in time. Both go through `_advance`, one step at a time: set the knobs, predict,
    solve, and on success record the state and commit the history (contact multiplier, Maxwell
    stress)."""

    def __init__(self, scene: Scene, problem: AspirationProblem, equilibrium: Equilibrium, on_state):
        self.scene = scene
        self.scales = Scales.of(scene)
        self.problem = problem
        self.eq = equilibrium
        self.on_state = on_state
        self.tare_tip = 0.0
        self.step = 0
        self.time: float | None = None  # protocol time (s), None for equilibrium runs
        self.states: list[State] = []
        self.markers: list[tuple[str, State]] = []  # (segment end label, state) for summaries
        self._previous: tuple[np.ndarray, float] | None = None  # (state, parameter) before the last step
        self.step_factors: list[float] = []  # what the history's error monitors suggest
        self.expelled = 0.0  # fluid volume expelled since the tare (biphasic), Rp^3 / (2 pi)

    def _record(self, reports, requested: bool) -> State:
        eq = self.eq
        outflow = expelled = None
        if eq.outflow is not None:
            outflow = eq.outflow()
            if self.states:  # backward Euler: the step's volume loss is dt times the end-of-step outflow
                self.expelled += float(self.problem.history.dt.value) * outflow
            expelled = self.expelled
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
            time=self.time,
            fluid_outflow=outflow,
            fluid_expelled=expelled,
        )
        self.states.append(state)
        self.on_state(state)  # outputs see the contact pressure of this state
        eq.accept()
        if self.problem.history is not None:
            self.step_factors = self.problem.history.commit(self.problem.w)
        self.step += 1
        if self.step > self.scene.solver.stepping.max_states:
            raise RunFailed(f"stalled: {self.step} converged states without finishing the loading (last: L/Rp = "
                            f"{state.length:.4g}); raise solver.stepping.max_states if that is expected")
        # every rank must stop at the same state, whichever got the signal first
        if self.problem.geometry.mesh.comm.allreduce(_stop["requested"], op=MPI.LOR):
            raise StopRequested
        return state

    def seat(self) -> State:
        knobs, cfg, sc = self.problem.knobs, self.scene.solver.seating, self.scales
        history = self.problem.history
        if history is not None:  # the tare is relaxed and drained: the experiments hold it for 60 s
            history.relax()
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
        reports += self._raise_penalty(working_penalty)
        ok, rs = self.eq.solve(self.eq.loading)  # the tare itself, with the penetration checks
        reports += rs
        if not ok:
            raise RunFailed(f"the tare state did not converge at the working penalty ({rs[-1].reason})")
        self.tare_tip = self.eq.tip()
        if history is not None:
            self.time = 0.0
        state = self._record(reports, requested=True)
        if history is not None:
            history.reset(self.problem.w)
        return state

    def load(self) -> None:
        """Follow the scene's loading: equilibria or the time protocol."""
        if self.scene.loading.protocol is None:
            controller = StepController.start(self.scene.solver.stepping)
            for target_Pa in self.scene.loading.pressures_Pa:
                self._continue_to(self.scales.stress(target_Pa), controller)
        else:
            self._follow_protocol()

    def _raise_penalty(self, working: float) -> list[NewtonReport]:
        """Without the spring, first at the soft seating penalty, then up (or down) to the working
        one in geometric steps of sqrt 10, each solve starting from the last; a failed step is
        retried with the square root of its ratio (a small cell on the lip needs 1.33)."""
        knobs, sc = self.problem.knobs, self.scales
        current = target = float(knobs.penalty.value)
        ratio = math.sqrt(10.0)
        reports: list[NewtonReport] = []
        while True:
            knobs.penalty.value = target
            ok, rs = self.eq.solve(self.eq.loading, seating=True)
            reports += rs
            if ok and target == working:
                return reports
            if ok:
                current = target
            elif target == current or (ratio := math.sqrt(ratio)) < MIN_PENALTY_RATIO:
                raise RunFailed(f"seating failed without the spring at penalty {sc.to_over_E(target):.3g} E/Rp "
                                f"(from {sc.to_over_E(current):.3g} E/Rp; {rs[-1].reason})")
            target = min(current * ratio, working) if current < working else working

    # -- equilibria -------------------------------------------------------------------------
    def _continue_to(self, target: float, controller: StepController) -> None:
        """Continue the suction to target (nondimensional) at frozen time."""
        knobs, sc = self.problem.knobs, self.scales
        while True:
            current = float(knobs.suction.value)
            remaining = sc.to_over_E(target - current)
            if abs(remaining) < 1e-14:
                return
            increment = controller.propose(remaining)
            new = current + sc.from_E(increment)
            ok, reports, _ = self._advance(current, new, lambda s=new: setattr(knobs.suction, "value", s))
            if not ok:
                self._failed(controller, increment, f"dp = {sc.to_Pa(current):.4g} Pa", f"{sc.to_Pa(target):.4g} Pa",
                             reports)
                continue
            controller.succeeded(newton_effort(reports))
            self._record(reports, requested=math.isclose(new, target, rel_tol=1e-12))

    # -- time protocol ----------------------------------------------------------------------
    def _follow_protocol(self) -> None:
        loading, sc = self.scene.loading, self.scales
        history = self.problem.history
        settings = self.scene.solver.time_stepping
        clock = TimeController(settings, history.time_scale_s, self.scene.solver.stepping.target_iterations)
        outputs = sorted(self.scene.output.times_s or [])
        tare = sc.stress(loading.tare_pressure_Pa)
        extra = 0.0  # suction on top of the tare, nondimensional
        for index, segment in enumerate(loading.protocol):
            self._previous = None  # the rate jumps at a segment boundary: no extrapolation across it
            history.forget_rates()
            if isinstance(segment, Ramp) and segment.over_s == 0:
                self._jump(tare + sc.stress(segment.ramp_to_Pa))
                extra = sc.stress(segment.ramp_to_Pa)
            else:
                start, duration = self.time, (segment.over_s if isinstance(segment, Ramp) else segment.hold_s)
                end_extra = sc.stress(segment.ramp_to_Pa) if isinstance(segment, Ramp) else extra
                rate = (end_extra - extra) / duration
                cap = math.inf
                if rate != 0:  # bound the load increment per step as in the equilibrium stepping
                    cap = min(duration / settings.ramp_steps,
                              sc.from_E(self.scene.solver.stepping.initial_increment) / abs(rate))
                clock.restart(cap)
                suction_at = lambda t, s0=extra, t0=start: tare + s0 + rate * (t - t0)  # noqa: E731
                self._march(start + duration, suction_at, clock, outputs)
                extra = end_extra
            self.markers.append((f"segment {index} end", self.states[-1]))

    def _march(self, end: float, suction_at, clock: TimeController, outputs: list[float]) -> None:
        knobs, history = self.problem.knobs, self.problem.history
        while end - self.time > 1e-12 * max(end, 1.0):
            milestone = min([t for t in outputs if t > self.time + 1e-12] + [end])
            dt = clock.propose(milestone - self.time)
            t_new = self.time + dt

            def set_knobs(t=t_new, dt=dt):
                knobs.suction.value = suction_at(t)
                history.dt.value = dt

            ok, reports, _ = self._advance(self.time, t_new, set_knobs)
            if not ok:
                self._failed(clock, dt, f"t = {self.time:.4g} s", f"t = {end:.4g} s", reports)
                continue
            self.time = t_new
            self._record(reports, requested=any(math.isclose(t_new, t) for t in outputs + [end]))
            clock.succeeded(newton_effort(reports), self.step_factors)

    def _jump(self, target: float) -> None:
        """A pressure step with zero ramp time: the instantaneous response (dt -> 0)."""
        self.problem.history.instant()
        self._continue_to(target, StepController.start(self.scene.solver.stepping))
        self._previous = None
        self.problem.history.forget_rates()

    # -- one step ---------------------------------------------------------------------------
    def _advance(self, parameter: float, new: float, set_knobs) -> tuple[bool, list[NewtonReport], float | None]:
        """Set the knobs for the new parameter (suction or time), predict, solve. On failure the
        knobs and the state are restored. Returns the predicted L for the error estimate."""
        knobs = self.problem.knobs
        saved_suction = float(knobs.suction.value)
        history = self.problem.history
        saved_dt = None if history is None else float(history.dt.value)
        accepted = self.problem.w.x.array.copy()
        set_knobs()
        predicted = self._predict(parameter, new)
        ok, reports = self.eq.solve()
        if not ok:
            self.problem.w.x.array[:] = accepted
            self.problem.w.x.scatter_forward()
            knobs.suction.value = saved_suction
            if saved_dt is not None:
                history.dt.value = saved_dt
            return False, reports, None
        self._previous = (accepted, parameter)
        return True, reports, predicted

    def _failed(self, controller, tried: float, where: str, goal: str, reports) -> None:
        try:
            controller.failed(tried)
        except StepTooSmall as exc:
            raise RunFailed(
                f"continuation stopped at {where} (L/Rp = {self.states[-1].length:.4g}) on the way to {goal}: "
                f"{exc} (last Newton: {reports[-1].reason})"
            ) from None
        log.debug("step from %s failed (%s): cut to %.3g", where, reports[-1].reason, controller.increment)

    def _predict(self, current: float, new: float) -> float | None:
        """Secant predictor: extrapolate the last two accepted states; returns the predicted L."""
        if self._previous is None:
            return None
        before, parameter_before = self._previous
        if parameter_before == current:
            return None
        w = self.problem.w.x.array
        w += (w - before) * ((new - current) / (current - parameter_before))
        self.problem.w.x.scatter_forward()
        return self.eq.tip() - self.tare_tip


def newton_effort(reports: list[NewtonReport]) -> int:
    """What the step controllers compare with their target: the iterations of the hardest
    single Newton solve of the step. The seal and multiplier re-solves restart next to the
    solution; summing them would read a state with several re-solves as a hard one, and keep
    the increment from ever growing again (it crawled at 2.5e-5 dp/E for thousands of states)."""
    return max((r.iterations for r in reports), default=0)
