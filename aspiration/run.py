"""One scene from config to results: geometry, problem, seating, loading, outputs."""

from __future__ import annotations

import logging
import math
import shutil
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import dolfinx_solver  # noqa: F401

import ufl
from dolfinx import fem
from dolfinx.mesh import Mesh
from mpi4py import MPI

from aspiration import mesh_check
from aspiration.api import Simulation
from aspiration.io.logs import WarningTally
from aspiration.io.outline import write_pipette_outline
from aspiration.io.outputs import CsvLog, FieldLog, OutputField, make_directory, versions, write_json
from aspiration.model.config import Hold, Ramp, Scene
from aspiration.model.problem import AspirationProblem
from aspiration.model.scales import Scales
from aspiration.solver.driver import Equilibrium, State

log = logging.getLogger("aspiration")


@dataclass
class RunResult:
    scene: Scene
    states: list[State]
    timings: dict[str, float]
    status: str = "completed"
    message: str = ""
    counts: dict[str, int] = field(default_factory=dict)
    markers: list = field(default_factory=list)  # (label, State) at protocol segment ends
    warnings: list[dict] = field(default_factory=list)  # {message, count}: what the run warned about
    field_times: list[float] = field(default_factory=list)  # the times of fields.xdmf and fields.pvd, in order
    mesh_check: list = field(default_factory=list)  # mesh_check.Attempt of each attempt, the result's last
    capped: bool = False  # failed at solver.stepping.max_states (not repeated on a finer mesh)

    @property
    def requested(self) -> list[State]:
        return [s for s in self.states if s.requested]


def output_fields(problem: AspirationProblem, eq: Equilibrium, scales: Scales) -> list[OutputField]:
    """Displacement, pressure (the fluid's in a biphasic cell), contact pressure and Cauchy
    stress; its elastic and Maxwell parts where the solid has a Maxwell mode; the Darcy flux and
    the volume ratio J in a biphasic cell. In um, Pa and um/s."""
    mesh = problem.geometry.mesh

    def space(shape=()):
        return fem.functionspace(mesh, ("Lagrange", 2, shape) if shape else ("Lagrange", 2))

    def named(fs, name):
        return fem.Function(fs, name=name)

    stress_space = space((3, 3))

    def tensor(expr, name):
        return OutputField(
            named(stress_space, name), fem.Expression(expr, stress_space.element.interpolation_points), scales.stress_Pa
        )

    biphasic = problem.darcy is not None
    fields = [
        OutputField(named(space((2,)), "displacement_um"), problem.w.sub(0), scales.length_um),
        OutputField(
            named(space(), "fluid_pressure_Pa" if biphasic else "pressure_Pa"), problem.w.sub(1), scales.stress_Pa
        ),
        OutputField(named(space(), "contact_pressure_Pa"), eq.contact.pressure_expression, scales.stress_Pa),
        tensor(problem.cauchy_stress(), "cauchy_stress_Pa"),
    ]
    if problem.maxwell is not None:  # (S6): the total is the sum of these two
        fields += [
            tensor(problem.elastic_stress(), "elastic_stress_Pa"),
            tensor(problem.maxwell.stress, "maxwell_stress_Pa"),
        ]
    if biphasic:  # (S10) flux in the current configuration, and the volume ratio J
        F = problem.deformation_gradient
        vector, scalar = space((2,)), space()
        fields += [
            OutputField(
                named(vector, "darcy_flux_um_per_s"),
                fem.Expression(problem.darcy.current_flux(F, problem.pressure), vector.element.interpolation_points),
                scales.length_um,
            ),
            OutputField(
                named(scalar, "volume_ratio"), fem.Expression(ufl.det(F), scalar.element.interpolation_points), 1.0
            ),
        ]
    return fields


def state_row(state: State, scales: Scales) -> dict:
    volume_um3 = 2 * math.pi * scales.length_um**3  # nondimensional volumes carry R, not 2 pi
    fluid = state.fluid_outflow is not None
    return {
        "step": state.step,
        "time_s": state.time,  # None (empty) in equilibrium runs
        "pressure_Pa": scales.to_Pa(state.suction),
        "length_um": scales.to_um(state.length),
        "length_over_Rp": state.length,
        "newton_iterations": state.iterations,
        "requested": state.requested,
        "penetration_over_Rp": state.penetration,
        "seal_radius_um": scales.to_um(state.seal_radius),
        "volume_change": state.volume_change,
        "max_stretch": state.max_stretch,
        "min_volume_ratio": state.min_volume_ratio,
        "contact_reach_over_Rp": state.contact_reach,
        "fluid_outflow_um3_per_s": volume_um3 * state.fluid_outflow if fluid else None,
        "fluid_expelled_um3": volume_um3 * state.fluid_expelled if fluid else None,
    }


