"""Time protocols: ramps and holds of the suction, marched in time by `TimeController`.

A segment's ramp_to_Pa is the total suction, like every pressure a user writes (the tare
included); time 0 is the end of the tare. A ramp of zero duration is a pressure step: the
instantaneous response (dt -> 0) is continued in pressure like an equilibrium, then the hold
marches from it. The step follows the Newton effort and the history's error monitors, never
passes a segment end or a requested output time, and bounds the load increment per step within
a ramp as the equilibrium stepping does.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from aspiration.model.config import Ramp
from aspiration.solver.continuation import continue_through, continue_to
from aspiration.solver.newton import newton_effort
from aspiration.solver.stepping import StepController, TimeController

if TYPE_CHECKING:
    from aspiration.solver.driver import AspirationRun


def follow_loading(run: AspirationRun) -> None:
    """After seating: continue the equilibria in pressure, or follow the time protocol."""
    if run.scene.loading.protocol is None:
        continue_through(run, run.scene.loading.pressures_Pa)
    else:
        follow_protocol(run)


def follow_protocol(run: AspirationRun) -> None:
    loading, sc = run.scene.loading, run.scales
    history = run.problem.history
    settings = run.scene.solver.time_stepping
    clock = TimeController(settings, history.time_scale_s, run.scene.solver.stepping.target_iterations)
    outputs = sorted(run.scene.output.times_s or [])
    tare = sc.stress(loading.tare_pressure_Pa)
    extra = 0.0  # suction above the tare, nondimensional
    for index, segment in enumerate(loading.protocol):
        run.forget_rates()
        if isinstance(segment, Ramp) and segment.over_s == 0:
            _jump(run, sc.stress(segment.ramp_to_Pa))
            extra = sc.stress(segment.ramp_to_Pa) - tare
        else:
            start, duration = run.time, segment.duration_s
            end_extra = sc.stress(segment.ramp_to_Pa) - tare if isinstance(segment, Ramp) else extra
            rate = (end_extra - extra) / duration
            cap = math.inf
            if rate != 0:
                cap = min(
                    duration / settings.ramp_steps, sc.from_E(run.scene.solver.stepping.initial_increment) / abs(rate)
                )
            clock.restart(cap)
            suction_at = lambda t, s0=extra, t0=start, r=rate: tare + s0 + r * (t - t0)  # noqa: E731
            _march(run, start + duration, suction_at, clock, outputs)
            extra = end_extra
        run.markers.append((f"segment {index} end", run.states[-1]))


def _march(run: AspirationRun, end: float, suction_at, clock: TimeController, outputs: list[float]) -> None:
    knobs, history = run.problem.knobs, run.problem.history
    while end - run.time > 1e-12 * max(end, 1.0):
        milestone = min([t for t in outputs if t > run.time + 1e-12] + [end])
        dt = clock.propose(milestone - run.time)
        t_new = run.time + dt

        def set_knobs(t=t_new, dt=dt):
            knobs.suction.value = suction_at(t)
            history.dt.value = dt

        ok, reports = run.advance(set_knobs)
        if not ok:
            run.failed(clock, dt, f"t = {run.time:.4g} s", f"t = {end:.4g} s", reports)
            continue
        run.time = t_new
        run.record(reports, requested=any(math.isclose(t_new, t) for t in outputs + [end]))
        clock.succeeded(newton_effort(reports), run.step_factors)


def _jump(run: AspirationRun, target: float) -> None:
    """A pressure step with zero ramp time: the instantaneous response (dt -> 0)."""
    run.problem.history.instant()
    continue_to(run, target, StepController.start(run.scene.solver.stepping))
    run.forget_rates()
