"""The run: seat the cell under the tare, then follow the loading, one accepted state at a time.

`AspirationRun` owns what every step shares: setting the knobs, the solve with its acceptance
checks (aspiration.solver.equilibrium), recording the state and committing the history. Seating is
aspiration.solver.seating; aspiration.solver.protocol.follow_loading then continues equilibria in pressure
(aspiration.solver.continuation) or follows a time protocol.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from mpi4py import MPI

from aspiration.model.config import Scene
from aspiration.model.presets import NEARLY_INCOMPRESSIBLE_NU
from aspiration.model.problem import AspirationProblem
from aspiration.model.scales import Scales
from aspiration.solver.equilibrium import Equilibrium
from aspiration.solver.newton import Border, NewtonReport
from aspiration.solver.quantities import outgrew
from aspiration.solver.seating import SeatingFailed, seat
from aspiration.solver.signals import StopOnSignals, stop_requested
from aspiration.solver.stability import TangentInertia
from aspiration.solver.stepping import StepTooSmall

log = logging.getLogger("aspiration")

__all__ = ["AspirationRun", "Equilibrium", "RunFailed", "State", "StopOnSignals", "StopRequested"]


# below this volume ratio a stop is (S4) letting the lip crush material (docs/robustness.md)
CRUSHED_J = 0.05


class RunFailed(RuntimeError):
    """The continuation stopped; str() names the state reached."""


class StateLimitReached(RunFailed):
    """The run used up solver.stepping.max_states: the user's cap, not a stop of the solver."""


class StopRequested(KeyboardInterrupt):
    """Raised between steps after `request_stop` (from a signal handler)."""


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
    min_volume_ratio: float  # the smallest J anywhere in the cell
    contact_reach: float  # where the material on the glass came from (ContactState.reach)
    newton: tuple[NewtonReport, ...] = field(repr=False, default=())
    time: float | None = None  # protocol time (s); None in equilibrium runs
    fluid_outflow: float | None = None  # biphasic: volume / s leaving through the surface (Rp^3 / s, 2 pi dropped)
    fluid_expelled: float | None = None  # biphasic: its time integral since the tare (Rp^3, 2 pi dropped)


