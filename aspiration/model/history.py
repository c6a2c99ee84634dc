"""What a time-dependent scene carries from one step to the next, and how it judges its steps.

`History` holds u_n (the last accepted displacement) and dt, shared by the Maxwell mode (S7)
and the Darcy mass balance (S9); the Maxwell stress S_n lives at the quadrature points. Each
ingredient registers a `RateMonitor`: the change of its rate between two consecutive steps
estimates the local time-integration error, and suggests the next step.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import dolfinx_solver  # noqa: F401

import numpy as np
from dolfinx import fem
from mpi4py import MPI

from forms.maxwell import MaxwellMode

RELAXED_STEPS = 1e12  # dt / time scale for a relaxed or drained state (the tare)
INSTANT = 1e-8  # dt / time scale of a pressure step with zero ramp time


class RateMonitor:
    """Local error ~ coefficient dt^order |r_{n+1} - r_n| / mean(dt_n, dt_{n+1}) for a rate r
    sampled at the quadrature points; a step factor (tol / error)^(1/order) follows."""

    def __init__(
        self, rate: fem.Expression, space: fem.FunctionSpace, *, order: int, coefficient: float, tolerance: float
    ):
        self._expression, self._values = rate, fem.Function(space)
        self.order, self.coefficient, self.tolerance = order, coefficient, tolerance
        self._last: tuple[np.ndarray, float] | None = None

    def observe(self, dt: float) -> float | None:
        """Sample the rate of the step just solved (before the history moves on)."""
        self._values.interpolate(self._expression)
        dofmap = self._values.function_space.dofmap
        rate = self._values.x.array[: dofmap.index_map.size_local * dofmap.index_map_bs].copy()
        factor = None
        if self._last is not None:
            before, dt_before = self._last
            local = self.coefficient * dt**self.order * np.abs(rate - before) / ((dt + dt_before) / 2)
            comm = self._values.function_space.mesh.comm
            error = comm.allreduce(float(local.max()) if local.size else 0.0, op=MPI.MAX)
            factor = 0.9 * (self.tolerance / max(error, 1e-300)) ** (1 / self.order)
        self._last = (rate, dt)
        return factor

    def forget(self) -> None:
        self._last = None


@dataclass
class MaxwellHistory:
    """S_n of (S7) at the quadrature points; `updated` evaluates S_{n+1}(u) there."""

    mode: MaxwellMode
    pullback: fem.Function
    updated: fem.Expression
    stress: object  # tau_v(u), Cauchy, UFL


@dataclass
class History:
    previous_displacement: fem.Function  # u_n
    dt: fem.Constant  # seconds
    time_scale_s: float  # lambda, or the poroelastic time Rp^2 / (H_A k): the shortest present
    maxwell: MaxwellHistory | None = None
    monitors: list[RateMonitor] = field(default_factory=list)

    def relax(self) -> None:
        """Steps so long that the Maxwell mode is relaxed and the fluid drained (the tare)."""
        self.dt.value = RELAXED_STEPS * self.time_scale_s

    def instant(self) -> None:
        self.dt.value = INSTANT * self.time_scale_s

    def commit(self, w: fem.Function) -> list[float]:
        """Accept the step just solved; returns the step factors the monitors suggest."""
        factors = [f for m in self.monitors if (f := m.observe(float(self.dt.value))) is not None]
        if self.maxwell is not None:
            self.maxwell.pullback.interpolate(self.maxwell.updated)
        self.previous_displacement.interpolate(w.sub(0))
        return factors

    def reset(self, w: fem.Function) -> None:
        """The current state becomes the relaxed, drained start: S_n = 0, u_n = u."""
        if self.maxwell is not None:
            self.maxwell.pullback.x.array[:] = 0.0
        self.previous_displacement.interpolate(w.sub(0))
        self.forget_rates()

    def forget_rates(self) -> None:
        """Rates jump here (a segment boundary): no estimate across it."""
        for m in self.monitors:
            m.forget()
