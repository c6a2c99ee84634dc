"""`aspirate sweep SWEEP.yaml`: many scenes from one base scene, spread over MPI ranks, resumable.

A sweep is a base scene plus either a grid (the cartesian product of dotted keys -> lists of
values) or a list of override mappings (`scenes:`). Every scene is validated before anything is
solved. The ranks are split into groups of `ranks_per_scene`, each on its own communicator;
pending scene i goes to group i % groups. Each scene runs in its own subdirectory, and the group
leader appends one row to `sweep.csv` as soon as it finishes. A second invocation skips the
scenes that already have a completed (or failed) row: see docs/sweeps.md.
"""

from __future__ import annotations

import copy
import csv
import fcntl
import gc
import hashlib
import io
import itertools
import json
import logging
import os
import re
import time
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, Literal

# PETSc initialises on import, collectively over COMM_WORLD: every rank imports the solver here,
# never only the rank that warms the JIT cache (that hangs the others).
import dolfinx_solver  # noqa: F401

from mpi4py import MPI
from pydantic import Field, model_validator

from aspiration.api import Simulation
from aspiration.io.outputs import directory_problem, rounded
from aspiration.model.config import (
    ConfigError,
    Scene,
    Strict,
    describe_error,
    format_key,
    parse_scene,
    read_yaml,
    set_dotted,
    validate_mapping,
)
from aspiration.model.scales import Scales
from aspiration.run import creep_summary, output_fields, run_scene, state_row
from aspiration.solver.driver import StopOnSignals

log = logging.getLogger("aspiration")
# Every group leader reports its own scenes; the "aspiration" logger speaks on rank 0 only.
progress_log = logging.getLogger("aspiration.studies.sweep")

SWEEP_CSV = "sweep.csv"
MANIFEST = "sweep.json"
# Scenes that share a form signature load the compiled forms that the warm-up left in the
# cache; the timeout only matters for a form the warm-up missed (dolfinx waits 10 s for another
# process's compile lock by default), and a compile under load can take longer.
JIT_OPTIONS = {"timeout": 120}
KEPT_STATUSES = ("completed", "failed")  # rows that survive a restart; "error" rows are rerun
MAX_ERROR_LINES = 10

# per-state numbers of aspiration.csv that a sweep can report at each requested pressure or time
Quantity = Literal[
    "length_over_Rp",
    "length_um",
    "newton_iterations",
    "penetration_over_Rp",
    "seal_radius_um",
    "volume_change",
    "max_stretch",
    "min_volume_ratio",
    "fluid_outflow_um3_per_s",
    "fluid_expelled_um3",
]


class SweepOutput(Strict):
    directory: str = "results/sweep"
    fields: bool = Field(False, description="fields.xdmf per scene: off by default, it costs time and disk")


class Sweep(Strict):
    base: str | dict[str, Any] = Field(description="a scene file (relative to the sweep file) or a scene mapping")
    common: dict[str, Any] = Field(default_factory=dict, description="dotted overrides applied to every scene")
    grid: dict[str, list[Any]] | None = None
    scenes: list[dict[str, Any]] | None = None
    output: SweepOutput = SweepOutput()
    ranks_per_scene: int = Field(1, ge=1)
    quantities: list[Quantity] = ["length_over_Rp", "length_um"]

    @model_validator(mode="after")
    def _one_kind(self) -> Sweep:
        if (self.grid is None) == (self.scenes is None):
            raise ValueError(
                "give exactly one of grid (a product of dotted keys -> lists) or scenes (a list of override mappings)"
            )
        for key, values in (self.grid or {}).items():
            if not values:
                raise ValueError(f"grid.{key} is empty: give at least one value")
        if self.scenes is not None and not self.scenes:
            raise ValueError("scenes is empty: give at least one override mapping ({} is the base itself)")
        return self

    def overrides(self) -> list[dict[str, Any]]:
        """The per-scene overrides, in sweep order (the grid's last key varies fastest)."""
        if self.scenes is not None:
            return [dict(s) for s in self.scenes]
        keys = list(self.grid)
        return [dict(zip(keys, values)) for values in itertools.product(*self.grid.values())]

    def override_keys(self) -> list[str]:
        if self.grid is not None:
            return list(self.grid)
        return list(dict.fromkeys(k for s in self.scenes for k in s))


