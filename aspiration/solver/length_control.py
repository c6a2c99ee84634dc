"""Length control: where the suction cannot be continued, L is prescribed and the suction solved for.

Under a prescribed suction the cell is held axially by the contact alone, and the tangent is
nearly singular in its rigid axial shift (docs/robustness.md measures its smallest singular
value at 2e-5 next to a small cell's stop). With L prescribed instead (the tip's axial
displacement, one dof) that mode is pinned and the suction is the unknown: the bordered Newton
of aspiration.solver.newton. The continuation falls back on it where pressure control would
stop, steps L up and watches the suction the cell needs:

- it comes back up to the target pressure: the run lands on the target by the secant in L
  and goes on under pressure control. That was Newton failing, not the model;
- it peaks and falls: a limit point of the model (`fell_past_peak`). Past the peak a larger
  suction has no equilibrium nearby, so the cell is drawn in (the small cells' case), and the run
  stops saying so, with the peak;
- neither within `SPAN_OVER_RP` of L, or the length-controlled solve fails too: pressure control
  goes on from the last state kept (aspiration.solver.continuation), and a stop's message
  carries what was found.

Every step in L is kept (not requested), so the CSV has the suction falling past a limit point;
the step that overshoots the target and the secant's iterates are not, so L rises through
what is kept.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from aspiration.model.problem import Knobs
from aspiration.model.scales import Scales
from aspiration.solver.quantities import TipDisplacement

if TYPE_CHECKING:
    from aspiration.solver.driver import AspirationRun, State

LIMIT_DROP = 0.2  # the suction this far below its peak along L: a limit point (a snap of the mesh dips ~5%)
# or on average this far below it over LIMIT_WINDOW_OVER_RP of L past it: a gentler limit, whose
# fall a snap of the mesh could hide at any one state, but not over 7 mouth elements (mean of a
# flat sawtooth about 1% below its top); E 260 Pa, nu 0.5, Dc/Dp 2 falls 5-9% over 1 Rp past its peak
LIMIT_FALL = 0.025
LIMIT_WINDOW_OVER_RP = 0.5
SPAN_OVER_RP = 1.0  # how far L is followed without the suction coming back or falling
STEP_OVER_MOUTH = 0.5  # the first L step, in mouth element sizes; the largest is one element
MIN_STEP_OVER_MOUTH = 1.0 / 64
LANDING_TOLERANCE = 1e-10  # |suction - target| / target at which the secant in L has landed
MAX_LANDING_STEPS = 30


@dataclass
class TipLength:
    """The border that prescribes L: the tip's displacement from the tare = target
    (aspiration.solver.newton.Border)."""

    knobs: Knobs
    tip: TipDisplacement
    tare_tip: float
    target: float = 0.0

    def value(self) -> float:
        return float(self.knobs.suction.value)

    def set(self, value: float) -> None:
        self.knobs.suction.value = value

    def gap(self) -> float:
        return self.tip() - self.tare_tip - self.target

    def row(self, v: np.ndarray) -> float:
        return self.tip.of(v)


@dataclass(frozen=True)
class LengthOutcome:
    landed: bool  # on the target pressure: pressure control goes on from there
    message: str = ""  # why not: appended to the stop's message
    limit: bool = False  # the suction peaked and fell: a limit point of the model


def follow_length(run: AspirationRun, target: float) -> LengthOutcome:
    """From the last state, where pressure control stopped short of a larger `target`
    (nondimensional suction): step L up until the suction needed reaches target, then land on
    it; or stop where the suction falls past a peak."""
    sc = run.scales
    border = TipLength(run.problem.knobs, run.eq.tip, run.tare_tip)
    mouth = run.scene.mesh.scaled(run.scene.mesh.mouth_size_over_Rp)
    step, smallest = STEP_OVER_MOUTH * mouth, MIN_STEP_OVER_MOUTH * mouth
    start = run.states[-1]
    # the peak so far on the way to target: an earlier hand-over may have passed it already
    since = max((i for i, state in enumerate(run.states) if state.requested), default=0)
    peak = max(run.states[since:], key=lambda state: state.suction)
    highest = start  # this hand-over's, for the message
    while run.states[-1].length < start.length + SPAN_OVER_RP:
        below, saved = run.states[-1], run.snapshot()
        border.target = below.length + step
        ok, reports = run.advance(lambda: None, border=border)
        if not ok:
            step *= 0.5
            if step < smallest:
                return LengthOutcome(
                    False, _found(sc, start, highest, "and then the length-controlled solve failed too")
                )
            continue
        if border.value() >= target:  # past the target: not kept, so that L stays monotone
            return _land(run, border, below, saved, reports, target)
        state = run.record(reports, requested=False)
        highest = max(highest, state, key=lambda s: s.suction)
        if state.suction > peak.suction:
            peak = state
        elif fell_past_peak(peak, run.states[since:]):
            return LengthOutcome(False, _limit(sc, peak, state), limit=True)
        step = min(1.5 * step, mouth)
    return LengthOutcome(False, _found(sc, start, highest, f"over {SPAN_OVER_RP:g} Rp of L"))


def fell_past_peak(peak: State, states: list[State]) -> bool:
    """The suction along L (states, the last one now) has fallen past its peak: LIMIT_DROP
    below it now, or LIMIT_FALL below it on average over the last LIMIT_WINDOW_OVER_RP of L,
    all of it past the peak."""
    now = states[-1]
    if peak.suction - now.suction > LIMIT_DROP * peak.suction:
        return True
    since = now.length - LIMIT_WINDOW_OVER_RP
    if peak.length >= since:
        return False
    past = [s for s in states if s.step > peak.step]
    window = [(s.suction, s.length - before.length) for before, s in zip([peak, *past], past) if s.length >= since]
    suction, spacing = np.array(window).T  # weighted by the L each state stands for: states bunch up
    return spacing.sum() > 0 and float(np.average(suction, weights=spacing)) < (1.0 - LIMIT_FALL) * peak.suction


def _land(
    run: AspirationRun, border: TipLength, below: State, saved: tuple, reports: list, target: float
) -> LengthOutcome:
    """Regula falsi in L (Illinois) between `below` and the current solve, whose suctions bracket
    target, then the target itself under pressure control from next to it. Only the state at
    the target is kept: on failure the state goes back to `below` (`saved`)."""
    knobs = run.problem.knobs
    low, high = below.suction - target, border.value() - target
    low_L, high_L = below.length, border.target
    side, miss, ok = 0, high, True  # Illinois halves low and high: the last solve's own miss decides
    for _ in range(MAX_LANDING_STEPS):
        if abs(miss) <= LANDING_TOLERANCE * target:
            break
        border.target = (low_L * high - high_L * low) / (high - low)
        ok, more = run.advance(lambda: None, border=border)
        reports = reports + more
        if not ok:
            break
        miss = border.value() - target
        if miss < 0:
            low, low_L = miss, border.target
            high *= 0.5 if side < 0 else 1.0  # Illinois: the end kept twice counts half
            side = -1
        else:
            high, high_L = miss, border.target
            low *= 0.5 if side > 0 else 1.0
            side = 1
    if ok:
        ok, more = run.advance(lambda: setattr(knobs.suction, "value", target))
        reports = reports + more
    if not ok:
        run.restore(saved)
        return LengthOutcome(False, "; the length-controlled landing on the target failed")
    run.record(reports, requested=True)
    return LengthOutcome(True)


def _limit(sc: Scales, peak: State, now: State) -> str:
    return (
        f"; with L prescribed instead, the suction the cell holds peaks at dp = {sc.to_Pa(peak.suction):.4g} Pa "
        f"(L/Rp = {peak.length:.4g}) and falls to {sc.to_Pa(now.suction):.4g} Pa at L/Rp = {now.length:.4g}: a limit "
        "point of the model, past which the cell is drawn in (docs/robustness.md)"
    )


def _found(sc: Scales, start: State, highest: State, why: str) -> str:
    if highest is start:
        return f"; with L prescribed the suction did not rise above that, {why}"
    rose = f"dp = {sc.to_Pa(highest.suction):.4g} Pa (L/Rp = {highest.length:.4g})"
    return f"; with L prescribed the suction rose to {rose}, {why}"
