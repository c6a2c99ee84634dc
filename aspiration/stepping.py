"""Adaptive continuation: the increment follows the Newton effort, with cutback and milestones.

As in FESTIM's stepsize controller: grow after easy steps, shrink after hard ones, cut back
after a failure, and never step past a milestone (a requested pressure or a segment end).
"""

from __future__ import annotations

from dataclasses import dataclass

from aspiration.config import SteppingSettings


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
        if iterations < s.target_iterations:
            self.increment *= s.growth
        elif iterations > s.target_iterations + 1:
            self.increment *= max(s.cutback, 0.75)

    def failed(self, tried: float) -> None:
        self.increment = abs(tried) * self.settings.cutback
        if self.increment < self.settings.min_increment:
            raise StepTooSmall(f"increment {self.increment:.3g} is below the minimum {self.settings.min_increment:g}")