@dataclass(frozen=True)
class SweepScene:
    index: int  # position in the sweep
    overrides: dict[str, Any]
    scene: Scene

    @property
    def id(self) -> str:
        return scene_id(self.overrides)

    @property
    def slug(self) -> str:
        parts = [f"{key.rsplit('.', 1)[-1]}-{_short(value)}" for key, value in self.overrides.items()]
        return re.sub(r"[^A-Za-z0-9.,+_-]", "", "_".join(parts))[:60] or "base"

    @property
    def directory(self) -> str:
        return f"{self.slug}-{self.id}"


def scene_id(overrides: dict[str, Any]) -> str:
    """Stable across runs and machines: a hash of the overrides as written."""
    text = json.dumps(overrides, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:10]


def _short(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list | tuple):
        return ",".join(_short(v) for v in value)
    return "map" if isinstance(value, dict) else str(value)


# -- reading and validating ---------------------------------------------------------------------


def parse_sweep(data: Any, source: str = "sweep") -> Sweep:
    if isinstance(data, dict) and "base" not in data and "cell" in data:
        raise ConfigError(
            f"{source}: this is a scene file, not a sweep (base plus grid or scenes): "
            f"run it with 'aspirate run {source}'"
        )
    # distinct lines only: a bad base fails both arms of its union, one line says it
    return validate_mapping(
        Sweep,
        data,
        f"{source}: the top level must be a mapping (base, grid or scenes, output, ...)",
        lambda err: f"{source}: {_describe(err)}",
    )


def _describe(err: dict) -> str:
    """describe_error against the Sweep, with what base, grid and scenes may be."""
    loc = [str(p) for p in err["loc"]]
    if (
        loc and loc[0] == "base" and err["type"] not in ("missing", "value_error")
    ):  # a union of str | dict: say what base may be
        return f"base = {err.get('input')!r}: must be a scene file name or a scene mapping"
    why = {"list_type": "must be a list of values", "dict_type": "must be a mapping of dotted keys to values"}
    if err["type"] in why:
        return f"{format_key(loc)} = {err.get('input')!r}: {why[err['type']]}"
    return describe_error(err, Sweep)


def load_sweep(path: Path) -> tuple[Sweep, dict, str]:
    """The sweep, the base scene as a mapping (not yet validated: overrides may complete it) and
    the name to report errors against."""
    sweep = parse_sweep(read_yaml(path), str(path))
    return (sweep, *base_scene_data(sweep, path.parent))


def base_scene_data(sweep: Sweep, folder: Path) -> tuple[dict, str]:
    if isinstance(sweep.base, dict):
        return copy.deepcopy(sweep.base), "base"
    path = folder / sweep.base
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping of sections (cell, pipette, ...)")
    return data, str(path)


def plan_scenes(sweep: Sweep, base: dict, source: str) -> list[SweepScene]:
    """Every scene of the sweep, validated; ConfigError has one line per problem, naming the
    scene (or the scenes, when several share it, as a bad base or `common` makes them)."""
    scenes, seen = [], {}
    problems: dict[str, list[tuple[int, dict]]] = {}  # message -> the scenes that have it
    for index, overrides in enumerate(sweep.overrides()):
        sid = scene_id(overrides)
        if sid in seen:
            problems.setdefault(f"repeats scene {seen[sid] + 1} (the same overrides)", []).append((index, overrides))
            continue
        seen[sid] = index
        try:
            scene = parse_scene(scene_data(sweep, base, overrides), source)
        except ConfigError as exc:
            for line in str(exc).splitlines():
                problems.setdefault(line.removeprefix(source + ": "), []).append((index, overrides))
            continue
        scenes.append(SweepScene(index, overrides, scene))
    if problems:
        lines = [f"{_which(where)}: {message}" for message, where in problems.items()]
        more = len(lines) - MAX_ERROR_LINES
        raise ConfigError("\n".join(lines[:MAX_ERROR_LINES] + ([f"... and {more} more"] if more > 0 else [])))
    return scenes


