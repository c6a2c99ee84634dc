"""Seating: the cell is pulled onto the lip by the tare pressure (docs/model.md §3).

Only contact holds the cell axially, so the first Newton step from the undeformed sphere is
singular. A weak axial spring on the whole surface holds it instead while the tare pulls it into
contact; the spring is relaxed rung by rung (`solver.seating.spring_E_per_Rp`), each solve
starting from the last, and then removed: the tare state is solved with the loading residual,
which has no spring, so the spring shapes the path only. A rung that fails is retried halfway (in
ratio) from the last that converged. Where the tare state does not converge once the spring is
removed (a small cell under a large tare/E slides off the lip), the spring is relaxed tenfold
further, down to SOFTEST_SPRING_E_PER_RP, and the removal tried again. The tare state defines
L = 0.
"""

from __future__ import annotations

import math

from aspiration.model.scales import Scales
from aspiration.solver.equilibrium import Equilibrium
from aspiration.solver.newton import NewtonReport

MIN_RUNG_RATIO = 1.05  # a failed rung is split down to this ratio before seating gives up
SOFTER = 0.1  # the rung added when the tare state does not converge without the spring...
SOFTEST_SPRING_E_PER_RP = 1e-4  # ...down to this


class SeatingFailed(RuntimeError):
    """str() names the rung that failed."""


def seat(equilibrium: Equilibrium, scales: Scales, springs_E_per_Rp: list[float], tare: float) -> list[NewtonReport]:
    """Solve the tare state (suction `tare`, nondimensional) from the current state; returns the
    Newton reports. Raises SeatingFailed."""
    knobs = equilibrium.problem.knobs
    knobs.suction.value = tare
    reports: list[NewtonReport] = []
    held = None  # the last spring that converged (E/Rp)
    for target in springs_E_per_Rp:
        reports += _relax_to(equilibrium, scales, held, target)
        held = target
    while True:
        knobs.spring.value = 0.0
        ok, rs = equilibrium.solve(equilibrium.loading)
        reports += rs
        if ok:
            return reports
        softer = None if held is None else held * SOFTER
        if softer is None or softer < SOFTEST_SPRING_E_PER_RP * (1 - 1e-9):
            raise SeatingFailed(
                f"seating failed: the tare state did not converge once the spring was removed (from "
                f"{held:g} E/Rp; {rs[-1].reason})"
            )
        reports += _relax_to(equilibrium, scales, held, softer)
        held = softer


def _relax_to(equilibrium: Equilibrium, scales: Scales, held: float | None, target: float) -> list[NewtonReport]:
    """Solve at spring `target`, splitting the step from `held` geometrically when it fails."""
    knobs = equilibrium.problem.knobs
    reports: list[NewtonReport] = []
    current = target
    while True:
        knobs.spring.value = scales.from_E(current)
        ok, rs = equilibrium.solve(equilibrium.seating, seating=True)
        reports += rs
        if ok and current == target:
            return reports
        if ok:
            held, current = current, target
            continue
        if held is None or held / current < MIN_RUNG_RATIO:
            raise SeatingFailed(f"seating failed with the axial spring at {current:g} E/Rp ({rs[-1].reason})")
        current = math.sqrt(held * current)
