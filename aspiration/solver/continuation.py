"""Equilibria: the suction is continued toward each requested pressure at frozen time.

`StepController` (aspiration.solver.stepping) proposes the increment in dp/E from the Newton effort of
the last steps, cuts back after a failure and never steps past a requested pressure. Pressures
may come in any order: a decreasing target is continued downward (unloading). Where a failure
would cut the increment toward a larger pressure below LENGTH_CONTROL_BELOW, L is prescribed
instead and the suction solved for (aspiration.solver.length_control), until the target is
reached or the suction is shown to peak. Where length control gives up, pressure control goes
on from the state it reached, and hands over again only from a suction RETRY_GAIN above the
highest either control has reached: without that the two can trade a few hundredths of a pascal
back and forth for ever (measured on quads, E 260 Pa, Dc/Dp 2), while the small cell comes back
0.45% above its first hand-over's peak before the second finds its limit point.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from aspiration.solver.driver import RunFailed
from aspiration.solver.length_control import follow_length
from aspiration.solver.newton import newton_effort
from aspiration.solver.stepping import StepController

LENGTH_CONTROL_BELOW = 1e-2  # dp/E: a failure that would cut the increment below this hands over to L
RETRY_GAIN = 1e-3  # relative: how far pressure control must pass the suction reached to hand over again

if TYPE_CHECKING:
    from aspiration.solver.driver import AspirationRun


def continue_through(run: AspirationRun, pressures_Pa: list[float]) -> None:
    """Continue through the requested pressures (Pa) in order, one controller for the run."""
    controller = StepController.start(run.scene.solver.stepping)
    for target_Pa in pressures_Pa:
        continue_to(run, run.scales.stress(target_Pa), controller)


def continue_to(run: AspirationRun, target: float, controller: StepController) -> None:
    """Continue the suction to target (nondimensional) at frozen time."""
    knobs, sc, stepping = run.problem.knobs, run.scales, run.scene.solver.stepping
    retry_above = -math.inf  # the suction pressure control must pass to hand over again
    note = ""  # what length control found, for the stop's message
    while True:
        current = float(knobs.suction.value)
        remaining = sc.to_over_E(target - current)
        if abs(remaining) < 1e-14:
            return
        increment = controller.propose(remaining)
        new = target if abs(increment) == abs(remaining) else current + sc.from_E(increment)
        ok, reports = run.advance(lambda s=new: setattr(knobs.suction, "value", s))
        if ok:
            controller.succeeded(newton_effort(reports))
            run.record(reports, requested=math.isclose(new, target, rel_tol=1e-12))
            continue
        where, goal = f"dp = {sc.to_Pa(current):.4g} Pa", f"{sc.to_Pa(target):.4g} Pa"
        small = abs(increment) * stepping.cutback < LENGTH_CONTROL_BELOW
        if small and target > current > retry_above:
            handed_over_at = len(run.states) - 1
            outcome = follow_length(run, target)
            if outcome.landed:
                controller.increment = stepping.initial_increment
                return
            note = outcome.message
            if outcome.limit:
                raise RunFailed(
                    f"continuation stopped at {where} (L/Rp = {run.states[handed_over_at].length:.4g}) on the way "
                    f"to {goal}{note}{run.crush_clause()}{run.stability_clause()}"
                )
            highest = max(state.suction for state in run.states[handed_over_at:])
            retry_above = highest * (1 + RETRY_GAIN)
            if len(run.states) - 1 > handed_over_at:
                continue  # pressure control tries again from where length control got
        try:
            run.failed(controller, increment, where, goal, reports)
        except RunFailed as stop:
            raise RunFailed(f"{stop}{note}{run.stability_clause()}") from None