def _which(scenes: list[tuple[int, dict]]) -> str:
    if len(scenes) == 1:
        index, overrides = scenes[0]
        named = ", ".join(f"{k}={_short(v)}" for k, v in overrides.items())
        return f"scene {index + 1}" + (f" ({named})" if named else "")
    numbers = [str(i + 1) for i, _ in scenes]
    return f"scenes {', '.join(numbers[:5])}{', ...' if len(numbers) > 5 else ''} ({len(numbers)} scenes)"


def scene_data(sweep: Sweep, base: dict, overrides: dict) -> dict:
    """The base, then the sweep's output.fields, then `common`, then the scene's own overrides."""
    data = copy.deepcopy(base)
    set_dotted(data, "output.fields", sweep.output.fields)
    for key, value in [*sweep.common.items(), *overrides.items()]:
        set_dotted(data, key, copy.deepcopy(value))
    return data


def fingerprint(sweep: Sweep, base: dict) -> str:
    """What every scene shares: a resumed sweep must have the same, or its old rows are stale."""
    shared = {"base": base, "common": sweep.common, "fields": sweep.output.fields}
    return hashlib.sha1(json.dumps(shared, sort_keys=True, default=str).encode()).hexdigest()


# -- the CSV ------------------------------------------------------------------------------------


def requested_labels(scene: Scene) -> list[str]:
    """Where each requested state after the tare is reported: '240Pa', or '30s' in protocols."""
    loading = scene.loading
    if loading.protocol is None:
        return [f"{p:g}Pa" for p in loading.pressures_Pa]
    ends = loading.suction_history()[0][1:]
    return [f"{t:g}s" for t in sorted(set(ends) | set(scene.output.times_s or []))]


def columns(sweep: Sweep, scenes: list[SweepScene]) -> list[str]:
    labels = list(dict.fromkeys(label for s in scenes for label in requested_labels(s.scene)))
    timed = any(s.scene.loading.protocol is not None for s in scenes)
    return [
        "scene_id",
        *sweep.override_keys(),
        "status",
        *[f"{q}_at_{label}" for label in labels for q in sweep.quantities],
        "final_pressure_Pa",
        "final_length_over_Rp",
        "final_length_um",
        *(["jump_over_Rp", "jump_um", "creep_time_63_s"] if timed else []),
        "converged_states",
        "wall_time_s",
        "forms_s",
        "group",
        "directory",
        "message",
    ]


def result_row(item: SweepScene, quantities: list[str], result, status: str, message: str) -> dict:
    """One CSV row; result is a RunResult, or None when run_scene raised."""
    row: dict[str, Any] = {
        "scene_id": item.id,
        **item.overrides,
        "status": status,
        "message": message,
        "directory": item.directory,
    }
    if result is None:
        return row
    scales = Scales.of(item.scene)
    for state in result.requested[1:]:  # after the tare
        values = state_row(state, scales)
        # the same 6-digit label as the column: round-off of Pa -> G -> Pa does not show
        label = f"{values['pressure_Pa']:g}Pa" if state.time is None else f"{state.time:g}s"
        row.update({f"{q}_at_{label}": values[q] for q in quantities})
    if len(result.states) > 1:
        final = state_row(result.states[-1], scales)
        row.update(
            final_pressure_Pa=final["pressure_Pa"],
            final_length_over_Rp=final["length_over_Rp"],
            final_length_um=final["length_um"],
        )
    if item.scene.loading.protocol is not None:
        creep = creep_summary(result, scales)
        row.update({k: creep.get(k) for k in ("jump_over_Rp", "jump_um", "creep_time_63_s")})
    row.update(converged_states=len(result.states), forms_s=result.timings.get("jit_s"))
    return row


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return repr(rounded(value))  # 12 digits: serial and parallel sweeps compare to 1e-10
    if isinstance(value, list | dict):
        return json.dumps(value)
    return str(value)