class OutputExists(FileExistsError):
    """The output directory already holds results; str() is one line."""


RESULT_FILES = ("aspiration.csv", "summary.json", "fields.xdmf", "fields.pvd")
ATTEMPTS = "attempts"  # the mesh check's earlier attempts, one directory each


def run_scene(
    scene: Scene,
    out_dir: str | Path,
    comm: MPI.Comm = MPI.COMM_WORLD,
    jit_options: dict | None = None,
    force: bool = False,
) -> RunResult:
    """Run the scene, writing as it goes. Refuses to overwrite earlier results unless force
    (OutputExists), and an output directory it cannot create (outputs.OutputError).
    An interruption (KeyboardInterrupt, or SIGTERM turned into one by the CLI) still writes
    summary.json with status "interrupted" and propagates."""
    out = Path(out_dir)
    if not force and any((out / name).exists() for name in RESULT_FILES):
        raise OutputExists(
            f"{out} already holds results: choose another --out (or output.directory), "
            "or pass --force to overwrite them"
        )
    make_directory(out, comm)
    if comm.rank == 0 and (out / ATTEMPTS).exists():  # an earlier run's, overwritten with it
        shutil.rmtree(out / ATTEMPTS)
    tally = WarningTally()
    try:
        with tally:
            return _check_stops(scene, out, comm, jit_options, tally)
    finally:
        tally.repeat("the run")


def _check_stops(scene: Scene, out: Path, comm: MPI.Comm, jit_options: dict | None, tally: WarningTally) -> RunResult:
    """The run, and where it stops or its contact outgrows the mouth band, the same run on a wider
    band or finer meshes (aspiration.mesh_check) until one completes inside its band or the check
    runs out; the last attempt's files are the run's."""
    check = mesh_check.MeshCheck.of(scene)
    attempt_scene = scene
    while True:
        result = _solve_and_write(attempt_scene, out, comm, jit_options, tally, check)
        if check is None or result.status not in ("completed", "failed") or result.capped or check.done:
            return result
        attempt_scene = check.next_scene(scene)
        outgrew = check.attempts[-1].outgrew_band
        log.info(
            "%s; repeating the run with mouth %.3g Rp and a mouth band of %.3g Rp: %s",
            result.message.split(";")[0] or result.status,
            attempt_scene.mesh.mouth_size_over_Rp,
            attempt_scene.mesh.mouth_band_over_Rp,
            "its contact had reached the end of the band" if outgrew else "to tell the mesh's stop from the model's",
        )
        _keep_attempt(out, check.attempts[-1], scene.mesh.mouth_band_over_Rp, comm)
        tally.counts.clear()  # each attempt's summary counts its own warnings


def _keep_attempt(out: Path, attempt: mesh_check.Attempt, band_over_Rp: float, comm: MPI.Comm) -> None:
    """Move an earlier attempt's results (it stopped, or its contact outgrew the band) into
    attempts/mouth-<size>Rp/ (-band-<band>Rp where the check widened the scene's band; the
    outline stays)."""
    comm.barrier()
    if comm.rank == 0:
        kept = out / ATTEMPTS / attempt.directory(band_over_Rp)
        kept.mkdir(parents=True, exist_ok=True)
        for path in out.iterdir():
            if path.is_file() and (path.name in RESULT_FILES or path.name.startswith("fields")):
                path.replace(kept / path.name)
    comm.barrier()


