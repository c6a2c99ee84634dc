"""The Python API: one scene in, its states and final fields out, nothing written to disk.

    import aspiration
    scene = aspiration.load_scene("examples/elastic.yaml")
    solution = aspiration.solve(scene)
    for p, L in zip(solution.pressure_Pa, solution.length_um):
        print(f"{p:6.1f} Pa  L = {L:.3f} um")

`solve` is `Simulation(scene).solve()`. A `Simulation` holds the geometry, the problem and the
equilibrium solver, built once; `aspirate run`, the fit and the sweep use it and add their
outputs through the observer, which receives every accepted `State` as it is computed.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from os import PathLike

import dolfinx_solver  # noqa: F401

import numpy as np
from dolfinx import fem
from mpi4py import MPI

from aspiration.model.config import Scene, load_scene, parse_scene
from aspiration.model.geometry import Geometry, build_geometry
from aspiration.model.problem import AspirationProblem, build_problem
from aspiration.model.scales import Scales
from aspiration.solver.driver import AspirationRun, RunFailed, State, StateLimitReached, StopRequested
from aspiration.solver.equilibrium import Equilibrium
from aspiration.solver.protocol import follow_loading

__all__ = ["Simulation", "Solution", "State", "StopSolve", "solve"]

Observer = Callable[[State], None]


class StopSolve(Exception):
    """Raised by an observer to end the solve after the state it was given (status "stopped")."""


@dataclass
class Solution:
    """What a solve reached. status is "completed", "failed" (the continuation or the seating
    stopped: message names the state reached), "stopped" (the observer raised StopSolve) or
    "interrupted" (Ctrl-C or SIGTERM). The fields are those of the last state in `states`,
    except after an interrupt that landed inside a Newton solve (`fields_are_last_state`)."""

    scene: Scene
    problem: AspirationProblem
    states: list[State]
    status: str = "completed"
    message: str = ""
    markers: list[tuple[str, State]] = field(default_factory=list)  # (segment end label, state), protocols
    timings: dict[str, float] = field(default_factory=dict)
    fields_are_last_state: bool = True
    capped: bool = False  # failed at solver.stepping.max_states, the user's cap, not a stop of the solver

    @property
    def completed(self) -> bool:
        return self.status == "completed"

    @property
    def requested(self) -> list[State]:
        """The tare state and each requested pressure or output time, in order."""
        return [s for s in self.states if s.requested]

    @property
    def pressure_Pa(self) -> np.ndarray:
        """Total suction of each requested state after the tare (Pa)."""
        scales = Scales.of(self.scene)
        return np.array([scales.to_Pa(s.suction) for s in self.requested[1:]])

    @property
    def length_um(self) -> np.ndarray:
        """Aspirated length from the tare state of each requested state after the tare (um)."""
        scales = Scales.of(self.scene)
        return np.array([scales.to_um(s.length) for s in self.requested[1:]])

    @property
    def time_s(self) -> np.ndarray | None:
        """Protocol time of each requested state after the tare; None for equilibrium runs."""
        return None if self.scene.loading.protocol is None else np.array([s.time for s in self.requested[1:]])

    def displacement_um(self) -> fem.Function:
        """The final displacement on its own (collapsed) P2 space, in um, reference mesh in Rp."""
        u = self.problem.w.sub(0).collapse()
        u.x.array[:] *= Scales.of(self.scene).length_um
        u.name = "displacement_um"
        return u


class Simulation:
    """The scene's geometry, problem and equilibrium solver, built once. `geometry` reuses a mesh
    built for another scene with the same cell, pipette and mesh sections (the fit does)."""

    def __init__(
        self,
        scene: Scene,
        comm: MPI.Comm = MPI.COMM_WORLD,
        *,
        geometry: Geometry | None = None,
        jit_options: dict | None = None,
    ):
        self.scene = scene
        self.timings: dict[str, float] = {}
        t0 = time.perf_counter()
        self.geometry = geometry if geometry is not None else build_geometry(scene, comm)
        self.timings["mesh_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        self.problem = build_problem(scene, self.geometry)
        self.equilibrium = Equilibrium(self.problem, scene, jit_options)
        self.timings["jit_s"] = time.perf_counter() - t0

    def solve(self, observer: Observer | None = None) -> Solution:
        """Seat the cell under the tare, then follow the loading. Errors in the input or bugs
        raise; a loading that cannot be followed is a Solution with status "failed"."""
        run = AspirationRun(self.scene, self.problem, self.equilibrium, observer or (lambda state: None))
        solution = Solution(self.scene, self.problem, run.states, markers=run.markers, timings=self.timings)
        t0 = time.perf_counter()
        try:
            run.seat()
            follow_loading(run)
        except RunFailed as exc:
            solution.status, solution.message = "failed", str(exc)
            solution.capped = isinstance(exc, StateLimitReached)
        except StopSolve as exc:
            solution.status, solution.message = "stopped", str(exc) or "stopped by the observer"
        except KeyboardInterrupt as exc:
            solution.status = "interrupted"
            solution.message = f"interrupted after {len(run.states)} converged states"
            # asked between two states, or a second Ctrl-C inside a solve (the state half-way)
            solution.fields_are_last_state = isinstance(exc, StopRequested)
        finally:
            self.timings["solve_s"] = time.perf_counter() - t0
        return solution


def solve(
    scene: Scene | Mapping | str | PathLike, comm: MPI.Comm = MPI.COMM_WORLD, *, observer: Observer | None = None
) -> Solution:
    """Solve one scene: a Scene, a mapping as in a config file, or the path of one."""
    if isinstance(scene, (str, PathLike)):
        scene = load_scene(scene)
    elif isinstance(scene, Mapping):
        scene = parse_scene(dict(scene))
    return Simulation(scene, comm).solve(observer)