def format_row(names: list[str], row: dict) -> str:
    text = io.StringIO()
    csv.writer(text).writerow([_cell(row.get(name)) for name in names])
    return text.getvalue()


def append_row(path: Path, names: list[str], row: dict) -> None:
    """Append one line; groups append concurrently, so lock, and make the row durable before
    the lock goes: a resumed sweep trusts every complete row it finds."""
    line = format_row(names, row)
    with open(path, "a", newline="") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def read_rows(path: Path) -> tuple[list[str], list[dict]]:
    if not path.exists():
        return [], []
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        return list(reader.fieldnames or []), list(reader)


def write_rows(path: Path, names: list[str], rows: list[dict]) -> None:
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w", newline="") as f:
        f.write(format_row(names, dict(zip(names, names))))
        for row in rows:
            f.write(format_row(names, row))
        f.flush()
        os.fsync(f.fileno())
    tmp.replace(path)


def prepare_output(out: Path, names: list[str], stamp: str, *, force: bool, retry_failed: bool) -> set[str]:
    """Rank 0, before any group starts: check that sweep.csv belongs to this sweep, rewrite it
    with the rows that will not be rerun, and return their scene ids."""
    problem = directory_problem(out)
    if problem is not None:
        raise ConfigError(problem)
    csv_path, manifest = out / SWEEP_CSV, out / MANIFEST
    if force:
        csv_path.unlink(missing_ok=True)
        manifest.unlink(missing_ok=True)
    header, rows = read_rows(csv_path)
    if rows or header:
        old = json.loads(manifest.read_text()).get("fingerprint") if manifest.exists() else None
        if old != stamp:
            raise ConfigError(
                f"{csv_path} was written by a sweep with another base scene, common overrides or "
                "output.fields: choose another --out (or output.directory), or pass --force to "
                "start over"
            )
        if header != names:
            raise ConfigError(
                f"{csv_path} has other columns than this sweep writes (other grid keys or quantities): "
                "choose another --out (or output.directory), or pass --force to start over"
            )
    kept = _rows_to_keep(rows, retry_failed)
    write_rows(csv_path, names, kept)
    manifest.write_text(json.dumps({"fingerprint": stamp, "columns": names}, indent=2) + "\n")
    return {row["scene_id"] for row in kept}


def _rows_to_keep(rows: list[dict], retry_failed: bool) -> list[dict]:
    """Completed rows, and failed ones unless retried: a failure is deterministic (the same
    inputs stop at the same state), an "error" (an exception: a full disk, a JIT timeout) may
    not be. A row cut short by a kill has no valid status and goes too. First row per id."""
    keep = ("completed",) if retry_failed else KEPT_STATUSES
    kept: dict[str, dict] = {}
    for row in rows:
        if row.get("status") in keep and row.get("scene_id"):
            kept.setdefault(row["scene_id"], row)
    return list(kept.values())


# -- the JIT warm-up ----------------------------------------------------------------------------


def form_signature(scene: Scene) -> tuple:
    """What changes the compiled forms. Numbers (moduli, sizes, pressures) enter as Constants or
    through the mesh, so scenes that differ only in numbers share every compiled form."""
    material = scene.material
    biphasic = material.model == "biphasic"
    return (
        material.model,
        getattr(material, "solid", None),
        material.energy,
        scene.mesh.element,
        scene.mesh.quadrature_degree,
        scene.output.fields,
        scene.solver.darcy.lumen_pressure if biphasic else None,
        material.volumetric,
        material.cortical_tension_N_per_m > 0,
    )


