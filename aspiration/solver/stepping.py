"""Adaptive continuation: the increment follows the Newton effort, with cutback and milestones.

As in FESTIM's stepsize controller: grow after easy steps, shrink after hard ones, cut back
after a failure, and never step past a milestone (a requested pressure or a segment end).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from aspiration.model.config import SteppingSettings, TimeSteppingSettings


class StepTooSmall(RuntimeError):
    """The controller cut the increment below its minimum without converging."""


@dataclass
class StepController:
    settings: SteppingSettings
    increment: float

    @classmethod
    def start(cls, settings: SteppingSettings) -> StepController:
        return cls(settings, settings.initial_increment)

    def propose(self, remaining: float) -> float:
        """The next increment toward a milestone `remaining` away (same sign as remaining)."""
        size = min(self.increment, self.settings.max_increment, abs(remaining))
        # a sliver left before the milestone costs a whole step: take it now
        if abs(remaining) - size < 0.2 * size:
            size = abs(remaining)
        return size if remaining >= 0 else -size

    def succeeded(self, iterations: int) -> None:
        s = self.settings
        if iterations <= s.target_iterations:
            self.increment *= s.growth
        elif iterations > s.target_iterations + 2:
            self.increment = max(self.increment * max(s.cutback, 0.75), s.min_increment)

    def failed(self, tried: float) -> None:
        self.increment = abs(tried) * self.settings.cutback
        if self.increment < self.settings.min_increment:
            raise StepTooSmall(f"increment {self.increment:.3g} is below the minimum {self.settings.min_increment:g}")


@dataclass
class TimeController:
    """Time steps of a protocol segment, in seconds.

    The step grows with easy Newton solves and follows the factors the history's error
    monitors suggest (aspiration.model.history.RateMonitor: the Maxwell stress update, O(dt^3), and
    the backward Euler volume change, O(dt^2)).
    `restart` at every segment: small after a ramp; `cap` bounds the load increment per step
    within a ramp."""

    settings: TimeSteppingSettings
    time_scale_s: float
    target_iterations: int
    dt: float = 0.0
    cap: float = math.inf

    @property
    def increment(self) -> float:
        return self.dt

    def restart(self, cap: float = math.inf) -> None:
        self.cap = cap
        fixed = self.settings.fixed_step_s
        self.dt = fixed if fixed is not None else min(self.settings.initial_over_time_scale * self.time_scale_s, cap)

    def propose(self, remaining: float) -> float:
        if self.settings.fixed_step_s is not None:
            return min(self.dt, remaining)
        size = min(self.dt, self.cap, self.settings.max_over_time_scale * self.time_scale_s, remaining)
        if remaining - size < 0.2 * size:  # no sliver before a milestone
            size = remaining
        return size

    def succeeded(self, iterations: int, error_factors: list[float]) -> None:
        if self.settings.fixed_step_s is not None:
            self.dt = self.settings.fixed_step_s  # back to the fixed step after a cutback
            return
        factor = (
            1.5 if iterations <= self.target_iterations else 1.0 if iterations <= self.target_iterations + 2 else 0.7
        )
        for f in error_factors:
            factor = min(factor, min(2.0, max(0.25, f)))
        self.dt *= factor

    @property
    def minimum(self) -> float:
        """The smallest step, relative to the time scale or, in a short ramp of a slow
        material (k -> 0), to the ramp's own step."""
        return self.settings.min_over_time_scale * min(self.time_scale_s, self.cap)

    def failed(self, tried: float) -> None:
        self.dt = 0.5 * tried
        if self.dt < self.minimum:
            raise StepTooSmall(f"time step {self.dt:.3g} s is below the minimum {self.minimum:.3g} s")
