"""Results written as the run goes: aspiration.csv row by row, fields.xdmf state by state,
summary.json at the end (and on failure). A run that stops keeps everything it finished."""

from __future__ import annotations

import csv
import json
import math
import os
import platform
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import dolfinx_solver  # noqa: F401

import dolfinx
from dolfinx import fem
from dolfinx.io import VTKFile, XDMFFile
from mpi4py import MPI

CSV_COLUMNS = (
    "step",
    "time_s",
    "pressure_Pa",
    "length_um",
    "length_over_Rp",
    "newton_iterations",
    "requested",
    "penetration_over_Rp",
    "seal_radius_um",
    "volume_change",
    "max_stretch",
    "min_volume_ratio",
    "contact_reach_over_Rp",
    "fluid_outflow_um3_per_s",
    "fluid_expelled_um3",
)


class OutputError(RuntimeError):
    """An output directory that cannot be created or written; str() is one line."""


def directory_problem(path: Path) -> str | None:
    """Create `path` with its parents; None if it is there now, else the one line that says
    why not (a file stands there or on the way, or the place is not writable)."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        return f"{path}: a file stands there (or on the way there): choose another output directory"
    except OSError as exc:
        return f"{path}: cannot create the output directory ({exc.strerror or exc})"
    if not os.access(path, os.W_OK | os.X_OK):
        return f"{path}: the output directory is not writable"
    return None


def make_directory(path: Path, comm: MPI.Comm) -> None:
    """directory_problem on rank 0; every rank raises the same OutputError (none waits for a
    rank that gave up)."""
    problem = directory_problem(path) if comm.rank == 0 else None
    problem = comm.bcast(problem, root=0)
    if problem is not None:
        raise OutputError(problem)


class CsvLog:
    """One row per converged state, flushed at once (rank 0 writes)."""

    def __init__(self, path: Path, comm: MPI.Comm):
        self._file = open(path, "w", newline="") if comm.rank == 0 else None
        self._writer = csv.DictWriter(self._file, CSV_COLUMNS) if self._file else None
        if self._writer:
            self._writer.writeheader()
            self._file.flush()

    def write(self, row: dict) -> None:
        if self._writer:
            self._writer.writerow({k: _fmt(row.get(k)) for k in CSV_COLUMNS})
            self._file.flush()

    def close(self) -> None:
        if self._file:
            self._file.close()


def _fmt(value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, float):
        return f"{value:.10g}"
    return str(value)


@dataclass
class OutputField:
    """A named, unit-scaled copy of a nodal function for the writer."""

    function: fem.Function
    source: object  # a Function or Expression to interpolate from
    scale: float

    def refresh(self) -> None:
        self.function.interpolate(self.source)
        self.function.x.array[:] *= self.scale


class FieldLog:
    """fields.xdmf and fields.pvd, state by state. The mesh is in um, like the displacement, so
    that ParaView's Warp By Vector needs no scale factor. fields.xdmf holds the quadratic mesh
    once and one collection per field (the files `aspirate plot` reads); fields.pvd holds, at
    every state, one dataset with every field on the P2 nodes (what ParaView opens in one go:
    one block carrying all arrays)."""

    def __init__(self, path: Path, mesh: dolfinx.mesh.Mesh, fields: list[OutputField], length_um: float):
        self._xdmf = XDMFFile(mesh.comm, str(path), "w")
        self._pvd, self._comm = path.with_suffix(".pvd"), mesh.comm
        self._vtk = VTKFile(mesh.comm, str(self._pvd), "w")
        self._geometry, self._length_um = mesh.geometry, length_um
        self.written: list[float] = []  # the times written, in order
        with self._in_um():
            self._xdmf.write_mesh(mesh)
        self._fields = fields

    @contextmanager
    def _in_um(self):
        """The mesh coordinates in um for a writer, exactly the solver's geometry again after."""
        x = self._geometry.x
        nondimensional = x.copy()
        x *= self._length_um
        try:
            yield
        finally:
            x[:] = nondimensional

    def write(self, t: float) -> None:
        for f in self._fields:
            f.refresh()
            self._xdmf.write_function(f.function, t)
        with self._in_um():  # VTK writes the nodes with every state
            self._vtk.write_function([f.function for f in self._fields], t)
        self._xdmf.flush()  # a killed run keeps every written state
        self.written.append(t)
        self._write_index()

    def _write_index(self) -> None:
        """fields.pvd as VTKFile writes it on close, rewritten after every state: a killed run
        still opens in ParaView with every state it finished."""
        if self._comm.rank != 0:
            return
        stem = self._pvd.stem
        entries = "".join(
            f'    <DataSet timestep="{t!r}" part="0" file="{stem}{i:06d}.pvtu" />\n' for i, t in enumerate(self.written)
        )
        text = (
            '<?xml version="1.0"?>\n<VTKFile type="Collection" version="1.0">\n  <Collection>\n'
            f"{entries}  </Collection>\n</VTKFile>\n"
        )
        partial = self._pvd.with_suffix(".pvd.partial")
        partial.write_text(text)
        partial.replace(self._pvd)  # atomic: a reader never sees half an index

    def close(self) -> None:
        self._xdmf.close()
        self._vtk.close()


def versions() -> dict:
    import gmsh
    from petsc4py import PETSc

    import aspiration

    return {
        "aspiration": aspiration.__version__,
        "dolfinx": dolfinx.__version__,
        "petsc": ".".join(map(str, PETSc.Sys.getVersion())),
        "gmsh": gmsh.__version__,
        "python": platform.python_version(),
    }


OUTPUT_DIGITS = 12  # significant digits of the numbers written: 372, not 371.99999999999994


def rounded(value):
    """value with every float in it rounded to OUTPUT_DIGITS significant digits."""
    if isinstance(value, float) and math.isfinite(value):
        return float(f"{value:.{OUTPUT_DIGITS}g}")
    if isinstance(value, dict):
        return {k: rounded(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [rounded(v) for v in value]
    return value


def write_json(path: Path, data: dict, comm: MPI.Comm) -> None:
    if comm.rank == 0:
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(rounded(data), indent=2, default=str) + "\n")
        tmp.replace(path)