def warm_jit(scenes: list[Scene]) -> None:
    """Compile the forms of each distinct signature here, on COMM_SELF, so that concurrent
    groups load them from the cache instead of waiting on each other's compile locks."""
    distinct = {form_signature(s): s for s in reversed(scenes)}
    t0 = time.perf_counter()
    for signature, scene in distinct.items():
        try:
            simulation = Simulation(scene, MPI.COMM_SELF, jit_options=JIT_OPTIONS)
            if scene.output.fields:
                output_fields(simulation.problem, simulation.equilibrium, Scales.of(scene))
        except Exception as exc:  # the scene will meet it again and report it in its row
            log.warning("JIT warm-up of %s failed: %s: %s", signature, type(exc).__name__, exc)
    log.info(
        "warmed the JIT cache for %d form signature%s in %.1f s",
        len(distinct),
        "s"[len(distinct) == 1 :],
        time.perf_counter() - t0,
    )


# -- running ------------------------------------------------------------------------------------


@dataclass
class SweepRun:
    sweep: Sweep
    scenes: list[SweepScene]
    out: Path
    verbose: bool = False

    @cached_property
    def names(self) -> list[str]:
        """The columns of sweep.csv."""
        return columns(self.sweep, self.scenes)


OUTCOMES = ("completed", "failed", "interrupted")  # in order of gravity