class AspirationRun:
    """Seat, then follow the loading; `on_state` receives each accepted State."""

    def __init__(
        self, scene: Scene, problem: AspirationProblem, equilibrium: Equilibrium, on_state: Callable[[State], None]
    ):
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
        self.step_factors: list[float] = []  # what the history's error monitors suggest
        self.expelled = 0.0  # fluid volume expelled since the tare (biphasic), Rp^3 / (2 pi)

    # -- the stages ----------------------------------------------------------------------------
    def seat(self) -> State:
        history = self.problem.history
        if history is not None:  # the tare is relaxed and drained: the experiments hold it for 60 s
            history.relax()
        tare = self.scales.stress(self.scene.loading.tare_pressure_Pa)
        try:
            reports = seat(self.eq, self.scales, self.scene.solver.seating.spring_E_per_Rp, tare)
        except SeatingFailed as exc:
            raise RunFailed(str(exc)) from None
        self.tare_tip = self.eq.tip()
        if history is not None:
            self.time = 0.0
        state = self.record(reports, requested=True)
        if history is not None:
            history.reset(self.problem.w)
        return state

    # -- one step ------------------------------------------------------------------------------
    def advance(self, set_knobs: Callable[[], None], border: Border | None = None) -> tuple[bool, list[NewtonReport]]:
        """Set the knobs for the next suction or time and solve from the last state (a secant
        predictor was measured to throw the contact onto other branches); with a border the
        suction is solved for (aspiration.solver.length_control). On failure the knobs and the
        state are restored."""
        saved = self.snapshot()
        set_knobs()
        ok, reports = self.eq.solve(border=border)
        if not ok:
            self.restore(saved)
        return ok, reports

    def snapshot(self) -> tuple[np.ndarray, float, float | None]:
        """The state and the knobs a step changes: to go back to with `restore`."""
        history = self.problem.history
        dt = None if history is None else float(history.dt.value)
        return self.problem.w.x.array.copy(), float(self.problem.knobs.suction.value), dt

    def restore(self, saved: tuple[np.ndarray, float, float | None]) -> None:
        values, suction, dt = saved
        self.problem.w.x.array[:] = values
        self.problem.w.x.scatter_forward()
        self.problem.knobs.suction.value = suction
        if dt is not None:
            self.problem.history.dt.value = dt

    def forget_rates(self) -> None:
        """The rate jumps here (a segment boundary, a pressure step): no error estimate across it."""
        if self.problem.history is not None:
            self.problem.history.forget_rates()

    def failed(self, controller, tried: float, where: str, goal: str, reports: list[NewtonReport]) -> None:
        """Cut the step back, or stop the run with one line naming the state reached."""
        if log.isEnabledFor(logging.DEBUG):
            for report in reports:
                log.debug("  Newton (%s): %s", report.reason, report.trace())
        try:
            controller.failed(tried)
        except StepTooSmall as exc:
            raise RunFailed(
                f"continuation stopped at {where} (L/Rp = {self.states[-1].length:.4g}) on the way to {goal}: "
                f"{exc} (last Newton: {_reason_and_place(reports[-1])}){self.crush_clause()}"
            ) from None
        log.debug("step from %s failed (%s): cut to %.3g", where, reports[-1].reason, controller.increment)

    def stability_clause(self) -> str:
        """Whether the last state is stable under the prescribed suction (aspiration.solver.stability):
        a limit point or a bifurcation shows as an unstable mode of the tangent; whether it is the
        model's or the mesh's, refinement tells (aspiration.mesh_check). Elastic scenes only."""
        if self.problem.history is not None or not self.states:
            return ""
        modes = TangentInertia(self.eq.loading).unstable_modes()
        at = f"at the last state (dp = {self.scales.to_Pa(self.states[-1].suction):.4g} Pa)"
        if modes is None:
            return f"; {at} the tangent is singular: on this mesh the state is at its stability limit"
        if modes > 0:
            return (
                f"; {at} the tangent has {modes} unstable mode{'s' if modes > 1 else ''}: on this mesh the state is "
                "past a limit point or a bifurcation, unstable under a prescribed suction (the model's if that stays "
                "put as the mesh is refined)"
            )
        return f"; {at} the tangent is stable: on this mesh nothing has given way there"

    def crush_clause(self) -> str:
        """What a stop means when the lip has squeezed material nearly flat under (S4). Above
        NEARLY_INCOMPRESSIBLE_NU kappa is over 3 E, far above the contact pressure, and the mixed
        pressure holds J near 1 at the Gauss points: J <= 0 at a node there is the mesh's."""
        last, material = self.states[-1], self.scene.material
        stiff_in_volume = material.poissons_ratio > NEARLY_INCOMPRESSIBLE_NU
        if last.min_volume_ratio >= CRUSHED_J or material.volumetric != "quadratic" or stiff_in_volume:
            return ""
        return (
            f"; the lip squeezes the cell to J = {last.min_volume_ratio:.2g} there: (S4)'s quadratic volumetric "
            "energy lets it crush material (its pressure stays below kappa as J -> 0); "
            "material.volumetric: log resists it (docs/robustness.md)"
        )

    def _warn_about_the_mesh(self, state: State) -> None:
        """Once per run each (per fit, whose solves share Equilibrium.warned): where the penalty
        lets the cell sink into the glass beyond the tolerance, or the mesh under the lip gives
        out, L from this state on carries more than the preset's mesh error. Elements inside out
        at a node (J <= 0 between the Gauss points) are the mesh, not the material; material from
        beyond the fine mouth band on the glass has coarser elements on the lip (the mesh check
        widens the band of a run that stops there). Not past the length the caller reads
        (Equilibrium.used_length)."""
        if state.length > self.eq.used_length:
            return
        band = self.scene.mesh.mouth_band_over_Rp
        if state.penetration > self.eq.max_penetration:
            self._warn_once(
                "penetration",
                "the penetration %.2e Rp exceeds solver.contact.max_penetration_over_Rp = %.1e (the CSV has it per "
                "state): refine the mouth or raise solver.contact.penalty_factor",
                state,
                state.penetration,
                self.eq.max_penetration,
            )
        if state.min_volume_ratio <= 0:
            self._warn_once(
                "inverted",
                "the lip turns the elements under it inside out (J = %.2g at a node; the CSV's min_volume_ratio "
                "has it per state): L from here on carries a mesh error beyond the preset's; refine "
                "mesh.mouth_size_over_Rp or mesh.surface_size_over_Rp",
                state,
                state.min_volume_ratio,
            )
        if outgrew(state.contact_reach, band):
            self._warn_once(
                "past band",
                "the material on the glass comes from %.2f Rp beyond the touch point, the end of the fine mouth "
                "band (mesh.mouth_band_over_Rp = %g; the CSV's contact_reach_over_Rp has it per state): L from "
                "here on carries the coarser mesh's error; widen the band (aspirate run repeats the run on a "
                "wider one)",
                state,
                state.contact_reach,
                band,
            )

    def _warn_once(self, key: str, what: str, state: State, *args) -> None:
        if key not in self.eq.warned:
            self.eq.warned.add(key)
            log.warning(f"at dp = %.4g Pa {what} (docs/robustness.md)", self.scales.to_Pa(state.suction), *args)

    def record(self, reports: list[NewtonReport], requested: bool) -> State:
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
            min_volume_ratio=eq.squeeze(),
            contact_reach=eq.contact.reach(),
            newton=tuple(reports),
            time=self.time,
            fluid_outflow=outflow,
            fluid_expelled=expelled,
        )
        self.states.append(state)
        self._warn_about_the_mesh(state)
        self.on_state(state)
        if self.problem.history is not None:
            self.step_factors = self.problem.history.commit(self.problem.w)
        self.step += 1
        if self.step > self.scene.solver.stepping.max_states:
            raise StateLimitReached(
                f"stalled: {self.step} converged states without finishing the loading (last: L/Rp = "
                f"{state.length:.4g}); raise solver.stepping.max_states if that is expected"
            )
        # every rank must stop at the same state, whichever got the signal first
        if self.problem.geometry.mesh.comm.allreduce(stop_requested(), op=MPI.LOR):
            raise StopRequested
        return state


def _reason_and_place(report: NewtonReport) -> str:
    """Why a solve failed and, where the residual says, where (ResidualLocation)."""
    return report.reason + (f"; {report.largest_residual}" if report.largest_residual else "")