def _solve_and_write(
    scene: Scene,
    out: Path,
    comm: MPI.Comm,
    jit_options: dict | None,
    tally: WarningTally,
    check: mesh_check.MeshCheck | None,
) -> RunResult:
    write_pipette_outline(out, scene, comm)
    scales = Scales.of(scene)
    simulation = Simulation(scene, comm, jit_options=jit_options)
    problem, eq, timings = simulation.problem, simulation.equilibrium, simulation.timings
    t0 = time.perf_counter()
    fields = output_fields(problem, eq, scales) if scene.output.fields else []
    timings["jit_s"] += time.perf_counter() - t0
    counts = {
        "cells": simulation.geometry.num_cells,
        "dofs": problem.W.dofmap.index_map.size_global * problem.W.dofmap.index_map_bs,
    }
    log.info(
        "mesh %d cells (%s), %d dofs; mesh %.2f s, forms %.2f s",
        counts["cells"],
        scene.mesh.element,
        counts["dofs"],
        timings["mesh_s"],
        timings["jit_s"],
    )

    recorder = StateRecorder(scene, scales, out, comm, simulation.geometry.mesh, fields)
    result = RunResult(scene, recorder.states, timings, counts=counts)
    try:
        solution = simulation.solve(recorder)
    except Exception as exc:  # a bug or a library error: say so in the summary, then propagate
        result.status, result.message = "error", f"{type(exc).__name__}: {exc}"
        raise
    else:
        result.status, result.message, result.markers = solution.status, solution.message, solution.markers
        result.capped = solution.capped
        _record_attempt(result, scales, check)
        if solution.fields_are_last_state:  # failed or stopped between states
            recorder.write_last_state()  # what the run reached, for ParaView and the plots
    finally:
        recorder.close()
        timings["solve_s"] = timings.get("solve_s", 0.0) - recorder.io_seconds
        timings["io_s"] = recorder.io_seconds
        result.warnings = tally.as_list()
        result.field_times = recorder.field_times
        write_json(out / "summary.json", summary(result, scales, eq), comm)
    if result.status == "interrupted":
        raise KeyboardInterrupt(result.message)  # the CLI's exit code 130, after the summary is written
    return result


class StateRecorder:
    """Called with each state as it is computed: writes its CSV row, the fields of a requested
    state, and a progress line, and times the writing."""

    def __init__(self, scene: Scene, scales: Scales, out: Path, comm: MPI.Comm, mesh: Mesh, fields: list[OutputField]):
        self.states: list[State] = []
        self.io_seconds = 0.0
        self._scales = scales
        self._progress = Progress(scene, scales)
        self._csv = CsvLog(out / "aspiration.csv", comm)
        self._fields = FieldLog(out / "fields.xdmf", mesh, fields, scales.length_um) if fields else None
        self._written_steps: set[int] = set()

    def __call__(self, state: State) -> None:
        t = time.perf_counter()
        self.states.append(state)
        self._csv.write(state_row(state, self._scales))
        if state.requested:
            self._write_fields(state)
        self.io_seconds += time.perf_counter() - t
        when = f"t = {state.time:8.3f} s  " if state.time is not None else ""
        log.info(
            "%sdp = %7.2f Pa  L/Rp = %.5f  Newton %2d  %s%s",
            when,
            self._scales.to_Pa(state.suction),
            state.length,
            state.iterations,
            self._progress.line(state),
            "  *" if state.requested else "",
        )

    def write_last_state(self) -> None:
        """The fields of the last state, unless they are written already."""
        if self.states and self.states[-1].step not in self._written_steps:
            self._write_fields(self.states[-1])

    def _write_fields(self, state: State) -> None:
        """XDMF time: protocol time, or for equilibria k for the k-th requested state (0 the tare)
        and k + 0.5 for a continuation state after it (the last one of a run cut short)."""
        if self._fields is None:
            return
        requested = sum(s.requested for s in self.states if s.step <= state.step) - 1
        self._fields.write(state.time if state.time is not None else requested + (0.0 if state.requested else 0.5))
        self._written_steps.add(state.step)

    @property
    def field_times(self) -> list[float]:
        return self._fields.written if self._fields is not None else []

    def close(self) -> None:
        self._csv.close()
        if self._fields is not None:
            self._fields.close()


class Progress:
    """Fraction done and an ETA from the elapsed time: protocol time, or the suction reached."""

    def __init__(self, scene: Scene, scales: Scales):
        loading = scene.loading
        self.duration = loading.duration_s if loading.protocol is not None else None
        self.tare = scales.stress(loading.tare_pressure_Pa)
        targets = [scales.stress(p) for p in loading.pressures_Pa or []]
        self.span = sum(abs(b - a) for a, b in zip([self.tare, *targets[:-1]], targets)) if targets else 0.0
        self.travelled, self.last = 0.0, self.tare
        self.start = time.perf_counter()

    def fraction(self, state: State) -> float:
        if self.duration is not None:
            return (state.time or 0.0) / self.duration if self.duration > 0 else 1.0
        self.travelled += abs(state.suction - self.last)
        self.last = state.suction
        return self.travelled / self.span if self.span > 0 else 1.0

    def line(self, state: State) -> str:
        done = min(max(self.fraction(state), 0.0), 1.0)
        elapsed = time.perf_counter() - self.start
        eta = f"ETA {elapsed * (1 - done) / done:5.1f} s" if done > 0.01 else "ETA   ..."
        return f"[{100 * done:5.1f}%  step {state.step:4d}  {eta}]"