def run_sweep(run: SweepRun, *, force: bool = False, retry_failed: bool = False, stamp: str = "") -> str:
    """Solve the pending scenes (validated already). Returns the outcome, the same on every rank:
    "completed", "failed" (sweep.csv holds a scene that did not complete) or "interrupted";
    raises ConfigError for a rank count or an output directory that does not fit."""
    world = MPI.COMM_WORLD
    size = run.sweep.ranks_per_scene
    if world.size % size:
        raise ConfigError(
            f"ranks_per_scene = {size} does not divide the {world.size} MPI ranks: run on a multiple of {size} ranks"
        )
    done = _setup(run, world, force, retry_failed, stamp)
    if isinstance(done, str):
        raise ConfigError(done)
    pending = [s for s in run.scenes if s.id not in done]
    log.info(
        "sweep: %d scenes, %d already in %s, %d to run on %d group%s of %d rank%s",
        len(run.scenes),
        len(run.scenes) - len(pending),
        run.out / SWEEP_CSV,
        len(pending),
        world.size // size,
        "s"[world.size // size == 1 :],
        size,
        "s"[size == 1 :],
    )
    with StopOnSignals() as stop:
        if world.rank == 0 and pending:
            warm_jit([s.scene for s in pending])
        world.barrier()
        interrupted = world.allreduce(stop.asked, op=MPI.LOR)
        failed = False
        if not interrupted:
            group = world.Split(color=world.rank // size, key=world.rank)
            try:
                interrupted, failed = _run_group(run, pending, group, world.rank // size, world.size // size, stop)
            finally:
                group.Free()
    world.barrier()  # every group's last scene is written before rank 0 reads them all
    # failed rows kept from earlier runs count as much as this run's: a rerun with nothing left
    # to do is not a success while sweep.csv holds a scene that did not complete
    if world.rank == 0 and _report(run) > 0:
        failed = True
    if world.rank == 0:
        _picture(run)
    outcome = 2 if interrupted else 1 if failed else 0
    return OUTCOMES[world.allreduce(outcome, op=MPI.MAX)]  # the worst outcome of any group


def _setup(run: SweepRun, world, force: bool, retry_failed: bool, stamp: str) -> set[str] | str:
    """Rank 0 prepares the directory; every rank gets the done ids, or the error message."""
    result: set[str] | str = set()
    if world.rank == 0:
        try:
            result = prepare_output(run.out, run.names, stamp, force=force, retry_failed=retry_failed)
        except (ConfigError, OSError) as exc:
            result = str(exc) if isinstance(exc, ConfigError) else f"{run.out}: {exc.strerror or exc}"
    return world.bcast(result, root=0)


def _run_group(run: SweepRun, pending: list[SweepScene], group, index: int, groups: int, stop: StopOnSignals):
    """This group's share, in order: pending scene i belongs to group i % groups."""
    mine = pending[index::groups]
    failed = False
    for n, item in enumerate(mine, 1):
        if group.allreduce(stop.asked, op=MPI.LOR):  # the whole group stops at the same scene
            return True, failed
        try:
            row = _run_one(run, item, group)
        except KeyboardInterrupt:
            if group.rank == 0:
                progress_log.info("[group %d] interrupted %s: it reruns next time", index, item.directory)
            return True, failed
        row["group"] = index
        failed |= row["status"] != "completed"
        if group.rank == 0:
            append_row(run.out / SWEEP_CSV, run.names, row)
            progress_log.info(
                "[group %d, %d/%d] %s: %s in %.1f s%s",
                index,
                n,
                len(mine),
                item.directory,
                row["status"],
                row["wall_time_s"],
                _headline(row, item),
            )
        gc.collect()  # PETSc objects of the last scene go now, at the same point on every rank
    return False, failed


def _run_one(run: SweepRun, item: SweepScene, group) -> dict:
    t0 = time.perf_counter()
    logger = logging.getLogger("aspiration")
    level = logger.level
    if not run.verbose:  # one line per scene instead of one per state
        logger.setLevel(max(level, logging.WARNING))
    try:
        result = run_scene(item.scene, run.out / item.directory, comm=group, jit_options=JIT_OPTIONS, force=True)
        status, message = result.status, result.message
    except Exception as exc:  # a bug or a library error in one scene: record it, go on with the rest
        result, status, message = None, "error", f"{type(exc).__name__}: {exc}"
        progress_log.debug("%s raised", item.directory, exc_info=True)  # -v: the traceback
    finally:
        logger.setLevel(level)
    row = result_row(item, run.sweep.quantities, result, status, message.replace("\n", " "))
    row["wall_time_s"] = time.perf_counter() - t0
    return row


def _headline(row: dict, item: SweepScene) -> str:
    if row.get("final_length_over_Rp") is None:
        return f": {row['message']}" if row["message"] else ""
    where = f"{row['final_pressure_Pa']:.4g} Pa" if item.scene.loading.protocol is None else "the end"
    return f", L/Rp = {row['final_length_over_Rp']:.5f} at {where}" + (f": {row['message']}" if row["message"] else "")


SWEEP_PNG = "sweep.png"


def _picture(run: SweepRun) -> None:
    """sweep.png: every scene's L/Rp curve, labelled by its overrides."""
    from aspiration.post.plots import plot_sweep

    scenes = [
        (
            ", ".join(f"{k.rsplit('.', 1)[-1]}={_short(v)}" for k, v in s.overrides.items()) or "base",
            run.out / s.directory,
        )
        for s in run.scenes
    ]
    try:
        log.info("wrote %s", plot_sweep(scenes, run.out / SWEEP_PNG))
    except OSError as exc:  # the rows are what matters; a picture that cannot be written is a warning
        log.warning("could not write %s: %s", run.out / SWEEP_PNG, exc.strerror or exc)


def _report(run: SweepRun) -> int:
    """Log what sweep.csv holds for this sweep; returns the number of its rows that did not complete."""
    _, rows = read_rows(run.out / SWEEP_CSV)
    ids = {s.id for s in run.scenes}
    statuses = [r["status"] for r in rows if r["scene_id"] in ids]
    counts = ", ".join(f"{statuses.count(s)} {s}" for s in dict.fromkeys(statuses)) or "none finished"
    missing = len(ids) - len(statuses)
    log.info(
        "sweep: %d scenes: %s%s; results in %s",
        len(ids),
        counts,
        f", {missing} not run (interrupted: run again to resume)" if missing else "",
        run.out / SWEEP_CSV,
    )
    return sum(status != "completed" for status in statuses)
