"""Equilibria: the suction is continued toward each requested pressure at frozen time.

`StepController` (aspiration.solver.stepping) proposes the increment in dp/E from the Newton effort of
the last steps, cuts back after a failure and never steps past a requested pressure. Pressures
may come in any order: a decreasing target is continued downward (unloading). Where the
increment toward a larger pressure falls below its minimum, L is prescribed instead and the
suction solved for (aspiration.solver.length_control), until the target is reached or the
suction is shown to peak.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from aspiration.solver.driver import RunFailed
from aspiration.solver.length_control import follow_length
from aspiration.solver.newton import newton_effort
from aspiration.solver.stepping import StepController

if TYPE_CHECKING:
    from aspiration.solver.driver import AspirationRun


def continue_through(run: AspirationRun, pressures_Pa: list[float]) -> None:
    """Continue through the requested pressures (Pa) in order, one controller for the run."""
    controller = StepController.start(run.scene.solver.stepping)
    for target_Pa in pressures_Pa:
        continue_to(run, run.scales.stress(target_Pa), controller)


def continue_to(run: AspirationRun, target: float, controller: StepController) -> None:
    """Continue the suction to target (nondimensional) at frozen time."""
    knobs, sc = run.problem.knobs, run.scales
    while True:
        current = float(knobs.suction.value)
        remaining = sc.to_over_E(target - current)
        if abs(remaining) < 1e-14:
            return
        increment = controller.propose(remaining)
        new = target if abs(increment) == abs(remaining) else current + sc.from_E(increment)
        ok, reports = run.advance(lambda s=new: setattr(knobs.suction, "value", s))
        if not ok:
            try:
                run.failed(
                    controller, increment, f"dp = {sc.to_Pa(current):.4g} Pa", f"{sc.to_Pa(target):.4g} Pa", reports
                )
            except RunFailed as stop:
                if target < current:
                    raise
                outcome = follow_length(run, target)
                if not outcome.landed:
                    raise RunFailed(f"{stop}{outcome.message}") from None
                controller.increment = run.scene.solver.stepping.initial_increment
                return
            continue
        controller.succeeded(newton_effort(reports))
        run.record(reports, requested=math.isclose(new, target, rel_tol=1e-12))