def _record_attempt(result: RunResult, scales: Scales, check: mesh_check.MeshCheck | None) -> None:
    """Give this run to the mesh check; once the check is over, its verdict joins the message."""
    if check is None or result.capped or result.status not in ("completed", "failed"):
        return
    mesh, states = result.scene.mesh, result.states
    highest = max(states, key=lambda s: s.suction) if states else None
    reach = max((s.contact_reach for s in states), default=0.0)
    verdict = check.record(
        mesh_check.Attempt(
            check.level,
            mesh.mouth_size_over_Rp,
            mesh.mouth_band_over_Rp,
            result.status,
            scales.to_Pa(highest.suction) if highest else 0.0,
            states[-1].length if states else 0.0,
            reach,
        )
    )
    result.mesh_check = list(check.attempts)
    if verdict:
        result.message = f"{result.message}; {verdict}" if result.message else verdict


def summary(result: RunResult, scales: Scales, eq: Equilibrium) -> dict:
    states = result.states

    def point(s):
        out = {
            "pressure_Pa": scales.to_Pa(s.suction),
            "length_um": scales.to_um(s.length),
            "length_over_Rp": s.length,
            "newton_iterations": s.iterations,
            "penetration_over_Rp": s.penetration,
        }
        return out if s.time is None else {"time_s": s.time, **out}

    requested = [point(s) for s in result.requested[1:]]
    solvers = {
        name: {
            "solves": s.stats.solves,
            "failures": s.stats.failures,
            "iterations": s.stats.iterations,
            "seconds": s.stats.seconds,
        }
        for name, s in (("loading", eq.loading), ("seating", eq.seating))
    }
    return {
        "status": result.status,
        "message": result.message,
        "inputs": result.scene.model_dump(mode="json"),
        "scales": {"Rp_um": scales.length_um, "G_Pa": scales.stress_Pa},
        "final": point(states[-1]) if len(states) > 1 else None,
        "equilibria" if result.scene.loading.protocol is None else "requested_times": requested,
        **({"creep": creep_summary(result, scales)} if result.scene.loading.protocol is not None else {}),
        "converged_states": len(states),
        "field_times": result.field_times,
        "max_penetration_over_Rp": max((s.penetration for s in states), default=None),
        # the solver warns once; this counts every state it accepted above the tolerance
        "states_over_penetration_tolerance": sum(
            s.penetration > result.scene.solver.contact.max_penetration_over_Rp for s in states
        ),
        "warnings": result.warnings,
        "wall_time_s": result.timings,
        "newton": solvers,
        "mesh": result.counts,
        **({"mesh_check": [asdict(a) for a in result.mesh_check]} if result.mesh_check else {}),
        "versions": versions(),
    }


def creep_summary(result: RunResult, scales: Scales) -> dict:
    """The jump at the end of the first ramp, L at the end of every hold, and the effective creep
    time: from the end of the first ramp to 63% of the creep over the hold that follows it."""
    protocol = result.scene.loading.protocol
    ends = dict(result.markers)
    out: dict = {"holds": []}
    for index, segment in enumerate(protocol):
        state = ends.get(f"segment {index} end")
        if state is None:
            break
        if isinstance(segment, Ramp) and "jump_over_Rp" not in out:
            out["jump_over_Rp"], out["jump_um"], jump_index = state.length, scales.to_um(state.length), index
        if isinstance(segment, Hold):
            out["holds"].append(
                {"end_s": state.time, "length_over_Rp": state.length, "length_um": scales.to_um(state.length)}
            )
    hold_end = ends.get(f"segment {jump_index + 1} end") if "jump_over_Rp" in out else None
    if hold_end is not None and isinstance(protocol[jump_index + 1], Hold):
        start = ends[f"segment {jump_index} end"]
        target = start.length + 0.63 * (hold_end.length - start.length)
        hold = [s for s in result.states if start.time <= s.time <= hold_end.time]
        out["creep_time_63_s"] = _crossing_time(hold, target, start.time)
    return out


def _crossing_time(states, target: float, origin: float) -> float | None:
    """First time (from origin) at which L crosses target, linearly interpolated."""
    for a, b in zip(states[:-1], states[1:]):
        if (a.length - target) * (b.length - target) <= 0 and a.length != b.length:
            return a.time + (target - a.length) / (b.length - a.length) * (b.time - a.time) - origin
    return None
